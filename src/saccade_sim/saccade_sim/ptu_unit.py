"""The PTU-D46's command interpreter and mechanics, pure: text in, text out, at given times.

:class:`PtuUnit` is the emulated unit without any I/O; :mod:`saccade_sim.ptu_emulator` serves it
on a pseudo-terminal. Units: positions (steps) on the wire, resolution in arc-seconds per
position, speeds in positions/s, accelerations in positions/s^2, times in seconds of the caller's
monotonic clock. Motion is :mod:`saccade_sim.motion`'s trapezoidal profile.

Protocol (PTU-D46 User's Manual v2.14): commands case-insensitive, ended by a space, CR or LF,
several to a line. Echo on (``EE``) and verbose feedback (``FV``) at power-up, as the unit. Replies
``*``, ``* <value>`` (terse) or ``* <sentence>`` (verbose), ``! <message>`` in the unit's words,
each ended by CR LF; echo happens as each command is taken up, so a query ended by a space reads
``PP * 0``. Implemented: ``PP TP PO TO PS TS PA TA PB TB PU TU PL TL PR TR PN TN PX TX`` (queries
and, where writable, ``<cmd><int>``), ``A I S H HP HT R RP RT RE RD E ED EE F FT FV L LE LD C CI
CV V O ? DS DR DF _<n>``. The replies' words: :mod:`saccade_sim.ptu_replies`.

Behaviour where the manual leaves room:

* ``PO`` offsets from the commanded target (the position, once at rest); the ``PO`` query answers
  that target (``Target Pan position is ...``), the ``PP`` query where the axis is now.
* Limit enforcement off (``LD``): targets beyond ``PN``/``PX`` are accepted; the axis runs into
  its mechanical stop at the limit, halts at once there and the unit sends ``!P`` / ``!T`` (no
  line end) asynchronously. The same happens if an on-the-fly re-target overshoots a limit.
* Pure velocity mode (``CV``): ``PS<n>`` is a signed speed, the axis runs toward the limit in that
  direction; ``PS0`` halts it.
* Reset (``R``/``RP``/``RT``): tilt then pan run to their maximum, their minimum and back to 0
  (``reset_duration`` s in all), then ``!T!T!P!P*`` (as many markers as axes reset). Commands
  that follow wait, as on the unit; so do commands after ``A`` until the motion ends.
* ``PS0`` in independent mode is refused (below the minimum speed), as the unit refuses it.
"""

from __future__ import annotations

import enum
import math
import re
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, ClassVar

from saccade_core.validation import integer, optional, positive_number

from . import ptu_replies as words
from .motion import TrapezoidalAxis

if TYPE_CHECKING:
    from .rig import Rig

__all__ = ["DEFAULT_FIRMWARE", "EmulatorConfig", "EmulatorState", "PtuUnit"]

ARCSEC_PER_DEGREE = 3600.0
DEFAULT_FIRMWARE = "Pan-Tilt Controller v2.14.0, (C)2006 Directed Perception, Inc., All Rights Reserved"
_INT = re.compile(r"^[-+]?\d+$")
_DELIMITERS = " \r\n"


@dataclass(frozen=True)
class EmulatorConfig:
    """What the emulated unit is: limits in positions, resolution in arc-seconds per position.

    Speeds in positions/s: ``max_speed``/``min_speed`` are the upper/lower bounds at power-up
    (``PU``/``PL``), ``speed`` the desired speed (``PS``), ``base_speed`` the start-up speed
    (``PB``); ``accel`` in positions/s^2. ``reset_duration`` (s) is how long ``R`` takes.
    ``baudrate`` paces the line both ways like a serial line of that speed (10 bits a byte): a reply's bytes
    leave one character time apart, after the reply before it, and a command acts once its delimiter has
    crossed the line (``None``: as fast as the pty goes).
    The defaults are the paper's unit: pan -90..90 deg, tilt -47..31 deg at 0.0129 deg per position.
    """

    pan_min: int = -7000
    pan_max: int = 7000
    tilt_min: int = -3655
    tilt_max: int = 2411
    pan_resolution: float = 46.2857
    tilt_resolution: float = 46.2857
    max_speed: int = 11667
    min_speed: int = 124
    base_speed: int = 1000
    speed: int = 4667
    accel: int = 15556
    firmware: str = DEFAULT_FIRMWARE
    reset_duration: float = 3.0
    baudrate: int | None = 9600
    echo: bool = True
    verbose: bool = True

    def __post_init__(self) -> None:
        for axis in ("pan", "tilt"):
            lo, hi = getattr(self, f"{axis}_min"), getattr(self, f"{axis}_max")
            if not lo < 0 < hi:
                raise ValueError(f"{axis} limits must satisfy min < 0 < max positions, got {lo!r}..{hi!r}")
            positive_number(f"{axis}_resolution", getattr(self, f"{axis}_resolution"), unit="arc-seconds per position")
        if not 1 <= self.min_speed <= self.speed <= self.max_speed:
            raise ValueError(
                f"speeds must satisfy 1 <= min_speed <= speed <= max_speed positions/s, got {self.min_speed!r} <= {self.speed!r} <= {self.max_speed!r}"
            )
        if not 0 <= self.base_speed <= self.max_speed:
            raise ValueError(f"base_speed must be within 0..{self.max_speed} positions/s, got {self.base_speed!r}")
        positive_number("accel", self.accel, unit="positions/s^2")
        positive_number("reset_duration", self.reset_duration, unit="s")
        optional(integer, "baudrate", self.baudrate, minimum=1)

    @classmethod
    def from_degrees(
        cls,
        pan_limits: tuple[float, float] = (-90.0, 90.0),
        tilt_limits: tuple[float, float] = (-47.0, 31.0),
        resolution: float = 46.2857,
        *,
        max_speed: float = 150.0,
        min_speed: float = 1.6,
        base_speed: float = 12.857,
        speed: float = 60.0,
        accel: float = 200.0,
        **kwargs: object,
    ) -> EmulatorConfig:
        """A config from limits in degrees, speeds in deg/s and acceleration in deg/s^2.

        ``resolution`` is in arc-seconds per position (both axes). Limits are truncated toward
        zero, so the unit never reaches beyond the angles given; other keywords go to the class.
        """
        per_deg = ARCSEC_PER_DEGREE / resolution

        def pos(deg: float) -> int:
            return math.trunc(deg * per_deg)

        return cls(
            pan_min=pos(pan_limits[0]),
            pan_max=pos(pan_limits[1]),
            tilt_min=pos(tilt_limits[0]),
            tilt_max=pos(tilt_limits[1]),
            pan_resolution=resolution,
            tilt_resolution=resolution,
            max_speed=max(1, round(max_speed * per_deg)),
            min_speed=max(1, round(min_speed * per_deg)),
            base_speed=round(base_speed * per_deg),
            speed=max(1, round(speed * per_deg)),
            accel=max(1, round(accel * per_deg)),
            **kwargs,  # type: ignore[arg-type]
        )

    @classmethod
    def from_rig(cls, rig: Rig, *, speed: float | None = None, min_speed: float = 1.6, **kwargs: object) -> EmulatorConfig:
        """The unit of a rig file (:class:`saccade_sim.rig.Rig`): what ``PN PX TN TX PR TR`` report matches its ``ptu``.

        Limits are the rig's reachable steps (``rig.ptu.pan_limit_steps``/``tilt_limit_steps``),
        the resolution its ``resolution_deg`` in arc-seconds per position; the rig's maximum speed
        (deg/s) is the upper speed bound and, unless ``speed`` (deg/s) is given, the desired speed
        at power-up, so the unit moves as :meth:`~saccade_sim.rig.PtuSpec.move_duration` times it
        (settling aside); ``min_speed`` (deg/s, at most the desired speed) is the lower bound; the
        rig's base speed and acceleration (deg/s^2) are the unit's. Other keywords go to the class.
        """
        ptu = rig.ptu
        cruise = ptu.max_speed_deg_s if speed is None else speed
        config = cls.from_degrees(
            (ptu.pan_min_deg, ptu.pan_max_deg),
            (ptu.tilt_min_deg, ptu.tilt_max_deg),
            ptu.resolution_deg * ARCSEC_PER_DEGREE,
            max_speed=ptu.max_speed_deg_s,
            min_speed=min(min_speed, cruise),
            base_speed=ptu.base_speed_deg_s,
            speed=cruise,
            accel=ptu.acceleration_deg_s2,
            **kwargs,
        )
        (pan_min, pan_max), (tilt_min, tilt_max) = ptu.pan_limit_steps, ptu.tilt_limit_steps
        return replace(config, pan_min=pan_min, pan_max=pan_max, tilt_min=tilt_min, tilt_max=tilt_max)  # the rig's own steps


@dataclass(frozen=True)
class EmulatorState:
    """The actual state of the emulated unit at ``stamp`` (the emulator's monotonic clock, s)."""

    stamp: float
    pan: float  # degrees
    tilt: float  # degrees
    pan_velocity: float  # degrees/s
    tilt_velocity: float  # degrees/s
    pan_positions: float  # steps, not rounded
    tilt_positions: float
    pan_moving: bool
    tilt_moving: bool
    resetting: bool

    @property
    def moving(self) -> bool:
        """Whether either axis moves."""
        return self.pan_moving or self.tilt_moving


@dataclass
class _Settings:
    speed: int
    accel: int
    base: int
    upper: int
    lower: int


@dataclass
class _Axis:
    letter: str  # "P" or "T"
    word: str  # "Pan" or "Tilt"
    lo: int
    hi: int
    resolution: float
    settings: _Settings
    motion: TrapezoidalAxis
    pending: int | None = None  # target held back in slaved mode
    velocity_mode_speed: int = 0


class _Mode(enum.Enum):
    INDEPENDENT = "I"
    VELOCITY = "V"


@dataclass
class _UnitSettings:
    echo: bool
    verbose: bool
    limits: bool = True
    mode: _Mode = _Mode.INDEPENDENT
    axes: dict[str, _Settings] = field(default_factory=dict)


class _Reset:
    """Runs the reset legs one after another; :meth:`step` returns the final line when done."""

    def __init__(self, axes: Sequence[_Axis], duration: float, now: float) -> None:
        self._axes = list(axes)
        self._legs: deque[tuple[_Axis, float]] = deque((ax, t) for ax in self._axes for t in (ax.hi, ax.lo, 0.0))
        total = 0.0
        for ax in self._axes:
            p = ax.motion.position(now)
            total += abs(ax.hi - p) + (ax.hi - ax.lo) + abs(ax.lo)
        ramp = min(0.05, duration / (4 * len(self._legs)))
        speed = max(total / max(duration - len(self._legs) * ramp, 1e-3), 1.0)
        for ax in self._axes:
            ax.motion.set_speed(speed, now)
            ax.motion.set_accel(speed / ramp)
            ax.motion.set_base_speed(0.0)
        self.current: _Axis | None = None
        self.final = "".join(f"!{ax.letter}!{ax.letter}" for ax in self._axes) + "*"

    def step(self, now: float) -> str | None:
        if self.current is not None and self.current.motion.is_moving(now):
            return None
        if self._legs:
            self.current, target = self._legs.popleft()
            self.current.motion.command(target, now)
            return None
        for ax in self._axes:
            ax.motion.place(0.0, now)
            s = ax.settings
            ax.motion.set_speed(s.speed, now)
            ax.motion.set_accel(s.accel)
            ax.motion.set_base_speed(s.base)
        return self.final


class PtuUnit:  # ~300 lines: the unit's one command interpreter (its replies in ptu_replies, its motion in motion)
    """The emulated unit:
    :meth:`receive` bytes as text, :meth:`poll` as time goes by.

       Both return the text the unit sends (in order). Not thread-safe: the caller serialises.
    """

    def __init__(self, config: EmulatorConfig, now: float) -> None:
        self.config = config
        self._inbuf = ""
        self._queue: deque[tuple[str, str]] = deque()
        self._blocker: Callable[[float], str | None] | None = None
        self._reset: _Reset | None = None
        self._slaved = False
        self.commands_received = 0
        c = config
        self._axes = {
            "P": self._make_axis("P", "Pan", c.pan_min, c.pan_max, c.pan_resolution, now),
            "T": self._make_axis("T", "Tilt", c.tilt_min, c.tilt_max, c.tilt_resolution, now),
        }
        self._unit = _UnitSettings(echo=c.echo, verbose=c.verbose)
        self._saved = self._snapshot()

    def _make_axis(self, letter: str, word: str, lo: int, hi: int, res: float, now: float) -> _Axis:
        c = self.config
        s = _Settings(speed=c.speed, accel=c.accel, base=c.base_speed, upper=c.max_speed, lower=c.min_speed)
        motion = TrapezoidalAxis(speed=s.speed, accel=s.accel, base_speed=s.base, now=now)
        return _Axis(letter, word, lo, hi, res, s, motion)

    # -- the outside ------------------------------------------------------------------------
    def receive(self, text: str, now: float) -> list[str]:
        """Take ``text`` from the line at ``now``; returns what the unit sends in answer."""
        self._feed(text)
        return self.poll(now)

    def poll(self, now: float) -> list[str]:
        """Let time pass to ``now``: limit stops, an awaited motion or reset ending, queued commands."""
        return self._check_mechanical_stops(now) + self._process(now)

    def clear_input(self) -> None:
        """Forget a command half typed."""
        self._inbuf = ""

    def busy(self, now: float) -> bool:
        """Whether something will happen without input (a motion, a wait, a reset)."""
        return self._blocker is not None or any(a.motion.is_moving(now) for a in self._axes.values())

    def state(self, now: float) -> EmulatorState:
        """The actual (not rounded) position and velocity at ``now``."""
        p, t = self._axes["P"], self._axes["T"]
        pp, tp = p.motion.position(now), t.motion.position(now)
        return EmulatorState(
            stamp=now,
            pan=pp * p.resolution / ARCSEC_PER_DEGREE,
            tilt=tp * t.resolution / ARCSEC_PER_DEGREE,
            pan_velocity=p.motion.velocity(now) * p.resolution / ARCSEC_PER_DEGREE,
            tilt_velocity=t.motion.velocity(now) * t.resolution / ARCSEC_PER_DEGREE,
            pan_positions=pp,
            tilt_positions=tp,
            pan_moving=p.motion.is_moving(now),
            tilt_moving=t.motion.is_moving(now),
            resetting=self._reset is not None,
        )

    # -- interpreter ------------------------------------------------------------------------
    def _feed(self, text: str) -> None:
        for ch in text:
            if ch in _DELIMITERS:
                self._queue.append((self._inbuf, ch))
                self._inbuf = ""
            else:
                self._inbuf += ch

    def _process(self, now: float) -> list[str]:
        out: list[str] = []
        if self._blocker is not None:
            done = self._blocker(now)
            if done is None:
                return out
            self._blocker = None
            self._reset = None
            out.append(done + "\r\n")
        while self._queue and self._blocker is None:
            token, delimiter = self._queue.popleft()
            if self._unit.echo:
                out.append(token + delimiter)
            if not token:
                continue
            self.commands_received += 1
            reply = self._execute(token, now)
            if reply is not None:
                out.append(reply + "\r\n")
        return out

    def _check_mechanical_stops(self, now: float) -> list[str]:
        out: list[str] = []
        if self._reset is not None:
            return out
        for ax in self._axes.values():
            p = ax.motion.position(now)
            if p > ax.hi + 0.5 or p < ax.lo - 0.5:
                ax.motion.place(ax.hi if p > ax.hi else ax.lo, now)
                out.append(f"!{ax.letter}")
        return out

    # -- commands ---------------------------------------------------------------------------
    def _ok(self, terse: str, verbose: str) -> str:
        return f"* {verbose}" if self._unit.verbose else f"* {terse}"

    def _execute(self, token: str, now: float) -> str | None:
        t = token.upper()
        if len(t) >= 2 and t[0] in self._axes and t[1] in "POSABULRNX":
            ax, op, arg = self._axes[t[0]], t[1], t[2:]
            if not arg:
                return self._query(ax, op, now)
            if not _INT.match(arg):
                return "! Illegal argument"
            return self._set(ax, op, int(arg), now)
        handler = self._UNIT_COMMANDS.get(t)
        if handler is not None:
            return handler(self, now)
        if re.fullmatch(r"_\d+", t):
            return "*"
        return "! Illegal Command"

    def _query(self, ax: _Axis, op: str, now: float) -> str:
        s = ax.settings
        speed = ax.velocity_mode_speed if self._unit.mode is _Mode.VELOCITY else s.speed
        target = ax.pending if ax.pending is not None else round(ax.motion.target)
        values = {
            "P": round(ax.motion.position(now)),
            "O": target,
            "S": speed,
            "A": s.accel,
            "B": s.base,
            "U": s.upper,
            "L": s.lower,
            "R": f"{ax.resolution:.4f}",
            "N": ax.lo,
            "X": ax.hi,
        }
        value = str(values[op])
        return self._ok(value, words.AXIS_SENTENCES[op].format(axis=ax.word, value=value))

    def _position_error(self, ax: _Axis, target: int) -> str | None:
        if not self._unit.limits:
            return None
        if target > ax.hi:
            return f"! Maximum allowable {ax.word} position is {ax.hi}"
        if target < ax.lo:
            return f"! Minimum allowable {ax.word} position is {ax.lo}"
        return None

    def _set(self, ax: _Axis, op: str, n: int, now: float) -> str:
        s = ax.settings
        if op in "PO":
            base = ax.pending if ax.pending is not None else round(ax.motion.target)
            target = n if op == "P" else base + n
            error = self._position_error(ax, target)
            if error:
                return error
            if self._slaved:
                ax.pending = target
            else:
                ax.motion.command(target, now)
            return "*"
        if op == "S":
            if abs(n) > s.upper:
                return f"! {ax.word} speed cannot exceed {s.upper} positions/sec"
            if self._unit.mode is _Mode.VELOCITY:
                return self._velocity(ax, n, now)
            if n < s.lower:
                return f"! Motor speed cannot be less than {s.lower} pos/sec"
            s.speed = n
            ax.motion.set_speed(n, now)
            return "*"
        if op == "A":
            if n <= 0:
                return "! Illegal argument"
            s.accel = n
            ax.motion.set_accel(n)
            return "*"
        if op == "B":
            if not 0 <= n <= s.upper:
                return "! Illegal argument"
            s.base = n
            ax.motion.set_base_speed(n)
            return "*"
        if op == "U":
            if n > self.config.max_speed:
                return f"! {ax.word} speed cannot exceed {self.config.max_speed} positions/sec"
            if n < max(s.lower, 1):
                return f"! Motor speed cannot be less than {max(s.lower, 1)} pos/sec"
            s.upper = n
            if s.speed > n:
                s.speed = n
                ax.motion.set_speed(n, now)
            return "*"
        if op == "L":
            if not 1 <= n <= s.upper:
                return "! Illegal argument"
            s.lower = n
            return "*"
        return "! Illegal argument"  # R, N, X are read-only

    def _velocity(self, ax: _Axis, n: int, now: float) -> str:
        if n == 0:
            ax.velocity_mode_speed = 0
            ax.motion.halt(now)
            return "*"
        if abs(n) < ax.settings.lower:
            return f"! Motor speed cannot be less than {ax.settings.lower} pos/sec"
        ax.velocity_mode_speed = n
        ax.motion.set_speed(abs(n), now)
        ax.motion.command(ax.hi if n > 0 else ax.lo, now)
        return "*"

    def _await(self, now: float) -> str | None:
        for ax in self._axes.values():
            if ax.pending is not None:
                ax.motion.command(ax.pending, now)
                ax.pending = None

        def done(t: float) -> str | None:
            return None if any(a.motion.is_moving(t) for a in self._axes.values()) else "*"

        result = done(now)
        if result is None:
            self._blocker = done
        return result

    def _set_slaved(self, slaved: bool) -> str:
        self._slaved = slaved
        return "*"

    def _halt(self, letters: str, now: float) -> str:
        for letter in letters:
            ax = self._axes[letter]
            ax.pending = None
            ax.velocity_mode_speed = 0
            ax.motion.halt(now)
        return "*"

    def _start_reset(self, letters: str, now: float) -> str | None:
        self._reset = _Reset([self._axes[c] for c in letters], self.config.reset_duration, now)
        self._blocker = self._reset.step
        return None

    def _flag(self, name: str, value: object) -> str:
        setattr(self._unit, name, value)
        return "*"

    def _snapshot(self) -> _UnitSettings:
        u = self._unit
        axes = {k: replace(a.settings) for k, a in self._axes.items()}
        return _UnitSettings(u.echo, u.verbose, u.limits, u.mode, axes)

    def _restore(self, saved: _UnitSettings, now: float) -> str:
        self._unit = replace(saved, axes={})
        for k, ax in self._axes.items():
            ax.settings = replace(saved.axes[k])
            ax.motion.set_speed(ax.settings.speed, now)
            ax.motion.set_accel(ax.settings.accel)
            ax.motion.set_base_speed(ax.settings.base)
        return "*"

    def _factory(self, now: float) -> str:
        c = self.config
        factory = _UnitSettings(echo=c.echo, verbose=c.verbose)
        factory.axes = {k: _Settings(c.speed, c.accel, c.base_speed, c.max_speed, c.min_speed) for k in self._axes}
        return self._restore(factory, now)

    def _save(self) -> str:
        self._saved = self._snapshot()
        return "*"

    def _help(self) -> str:
        lines = [
            "PTU-D46 emulator commands (case-insensitive, ended by space or CR):",
            "PP TP [n] position, PO TO n offset, PS TS [n] speed, PA TA [n] acceleration,",
            "PB TB [n] base speed, PU TU PL TL [n] speed bounds, PR TR resolution, PN PX TN TX limits,",
            "A await, I immediate, S slaved, H HP HT halt, R RP RT reset, E ED EE echo, F FT FV feedback,",
            "L LE LD limits, C CI CV speed control, V version, O voltage/temperature, DS DR DF defaults",
        ]
        return "\r\n".join(lines) + "\r\n*"

    _UNIT_COMMANDS: ClassVar[dict[str, Callable[[PtuUnit, float], str | None]]] = {
        "A": lambda self, now: self._await(now),
        "I": lambda self, now: self._set_slaved(False),
        "S": lambda self, now: self._set_slaved(True),
        "H": lambda self, now: self._halt("PT", now),
        "HP": lambda self, now: self._halt("P", now),
        "HT": lambda self, now: self._halt("T", now),
        "R": lambda self, now: self._start_reset("TP", now),
        "RP": lambda self, now: self._start_reset("P", now),
        "RT": lambda self, now: self._start_reset("T", now),
        "RE": lambda self, now: "*",
        "RD": lambda self, now: "*",
        "ED": lambda self, now: self._flag("echo", False),
        "EE": lambda self, now: self._flag("echo", True),
        "E": lambda self, now: f"* {words.ECHO[self._unit.echo]}",  # the mode queries answer a sentence in both modes
        "F": lambda self, now: f"* {words.FEEDBACK[self._unit.verbose]}",
        "FT": lambda self, now: self._flag("verbose", False),
        "FV": lambda self, now: self._flag("verbose", True),
        "L": lambda self, now: f"* {words.LIMITS[self._unit.limits]}",
        "LE": lambda self, now: self._flag("limits", True),
        "LD": lambda self, now: self._flag("limits", False),
        "C": lambda self, now: f"* {words.CONTROL_MODE['independent' if self._unit.mode is _Mode.INDEPENDENT else 'velocity']}",
        "CI": lambda self, now: self._flag("mode", _Mode.INDEPENDENT),
        "CV": lambda self, now: self._flag("mode", _Mode.VELOCITY),
        "V": lambda self, now: f"* {self.config.firmware}",
        "O": lambda self, now: self._ok("120,78,78", words.voltage(12.0, 78.0)),
        "?": lambda self, now: self._help(),
        "DS": lambda self, now: self._save(),
        "DR": lambda self, now: self._restore(self._saved, now),
        "DF": lambda self, now: self._factory(now),
    }
