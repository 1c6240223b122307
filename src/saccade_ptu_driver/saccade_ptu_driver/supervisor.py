"""Keeping a PTU in service (pure, no ROS): latest-wins commands, limit policy, reconnection.

:func:`decide` turns a requested :class:`PtuCommand` into what may be sent, under a
:class:`LimitMode`: ``CLAMP`` moves an out-of-limit target (or speed) onto the limit, ``REJECT``
refuses the whole command; a non-finite value is always refused. Either way the message names the
value and the limit, and nothing beyond the limits the unit reported is ever sent.

:class:`PtuSupervisor` is what the ``ptu_driver`` node drives from its I/O thread: :meth:`submit`
(any thread) keeps only the newest command; :meth:`step` (the I/O thread, once a period)
reconnects when due, sends the pending command and samples the state. A vanished port, or
``max_failures`` timeouts/garbled replies in a row, close the port; reconnection is then tried
every ``reconnect_interval`` s while :meth:`step` goes on reporting "disconnected".

Units: degrees and degrees/s, as the driver.
"""

from __future__ import annotations

import enum
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from saccade_core.units import radians as to_radians
from saccade_core.validation import integer, positive_number

from .driver import PtuDriver
from .errors import PtuCommandError, PtuConnectionError, PtuError, PtuLimitError, PtuProtocolError, PtuTimeout
from .state import PtuLimits, PtuState, PtuStats

__all__ = ["CommandDecision", "LimitMode", "PtuCommand", "PtuSupervisor", "SupervisorSnapshot", "decide"]

_ARRIVAL_MARGIN = 0.005  # s after a move's expected end to look: the position query itself takes a few ms more

_log = logging.getLogger(__name__)
Report = Callable[[int, str], None]  # (logging level, message)


class LimitMode(str, enum.Enum):
    """What to do with a target or speed beyond the unit's limits."""

    CLAMP = "clamp"
    REJECT = "reject"


@dataclass(frozen=True)
class PtuCommand:
    """A requested motion: targets in degrees, speeds in deg/s (``None``: axis unchanged / unit's speed)."""

    pan: float | None
    tilt: float | None
    pan_speed: float | None = None
    tilt_speed: float | None = None


@dataclass(frozen=True)
class CommandDecision:
    """What :func:`decide` made of a command: ``command`` to send (``None``: rejected) and why."""

    command: PtuCommand | None
    clamped: bool
    messages: tuple[str, ...]

    @property
    def rejected(self) -> bool:
        """Whether nothing may be sent."""
        return self.command is None


def _bounded(what: str, value: float, low: float, high: float, unit: str, mode: LimitMode, radians: bool) -> tuple[float | None, str]:
    """``(value to use or None, message or "")`` for one value against ``[low, high]``."""

    def show(v: float) -> str:
        return f"{v:+.4f} {unit} ({to_radians(v):+.5f} rad{'/s' if unit != 'deg' else ''})" if radians else f"{v:+.4f} {unit}"

    if not math.isfinite(value):
        return None, f"{what} {value!r} is not a finite number; command rejected, nothing sent"
    if low <= value <= high:
        return value, ""
    bound, word = (high, "maximum") if value > high else (low, "minimum")
    if mode is LimitMode.CLAMP:
        return bound, f"{what} {show(value)} is beyond the unit's {word} {show(bound)}: clamped to {show(bound)}"
    return None, f"{what} {show(value)} is beyond the unit's {word} {show(bound)}; command rejected, nothing sent"


def decide(command: PtuCommand, limits: PtuLimits, mode: LimitMode | str = LimitMode.CLAMP) -> CommandDecision:
    """Apply the limits to ``command`` under ``mode`` (see the module docstring).

    A speed of 0 or ``None`` means the unit's current speed; speeds carry no sign (the magnitude
    is used).
    """
    mode = LimitMode(mode)
    checks = (
        ("pan target", command.pan, limits.pan_min, limits.pan_max, "deg"),
        ("tilt target", command.tilt, limits.tilt_min, limits.tilt_max, "deg"),
        ("pan speed", command.pan_speed, limits.pan_speed_min, limits.pan_speed_max, "deg/s"),
        ("tilt speed", command.tilt_speed, limits.tilt_speed_min, limits.tilt_speed_max, "deg/s"),
    )
    if command.pan is None and command.tilt is None:
        return CommandDecision(None, False, ("the command names neither pan nor tilt; nothing sent",))
    values: list[float | None] = []
    messages: list[str] = []
    rejected = False
    for what, value, low, high, unit in checks:
        if value is None or (unit == "deg/s" and value == 0.0):
            values.append(None)
            continue
        magnitude = abs(value) if unit == "deg/s" else value
        used, message = _bounded(what, magnitude, low, high, unit, mode, radians=True)
        values.append(used)
        if message:
            messages.append(message)
        rejected = rejected or used is None
    if rejected:
        return CommandDecision(None, False, tuple(messages))
    return CommandDecision(PtuCommand(*values), bool(messages), tuple(messages))


@dataclass(frozen=True)
class SupervisorSnapshot:
    """The supervisor's view after a :meth:`PtuSupervisor.step` (angles in degrees).

    ``state`` is ``None`` while disconnected; ``limits`` are the last the unit reported.
    """

    port: str
    connected: bool
    state: PtuState | None
    limits: PtuLimits | None
    stats: PtuStats
    commands_sent: int
    commands_clamped: int
    commands_rejected: int
    commands_failed: int
    disconnects: int
    last_error: str
    last_error_at: float = -math.inf  # when it happened, on the supervisor's clock (-inf: never)
    failures_in_a_row: int = 0  # failed exchanges since the last good one


class PtuSupervisor:
    """Runs a :class:`PtuDriver` for a node: see the module docstring.

    ``report(level, message)`` receives what a person should read (connections, losses, clamped
    and rejected commands); by default the ``logging`` module.
    """

    def __init__(
        self,
        driver: PtuDriver,
        *,
        mode: LimitMode | str = LimitMode.CLAMP,
        reconnect_interval: float = 1.0,
        max_failures: int = 3,
        clock: Callable[[], float] = time.monotonic,
        report: Report | None = None,
    ) -> None:
        self.driver = driver
        self.mode = LimitMode(mode)
        self.reconnect_interval = positive_number("reconnect_interval", reconnect_interval, unit="s")
        self._max_failures = integer("max_failures", max_failures, minimum=1)
        self._clock = clock
        self._report: Report = report or (lambda level, message: _log.log(level, "%s", message))
        self._slot_lock = threading.Lock()
        self.wake = threading.Event()  # set by submit(): a command waits for no period of the I/O loop
        self._pending: PtuCommand | None = None
        self._retry_at = -math.inf
        self._failures = 0
        self._was_connected = False
        self._limits: PtuLimits | None = None
        self._state: PtuState | None = None
        self._sent = self._clamped = self._rejected = self._failed = self._disconnects = 0
        self._last_error = ""
        self._last_error_at = -math.inf  # clock time of the last error

    # -- any thread ---------------------------------------------------------------------------
    def submit(self, command: PtuCommand) -> None:
        """Queue ``command`` for the next :meth:`step`, replacing any command not yet sent; sets :attr:`wake`."""
        with self._slot_lock:
            self._pending = command
        self.wake.set()

    def next_due(self, now: float, period: float) -> float:
        """When the I/O loop should step next (``time.monotonic()``): a period after ``now`` (when the step that just
        ran began), or earlier, just after the running move should end, so that its end is seen at once rather
        than up to a period late; at once when that instant passed during the step's own exchange (its sample,
        asked before it, still saw the head moving)."""
        due = now + period
        arrival = self.driver.expected_arrival
        moving = self._state is not None and self._state.moving
        if arrival is not None and moving and now < arrival + _ARRIVAL_MARGIN:
            due = min(due, arrival + _ARRIVAL_MARGIN)
        return due

    def _handled(self) -> tuple[int, int, int]:
        """Commands sent, rejected and refused so far: unchanged across a step when its command never reached a decision."""
        return self._sent, self._rejected, self._failed

    def _requeue(self, command: PtuCommand) -> None:
        """Put back a command a link error kept from the unit, unless a newer one came meanwhile (latest wins)."""
        with self._slot_lock:
            if self._pending is None:
                self._pending = command

    def _take(self) -> PtuCommand | None:
        with self._slot_lock:
            command, self._pending = self._pending, None
            return command

    def snapshot(self) -> SupervisorSnapshot:
        """The current view (no I/O)."""
        connected = self.driver.connected
        return SupervisorSnapshot(
            self.driver.description,
            connected,
            self._state if connected else None,
            self._limits,
            self.driver.stats,
            self._sent,
            self._clamped,
            self._rejected,
            self._failed,
            self._disconnects,
            self._last_error,
            self._last_error_at,
            self._failures,
        )

    def halt(self) -> tuple[bool, str]:
        """Drop the pending command and stop both axes; ``(success, message)``."""
        self._take()
        return self._service("halt", self.driver.halt, "halted both axes")

    def reset(self) -> tuple[bool, str]:
        """Drop the pending command and recalibrate (blocks up to the driver's reset timeout)."""
        self._take()
        ok, message = self._service("reset", self.driver.reset, "reset done")
        if ok:
            self._limits = self.driver.limits
        return ok, message

    def _service(self, name: str, call: Callable[[], None], done: str) -> tuple[bool, str]:
        if not self.driver.connected:
            return False, f"{name} refused: the PTU at {self.driver.description!r} is not connected ({self._last_error or 'not yet'})"
        try:
            call()
        except PtuConnectionError as error:
            self._lost(error)
            return False, f"{name} failed: {error}"
        except PtuError as error:
            self._note_error(str(error))
            return False, f"{name} failed: {error}"
        return True, done

    # -- the I/O thread -----------------------------------------------------------------------
    def step(self) -> SupervisorSnapshot:
        """Reconnect if due, send the pending command, sample the state; never raises a PtuError."""
        if not self.driver.connected and not self._connect():
            return self.snapshot()
        command = self._take()
        handled_before = self._handled()
        try:
            if command is not None:
                self._execute(command)
            self._state = self.driver.state()
            self._failures = 0
        except PtuConnectionError as error:
            if command is not None and self._handled() == handled_before:
                self._requeue(command)  # sent after the reconnection
            self._lost(error)
        except (PtuTimeout, PtuProtocolError, PtuCommandError) as error:  # a refused query is line noise too ("! Illegal")
            if command is not None and self._handled() == handled_before:  # the exchange failed before the move went out
                self._requeue(command)
            self._failures += 1
            self._note_error(str(error))
            self._report(logging.WARNING, f"PTU at {self.driver.description!r}: {error} ({self._failures} in a row)")
            if self._failures >= self._max_failures:
                self.driver.close()
                self._lost(PtuConnectionError(f"{self._failures} failed exchanges in a row; reopening the port"))
        return self.snapshot()

    def _connect(self) -> bool:
        now = self._clock()
        if now < self._retry_at:
            return False
        try:
            self.driver.connect()
        except (PtuConnectionError, PtuLimitError) as error:
            self._retry_at = now + self.reconnect_interval
            if str(error) != self._last_error:  # say it once, not every retry
                self._report(logging.WARNING, f"{error}; retrying every {self.reconnect_interval:g} s")
            self._note_error(str(error))
            return False
        self._limits = self.driver.limits
        self._failures = 0
        lim = self._limits
        self._report(
            logging.INFO,
            f"{'re' if self._was_connected else ''}connected to the PTU at {self.driver.description!r}: "
            f"pan {lim.pan_min:+.3f}..{lim.pan_max:+.3f} deg, tilt {lim.tilt_min:+.3f}..{lim.tilt_max:+.3f} deg",
        )
        self._was_connected = True
        return True

    def _note_error(self, error: str) -> None:
        self._last_error, self._last_error_at = error, self._clock()

    def _lost(self, error: PtuConnectionError) -> None:
        self._disconnects += 1
        self._note_error(str(error))
        self._state = None
        self._retry_at = self._clock() + self.reconnect_interval
        self.driver.close()
        self._report(logging.ERROR, f"lost the PTU at {self.driver.description!r}: {error}; retrying every {self.reconnect_interval:g} s")

    def _execute(self, command: PtuCommand) -> None:
        limits = self._limits if self._limits is not None else self.driver.limits
        decision = decide(command, limits, self.mode)
        for message in decision.messages:
            self._report(logging.WARNING, message)
        if decision.command is None:
            self._rejected += 1
            return
        c = decision.command
        try:
            self.driver.move_to(c.pan, c.tilt, speed=(c.pan_speed, c.tilt_speed))
        except PtuCommandError as error:  # a limit or a refusal the unit itself reported
            self._failed += 1
            self._note_error(str(error))
            self._report(logging.ERROR, f"the PTU refused the command: {error}")
            return
        self._sent += 1
        self._clamped += decision.clamped
