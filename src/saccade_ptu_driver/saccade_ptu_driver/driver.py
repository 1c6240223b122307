"""PTU-D46 driver: degrees in, degrees out, over any :class:`~saccade_ptu_driver.transport.Transport`.

What it mends in the flir_ptu driver (see ``PTU_D46.md``):

* limits (``PN PX TN TX``), speed bounds (``PL PU TL TU``) and resolution (``PR TR``) are read from
  the unit at every (re)connection and all conversions use them; nothing is hard-coded;
* a target outside the limits, or a speed outside the bounds, raises :class:`PtuLimitError`
  naming the value and the bound *before anything is sent*; a speed of 0 is refused the same way;
* real motion-done detection (:mod:`saccade_ptu_driver.tracking`): exact step target reached, or
  no change for a settle time; :meth:`PtuDriver.wait_until_done` never hangs;
* every reply is read with a deadline: silence gives :class:`PtuTimeout` naming the command;
* echo, verbose or terse feedback, unsolicited lines, noise and asynchronous ``!P``/``!T``
  (also inside a reply) are tolerated and counted instead of crashing the parser; input is
  drained (and parsed for events) rather than blindly flushed before each command;
* a vanished port (unplug, power cycle, emulator stopped) gives :class:`PtuConnectionError`;
  the next call reopens the same path/URL, re-initialises the unit and re-applies the speeds and
  accelerations set through the driver;
* one lock around every command/reply exchange: safe to share between threads;
* ``invert_pan`` / ``invert_tilt`` map the unit's direction onto ours (``CONVENTIONS.md``).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence

from saccade_core.validation import finite_number, optional, positive_number

from .errors import PtuCommandError, PtuConnectionError, PtuLimitError, PtuProtocolError, PtuTimeout
from .link import PtuLink
from .protocol import Axis, Command, ErrorReply, Expect, OkReply, axis_command, require_number, unit
from .state import AxisInfo, PtuLimits, PtuResolution, PtuState, PtuStats
from .tracking import AxisTracker, MoveEnd
from .transport import SerialTransport, Transport

__all__ = ["PtuDriver"]

_POSITION_SLACK = 2  # positions a reported state may lie past the limits (a step of overshoot), no more

_log = logging.getLogger(__name__)
_AXES = (Axis.PAN, Axis.TILT)
Pair = tuple[float | None, float | None]


class PtuDriver:  # one class past ~300 lines: every call shares one link under one lock, and what a reconnect restores
    # (speeds, accelerations, the axes' tracking) is its state; the protocol, link, transport, axis scaling and tracking
    # are modules of their own
    """A PTU-D46 (or anything speaking its protocol) in degrees and degrees/s.


    ``transport``: a :class:`Transport`, or a device path / pyserial URL opened with
    :class:`SerialTransport` at ``baudrate``. ``timeout`` (s): longest wait for each reply;
    ``reset_timeout`` (s): for ``R``. ``default_speed`` (deg/s, both axes) is set at every
    connection; ``None`` keeps the unit's speed, and 0 or less is refused here (the unit cannot
    move at 0). ``poll_interval`` (s): between position polls while waiting for a motion;
    ``settle`` (s): how long an axis must report the same position to count as stopped short of
    its target. ``on_limit_hit(axis_label)`` is called (under the driver's lock, it must not
    block) when the unit reports ``!P``/``!T``. ``connect=False`` defers opening the port to the
    first call.
    """

    def __init__(
        self,
        transport: Transport | str,
        *,
        timeout: float = 1.0,
        baudrate: int = 9600,
        reset_timeout: float = 30.0,
        auto_reconnect: bool = True,
        invert_pan: bool = False,
        invert_tilt: bool = False,
        default_speed: float | None = None,
        poll_interval: float = 0.02,
        settle: float = 0.1,
        on_limit_hit: Callable[[str], None] | None = None,
        connect: bool = True,
    ) -> None:
        for name, value in (("timeout", timeout), ("reset_timeout", reset_timeout), ("poll_interval", poll_interval)):
            positive_number(name, value, unit="s")
        optional(positive_number, "default_speed", default_speed, unit="deg/s")  # None: keep the unit's speed
        if isinstance(transport, str):
            transport = SerialTransport(transport, baudrate=baudrate)
        self._link = PtuLink(transport, timeout=timeout, on_events=self._on_events)
        self._lock = self._link.lock
        self._reset_timeout = float(reset_timeout)
        self._auto_reconnect = bool(auto_reconnect)
        self._signs = {Axis.PAN: -1 if invert_pan else 1, Axis.TILT: -1 if invert_tilt else 1}
        self._poll = float(poll_interval)
        self._on_limit_hit = on_limit_hit
        self._connected = False
        self._ever_connected = False
        self._info: dict[Axis, AxisInfo] = {}
        self._trackers = {ax: AxisTracker(settle) for ax in _AXES}
        self._speed_wish: dict[Axis, float] = {ax: default_speed for ax in _AXES} if default_speed else {}
        self._accel_wish: dict[Axis, float] = {}
        self._accel_positions: dict[Axis, float] = {}
        self._base_positions: dict[Axis, float] = {}  # start-up speeds (PB/TB), positions/s
        self._eta = 0.0  # monotonic time by which the last commanded motion should be over
        self._arrival: float | None = None  # monotonic time the last commanded motion should end (trapezoid)
        self._move_end = MoveEnd()  # when it did end (see PtuState.arrived)
        self._last_state: PtuState | None = None
        if connect:
            self.connect()

    # -- connection -------------------------------------------------------------------------
    @property
    def description(self) -> str:
        """The port's path or URL."""
        return self._link.description

    @property
    def link(self) -> PtuLink:
        """The command/reply link (for raw exchanges under the driver's lock)."""
        return self._link

    @property
    def connected(self) -> bool:
        """Whether the port is open and the unit initialised."""
        return self._connected and self._link.is_open

    def connect(self) -> None:
        """Open the port and initialise the unit (``ED FT CI I``, then read limits and resolution).

        :class:`PtuConnectionError` if the port cannot be opened or the unit does not answer
        the initialisation properly; :class:`PtuLimitError` if ``default_speed`` is outside the
        unit's bounds.
        """
        with self._lock:
            self._connected = False
            self._link.open()
            try:
                self._initialise()
            except PtuLimitError:
                self._link.close()
                raise
            except (PtuTimeout, PtuProtocolError, PtuCommandError) as exc:
                self._link.close()
                raise PtuConnectionError(f"PTU at {self.description!r} did not initialise: {exc}") from exc
            except PtuConnectionError:
                self._link.close()
                raise
            if self._ever_connected:
                self._link.counters.reconnects += 1
            self._connected = self._ever_connected = True

    def reconnect(self) -> None:
        """Close and reopen the same path/URL, re-initialising the unit."""
        self.connect()

    def close(self) -> None:
        """Close the port (a later call reconnects if ``auto_reconnect``)."""
        with self._lock:
            self._connected = False
            self._link.close()

    def __enter__(self) -> PtuDriver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _initialise(self) -> None:
        setup = [unit("ED"), unit("FT"), unit("CI"), unit("I")]
        for cmd, reply in zip(setup, self._link.transact(setup), strict=True):
            if isinstance(reply, ErrorReply):  # an older firmware may lack one: the parser copes either way
                _log.warning("PTU %s refused %r at set-up: %r", self.description, cmd.text, reply.message)
        ops = "RNXLUSAB"
        queries = [axis_command(ax, op) for ax in _AXES for op in ops]
        replies = self._link.exchange(queries)
        values = [require_number(q, r) for q, r in zip(queries, replies, strict=True)]
        info: dict[Axis, AxisInfo] = {}
        for k, ax in enumerate(_AXES):
            res, lo, hi, vmin, vmax, speed, accel, base = values[k * len(ops) : (k + 1) * len(ops)]
            try:
                info[ax] = AxisInfo(res, int(lo), int(hi), int(vmin), int(vmax), self._signs[ax], ax)
            except ValueError as exc:
                raise PtuProtocolError(f"the unit reported an impossible {ax.label} calibration: {exc}") from exc
            self._trackers[ax].set_speed(speed)
            self._trackers[ax].commanded(None, time.monotonic())
            self._move_end.commanded(time.monotonic(), None)
            self._accel_positions[ax] = accel
            self._base_positions[ax] = base
        self._info = info
        if self._speed_wish:
            self._apply_speeds(self._speed_wish)
        if self._accel_wish:
            self._apply_accels(self._accel_wish)

    def _ensure_connected(self) -> None:
        if self.connected:
            return
        if self._ever_connected and not self._auto_reconnect:
            raise PtuConnectionError(f"PTU at {self.description!r} is disconnected; call reconnect()")
        self.connect()

    # -- exchanges --------------------------------------------------------------------------
    def _exchange(self, commands: Sequence[Command], *, timeout: float | None = None, events: bool = True) -> list[OkReply]:
        """Connect if needed, then :meth:`PtuLink.exchange`."""
        with self._lock:
            self._ensure_connected()
            return self._link.exchange(commands, timeout=timeout, events=events)

    def _on_events(self, events: Sequence[Axis]) -> None:
        now = time.monotonic()
        for ax in events:
            self._trackers[ax].commanded(None, now)  # it stopped at its limit
            self._move_end.commanded(now, None)
            if self._on_limit_hit is not None:
                self._on_limit_hit(ax.label)

    # -- calibration --------------------------------------------------------------------------
    def _axis(self, ax: Axis) -> AxisInfo:
        with self._lock:
            self._ensure_connected()
            return self._info[ax]

    @property
    def limits(self) -> PtuLimits:
        """Angle limits (deg) and speed bounds (deg/s) the unit reported (connects if needed)."""
        p, t = self._axis(Axis.PAN), self._axis(Axis.TILT)
        return PtuLimits(
            p.min_degrees,
            p.max_degrees,
            t.min_degrees,
            t.max_degrees,
            p.speed_to_degrees(p.min_speed),
            p.speed_to_degrees(p.max_speed),
            t.speed_to_degrees(t.min_speed),
            t.speed_to_degrees(t.max_speed),
        )

    @property
    def resolution(self) -> PtuResolution:
        """Degrees and arc-seconds per position, as the unit reported them."""
        p, t = self._axis(Axis.PAN), self._axis(Axis.TILT)
        return PtuResolution(p.degrees_per_position, t.degrees_per_position, p.resolution_arcsec, t.resolution_arcsec)

    def axis_info(self, axis: str) -> AxisInfo:
        """Raw calibration of ``"pan"`` or ``"tilt"`` (positions, arc-seconds)."""
        return self._axis(self._parse_axis(axis))

    @property
    def stats(self) -> PtuStats:
        """Diagnostic counters (a snapshot)."""
        return self._link.stats

    @property
    def error_count(self) -> int:
        """All errors so far: timeouts, malformed replies, port failures and unit refusals."""
        return self.stats.error_count

    @staticmethod
    def _parse_axis(axis: str) -> Axis:
        try:
            return {"pan": Axis.PAN, "tilt": Axis.TILT}[axis]
        except KeyError:
            raise ValueError(f"axis must be 'pan' or 'tilt', got {axis!r}") from None

    # -- queries ----------------------------------------------------------------------------
    def position_steps(self) -> tuple[int, int]:
        """``(pan, tilt)`` in the unit's positions, as it reports them."""
        replies = self._exchange([axis_command(Axis.PAN, "P"), axis_command(Axis.TILT, "P")])
        return int(replies[0].number or 0), int(replies[1].number or 0)

    def position(self) -> tuple[float, float]:
        """Measured ``(pan, tilt)`` in degrees."""
        with self._lock:
            steps = self.position_steps()
            return self._info[Axis.PAN].to_degrees(steps[0]), self._info[Axis.TILT].to_degrees(steps[1])

    def _sample(self) -> tuple[tuple[float, float], bool]:
        return self._timed_sample()[:2]

    def _timed_sample(self) -> tuple[tuple[float, float], bool, float]:
        """Position (deg), whether moving, and when it was measured: the middle of the query's exchange
        (``time.monotonic()``), for both axes are read within it (a 9600-baud exchange takes some 20 ms)."""
        with self._lock:
            asked = time.monotonic()
            steps = self.position_steps()
            for ax, n in zip(_AXES, steps, strict=True):
                info = self._info[ax]
                if not info.min_position - _POSITION_SLACK <= n <= info.max_position + _POSITION_SLACK:
                    raise PtuProtocolError(
                        f"the unit reported {ax.label} position {n}, outside its limits {info.min_position}.."
                        f"{info.max_position} ({info.to_degrees(n):+.2f} deg): a garbled reply, not a state"
                    )
            now = time.monotonic()
            moving = [self._trackers[ax].observe(s, now) for ax, s in zip(_AXES, steps, strict=True)]
            deg = (self._info[Axis.PAN].to_degrees(steps[0]), self._info[Axis.TILT].to_degrees(steps[1]))
            at_target = all(tr.target is not None and tr.last_position == tr.target for tr in self._trackers.values())
            self._move_end.observe(asked, 0.5 * (asked + now), any(moving), at_target)
            return deg, any(moving), 0.5 * (asked + now)

    def is_moving(self) -> bool:
        """Whether either axis is still moving (see :mod:`saccade_ptu_driver.tracking`).

        Costs one position query, or two a settle time apart when the last look is too old.
        """
        with self._lock:
            self._ensure_connected()
            second_look = any(tr.needs_second_look(time.monotonic()) for tr in self._trackers.values())
            _, moving = self._sample()
        if moving and second_look:
            time.sleep(max(tr.settle_time() for tr in self._trackers.values()))
            _, moving = self._sample()
        return moving

    def state(self) -> PtuState:
        """Measured position, velocity (from successive calls) and whether it moves, stamped when it was measured."""
        (pan, tilt), moving, now = self._timed_sample()
        with self._lock:
            prev, pv, tv = self._last_state, 0.0, 0.0
            if prev is not None and 0 < now - prev.stamp <= 1.0:
                pv, tv = (pan - prev.pan) / (now - prev.stamp), (tilt - prev.tilt) / (now - prev.stamp)
            self._last_state = PtuState(pan, tilt, pv, tv, moving, now, None if moving else self._move_end.ended)
            return self._last_state

    def speed(self) -> tuple[float, float]:
        """Desired ``(pan, tilt)`` speeds the unit holds, deg/s."""
        return self._axis_pair("S")

    def _axis_pair(self, op: str) -> tuple[float, float]:
        r = self._exchange([axis_command(Axis.PAN, op), axis_command(Axis.TILT, op)])
        p, t = self._axis(Axis.PAN), self._axis(Axis.TILT)
        return p.speed_to_degrees(r[0].number or 0.0), t.speed_to_degrees(r[1].number or 0.0)

    def acceleration(self) -> tuple[float, float]:
        """``(pan, tilt)`` accelerations the unit holds, deg/s^2."""
        return self._axis_pair("A")

    def version(self) -> str:
        """The firmware version string (``V``)."""
        return self._exchange([unit("V", Expect.TEXT)])[0].value

    def command(self, text: str, *, expect: Expect = Expect.ACK, timeout: float | None = None) -> OkReply:
        """Send one raw command (e.g. ``"LD"``) and return its reply; for what the API lacks.

        The driver's target bookkeeping does not see raw motion commands: prefer the methods.
        """
        return self._exchange([Command(text.upper(), expect)], timeout=timeout)[0]

    # -- settings ---------------------------------------------------------------------------
    def _apply_speeds(self, wish: dict[Axis, float]) -> None:
        cmds = [axis_command(ax, "S", self._info[ax].checked_speed(v)) for ax, v in wish.items()]
        self._link.exchange(cmds)
        for ax, c in zip(wish, cmds, strict=True):
            self._trackers[ax].set_speed(float(c.text[2:]))

    def _apply_accels(self, wish: dict[Axis, float]) -> None:
        cmds = [axis_command(ax, "A", self._info[ax].checked_accel(v)) for ax, v in wish.items()]
        self._link.exchange(cmds)
        for ax, c in zip(wish, cmds, strict=True):
            self._accel_positions[ax] = float(c.text[2:])

    def _set(self, values: Pair, apply: Callable[[dict[Axis, float]], None], kept: dict[Axis, float]) -> None:
        """Apply the ``(pan, tilt)`` values given (``None``: unchanged) and keep them for reconnects."""
        wish = {ax: v for ax, v in zip(_AXES, values, strict=True) if v is not None}
        if not wish:
            return
        with self._lock:
            self._ensure_connected()
            apply(wish)
            kept.update(wish)

    def set_speed(self, pan: float | None = None, tilt: float | None = None) -> None:
        """Desired speeds in deg/s (``None``: unchanged); applied on the fly, kept across reconnects."""
        self._set((pan, tilt), self._apply_speeds, self._speed_wish)

    def set_acceleration(self, pan: float | None = None, tilt: float | None = None) -> None:
        """Accelerations in deg/s^2 (``None``: unchanged); the unit applies them from the next move."""
        self._set((pan, tilt), self._apply_accels, self._accel_wish)

    # -- motion -----------------------------------------------------------------------------
    def _target_positions(self, targets: Pair) -> dict[Axis, int]:
        pairs = zip(_AXES, targets, strict=True)
        return {ax: self._info[ax].checked_target(deg) for ax, deg in pairs if deg is not None}

    def move_to(
        self,
        pan: float | None,
        tilt: float | None,
        *,
        speed: float | tuple[float | None, float | None] | None = None,
        wait: bool = False,
        timeout: float | None = None,
    ) -> None:
        """Move to ``(pan, tilt)`` degrees (``None``: leave that axis), both axes in one exchange.

        Each axis starts as the unit takes its own command, so the axis with the longer move is sent first
        (the whole move ends soonest: on a 9600-baud line a ``PP1200 `` takes 7 ms).

        ``speed``: deg/s for the axes that move, or a ``(pan, tilt)`` pair, set in the same exchange for
        this move only: a later move without one runs at the standing speed again (``default_speed`` or
        :meth:`set_speed`), so one slow command cannot slow every move after it. A speed the unit
        already has is not sent again (each command costs line time: about 1 ms a character at 9600 baud).
        ``wait``: block until the motion is done (:meth:`wait_until_done` with ``timeout``).
        Limits and speed bounds are checked before anything is sent (:class:`PtuLimitError`).
        """
        speeds: Pair = (speed, speed) if not isinstance(speed, tuple) else speed
        with self._lock:
            self._ensure_connected()
            targets = self._target_positions((pan, tilt))
            triples = zip(_AXES, speeds, (pan, tilt), strict=True)
            wish = {ax: (v if v is not None else self._speed_wish.get(ax)) for ax, v, t in triples if t is not None}
            wanted = {ax: self._info[ax].checked_speed(v) for ax, v in wish.items() if v is not None}
            cmds = [axis_command(ax, "S", n) for ax, n in wanted.items() if n != round(self._trackers[ax].speed)]
            # each axis starts as its own command arrives (7 ms apart at 9600 baud): the longer move's goes first
            order = sorted(targets, key=lambda ax: -self._duration_expected({ax: targets[ax]}))
            cmds += [axis_command(ax, "P", targets[ax]) for ax in order]
            if not cmds:
                return
            sent = time.monotonic()
            replies = self._link.transact(cmds)
            now = time.monotonic()
            for cmd, reply in zip(cmds, replies, strict=True):
                if isinstance(reply, OkReply):
                    ax = Axis(cmd.text[0])
                    if cmd.text[1] == "P":
                        self._trackers[ax].commanded(int(cmd.text[2:]), now)
                    else:
                        self._trackers[ax].set_speed(float(cmd.text[2:]))
            # each axis starts when the unit takes its command: when it answered it, where the line tells (else now)
            answered = self._link.answered_at if len(self._link.answered_at) == len(cmds) else [now] * len(cmds)
            starts = {Axis(c.text[0]): t for c, t in zip(cmds, answered, strict=True) if c.text[1] == "P"}
            arrival = max((starts[ax] + self._duration_expected({ax: target}) for ax, target in targets.items()), default=now)
            if any(isinstance(r, OkReply) and c.text[1] == "P" for c, r in zip(cmds, replies, strict=True)):
                self._move_end.commanded(sent, arrival)  # before a refusal of the other axis raises
            self._link.checked(cmds, replies)
            self._eta = max(self._eta, now + self._duration_bound(targets))  # a re-target replaces, never adds
            self._arrival = arrival
        if wait:
            self.wait_until_done(timeout)

    @property
    def expected_arrival(self) -> float | None:
        """When the last commanded move should end (``time.monotonic()``), from its trapezoidal profile at the
        speed and acceleration set on the unit, each axis from when the unit answered its command (on a line of
        known speed: its reply's last character minus the reply's line time; see :class:`~.link.PtuLink`);
        ``None`` before any move. A poll then sees it end at once."""
        return self._arrival

    def _duration_expected(self, targets: dict[Axis, int]) -> float:
        """The motion time from the last known positions under the unit's profile: it starts at the base speed
        ``b``, accelerates at ``a`` to ``v`` and brakes back to ``b`` (a triangle when the move is too short)."""
        duration = 0.0
        for ax, target in targets.items():
            tracker = self._trackers[ax]
            last = tracker.last_position
            if last is None:
                continue
            distance = abs(target - last)
            v = tracker.speed or self._info[ax].max_speed
            a = self._accel_positions.get(ax) or 1.0
            b = min(self._base_positions.get(ax, 0.0), v)
            ramp = (v * v - b * b) / a  # distance of the speed-up and the braking together
            if distance >= ramp:
                t = 2.0 * (v - b) / a + (distance - ramp) / v
            else:
                peak = math.sqrt(b * b + a * distance)
                t = 2.0 * (peak - b) / a
            duration = max(duration, t)
        return duration

    def _duration_bound(self, targets: dict[Axis, int]) -> float:
        """An upper bound (s) of the motion time: distance/speed + speed/accel + a settle time.

        A trapezoidal move from rest takes exactly ``d/v + v/a`` when it reaches ``v`` and less
        otherwise (a base speed only shortens it); the distance is taken from the last known
        position, or the whole range if none is known.
        """
        bound = 0.0
        for ax, target in targets.items():
            info, tracker = self._info[ax], self._trackers[ax]
            last = tracker.last_position
            distance = abs(target - last) if last is not None else info.max_position - info.min_position
            v = tracker.speed or info.max_speed
            a = self._accel_positions.get(ax) or 1.0
            bound = max(bound, distance / v + v / a + tracker.settle_time())
        return bound

    def move_by(self, dpan: float = 0.0, dtilt: float = 0.0, *, wait: bool = False, timeout: float | None = None) -> None:
        """Move by ``(dpan, dtilt)`` degrees from the current target (the position, if none known).

        Sent as an absolute move, so the limit check happens before anything moves.
        """
        with self._lock:
            self._ensure_connected()
            base = list(self.position())
            for k, ax in enumerate(_AXES):
                target = self._trackers[ax].target
                if target is not None:
                    base[k] = self._info[ax].to_degrees(target)
            self.move_to(
                base[0] + finite_number("dpan", dpan) if dpan else None,
                base[1] + finite_number("dtilt", dtilt) if dtilt else None,
            )
        if wait:
            self.wait_until_done(timeout)

    def wait_until_done(self, timeout: float | None = None) -> tuple[float, float]:
        """Poll until both axes are done; returns the final ``(pan, tilt)`` degrees.

        ``timeout`` (s) defaults to the expected remaining motion time plus 2 s.
        :class:`PtuTimeout` (naming the positions and targets) if it is still moving then.
        """
        limit = (max(self._eta - time.monotonic(), 0.0) + 2.0) if timeout is None else float(timeout)
        deadline = time.monotonic() + limit
        while True:
            position, moving = self._sample()
            if not moving:
                return position
            if time.monotonic() >= deadline:
                targets = {ax.label: self._trackers[ax].target for ax in _AXES}
                raise PtuTimeout(
                    f"motion not done within {limit:.3g} s: at pan {position[0]:+.4f}, tilt {position[1]:+.4f} deg; targets (positions) {targets}",
                    command="wait_until_done",
                    timeout=limit,
                )
            time.sleep(self._poll)

    def halt(self, pan: bool = True, tilt: bool = True) -> None:
        """Decelerate to a stop (``H``, ``HP`` or ``HT``); the axes stop short of their targets."""
        if not (pan or tilt):
            return
        text = "H" if pan and tilt else ("HP" if pan else "HT")
        with self._lock:
            self._exchange([unit(text)])
            now = time.monotonic()
            for ax, chosen in zip(_AXES, (pan, tilt), strict=True):
                if chosen:
                    self._trackers[ax].commanded(None, now)
            self._move_end.commanded(now, None)

    def reset(self, timeout: float | None = None) -> None:
        """Recalibrate (``R``): both axes run to their limits and home; limits are re-read.

        Waits up to ``timeout`` s (default ``reset_timeout``) for the unit's ``!T!T!P!P*``.
        """
        with self._lock:
            self._exchange([unit("R")], timeout=self._reset_timeout if timeout is None else timeout, events=False)
            self._initialise()
            for ax in _AXES:
                self._trackers[ax].commanded(0, time.monotonic())
