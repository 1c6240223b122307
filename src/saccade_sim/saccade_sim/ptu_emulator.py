"""A PTU-D46 pan-tilt unit emulated on a pseudo-terminal, speaking the unit's ASCII protocol.

A driver opens :meth:`PtuEmulator.start`'s path (or the ``link_path`` symlink to it) exactly like
the unit's serial port. Motion happens in real time under the speed and acceleration limits
(:mod:`saccade_sim.motion`); :meth:`PtuEmulator.state` gives the simulator the *actual* position at
any instant, also mid-move.

Units: positions (steps) on the wire, as on the unit; resolution in arc-seconds per position
(default 46.2857", i.e. 0.0129 deg: the paper's unit); speeds in positions/s. Angles from
:meth:`PtuEmulator.position_deg` are ``positions * resolution / 3600`` in the unit's own sign
(the simulator decides how the unit is mounted).

Protocol (PTU-D46 User's Manual v2.14): commands case-insensitive, ended by a space, CR or LF,
several to a line. Echo on (``EE``) and verbose feedback (``FV``) at power-up, as the unit. Replies
``*``, ``* <value>`` (terse) or ``* <sentence>`` (verbose), ``! <message>`` in the unit's words,
each ended by CR LF; a query echoed with a space terminator therefore reads ``PP * 0``. Implemented:
``PP TP PO TO PS TS PA TA PB TB PU TU PL TL PR TR PN TN PX TX`` (queries and, where writable,
``<cmd><int>``), ``A I S H HP HT R RP RT RE RD ED EE F FT FV L LE LD C CI CV V O ? DS DR DF _<n>``.

Documented behaviour where the manual leaves room:

* ``PO`` offsets from the commanded target (the position, once at rest).
* Limit enforcement off (``LD``): targets beyond ``PN``/``PX`` are accepted; the axis runs into
  its mechanical stop at the limit, halts at once there and the unit sends ``!P`` / ``!T`` (no
  line end) asynchronously. The same happens if an on-the-fly re-target overshoots a limit.
* Pure velocity mode (``CV``): ``PS<n>`` is a signed speed, the axis runs toward the limit in that
  direction; ``PS0`` halts it.
* Reset (``R``/``RP``/``RT``): tilt then pan run to their maximum, their minimum and back to 0 in
  real time (``reset_duration`` s in all), then ``!T!T!P!P*`` (as many markers as axes reset).
  Commands that follow wait, as on the unit; so do commands after ``A`` until the motion ends.
* :meth:`PtuEmulator.stop` then :meth:`PtuEmulator.start` is an unplug/replug (the port vanishes,
  the unit keeps its state); a new instance is a power cycle.
"""

from __future__ import annotations

import argparse
import enum
import math
import os
import re
import select
import signal
import threading
import time
import tty
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from .motion import TrapezoidalAxis

__all__ = ["EmulatorConfig", "EmulatorState", "PtuEmulator", "main"]

ARCSEC_PER_DEGREE = 3600.0
DEFAULT_FIRMWARE = "Pan-Tilt Controller v2.14.0, (C)2006 Directed Perception, Inc., All Rights Reserved"
_INT = re.compile(r"^[-+]?\d+$")
_DELIMITERS = " \r\n"
_PACING_CHUNK = 8  # bytes written at once when pacing: replies arrive in pieces, as on a line


@dataclass(frozen=True)
class EmulatorConfig:
    """What the emulated unit is: limits in positions, resolution in arc-seconds per position.

    Speeds in positions/s: ``max_speed``/``min_speed`` are the upper/lower bounds at power-up
    (``PU``/``PL``), ``speed`` the desired speed (``PS``), ``base_speed`` the start-up speed
    (``PB``); ``accel`` in positions/s^2. ``reset_duration`` (s) is how long ``R`` takes.
    ``baudrate`` paces the output like a 9600-baud line (``None``: as fast as the pty goes).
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
            res = getattr(self, f"{axis}_resolution")
            if not (math.isfinite(res) and res > 0):
                raise ValueError(f"{axis}_resolution must be > 0 arc-seconds per position, got {res!r}")
        if not 1 <= self.min_speed <= self.speed <= self.max_speed:
            raise ValueError(
                "speeds must satisfy 1 <= min_speed <= speed <= max_speed positions/s, got "
                f"{self.min_speed!r} <= {self.speed!r} <= {self.max_speed!r}"
            )
        if not 0 <= self.base_speed <= self.max_speed:
            raise ValueError(f"base_speed must be within 0..{self.max_speed} positions/s, got {self.base_speed!r}")
        if self.accel <= 0:
            raise ValueError(f"accel must be > 0 positions/s^2, got {self.accel!r}")
        if not self.reset_duration > 0:
            raise ValueError(f"reset_duration must be > 0 s, got {self.reset_duration!r}")
        if self.baudrate is not None and self.baudrate <= 0:
            raise ValueError(f"baudrate must be > 0 or None, got {self.baudrate!r}")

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
            return int(math.trunc(deg * per_deg))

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


class PtuEmulator:
    """A PTU-D46 on a pseudo-terminal; see the module docstring for the protocol it serves.

    ``link_path``: a symlink created (or replaced) at :meth:`start` pointing at the pty, and
    removed at :meth:`stop`, so a driver can reopen "the same device" after a restart.
    ``clock``: monotonic seconds (injectable for tests of the motion; the serving thread waits in
    real time).
    """

    def __init__(
        self,
        config: EmulatorConfig | None = None,
        *,
        link_path: str | os.PathLike[str] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config or EmulatorConfig()
        self._link = Path(link_path) if link_path is not None else None
        self._clock = clock
        self._lock = threading.RLock()
        self._write_lock = threading.Lock()
        self._master: int | None = None
        self._slave: int | None = None
        self._wake: tuple[int, int] | None = None
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        self._slave_path: str | None = None
        self._silent = False
        self._inbuf = ""
        self._queue: deque[tuple[str, str]] = deque()
        self._blocker: Callable[[float], str | None] | None = None
        self._reset: _Reset | None = None
        self._slaved = False
        self.commands_received = 0
        c = self.config
        now = clock()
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

    # -- life cycle -------------------------------------------------------------------------
    @property
    def slave_path(self) -> str | None:
        """The pty device path while running, else ``None``."""
        return self._slave_path

    @property
    def link_path(self) -> str | None:
        """The symlink path, if one was asked for."""
        return str(self._link) if self._link is not None else None

    @property
    def port(self) -> str:
        """What a driver should open: the link if any, else the pty path (running only)."""
        if self._slave_path is None:
            raise RuntimeError("the emulator is not running: call start() first")
        return self.link_path or self._slave_path

    def start(self) -> str:
        """Open the pty and serve it in a background thread; returns the pty's path."""
        if self._thread is not None:
            raise RuntimeError(f"the emulator is already running on {self._slave_path}")
        master, slave = os.openpty()
        tty.setraw(slave)  # raw, no echo, no CR/LF translation: bytes pass as on a serial line
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self._slave_path = os.ttyname(slave)
        self._wake = os.pipe()
        if self._link is not None:
            tmp = self._link.with_name(f".{self._link.name}.{os.getpid()}.tmp")
            tmp.unlink(missing_ok=True)
            os.symlink(self._slave_path, tmp)
            os.replace(tmp, self._link)
        self._inbuf = ""
        self._queue.clear()
        self._running.set()
        self._thread = threading.Thread(target=self._serve, name=f"ptu-emulator {self._slave_path}", daemon=True)
        self._thread.start()
        return self._slave_path

    def stop(self) -> None:
        """Stop serving and close the pty (the port vanishes); removes ``link_path``. Idempotent."""
        thread, self._thread = self._thread, None
        if thread is None:
            return
        self._running.clear()
        assert self._wake is not None
        os.write(self._wake[1], b"x")
        thread.join(timeout=5.0)
        if self._link is not None and self._link.is_symlink() and os.readlink(self._link) == self._slave_path:
            self._link.unlink()
        with self._write_lock:
            for fd in (self._master, self._slave, *self._wake):
                if fd is not None:
                    os.close(fd)
            self._master = self._slave = self._wake = None
        self._slave_path = None

    def __enter__(self) -> PtuEmulator:
        if self._thread is None:
            self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- what the simulator reads -----------------------------------------------------------
    def state(self) -> EmulatorState:
        """The actual (not rounded) position and velocity now."""
        with self._lock:
            now = self._clock()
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

    def position_deg(self) -> tuple[float, float]:
        """``(pan, tilt)`` in degrees, now."""
        s = self.state()
        return s.pan, s.tilt

    # -- fault injection --------------------------------------------------------------------
    def inject(self, data: bytes) -> None:
        """Write raw bytes to the line now (garbage, a partial line, an unsolicited message)."""
        self._write(bytes(data))

    def send_line(self, text: str) -> None:
        """Send an unsolicited line, ``text`` + CR LF."""
        self._write(text.encode("latin-1") + b"\r\n")

    def set_silent(self, silent: bool) -> None:
        """Go silent (ignore everything received, answer nothing) or come back."""
        with self._lock:
            self._silent = bool(silent)
            self._inbuf = ""

    # -- serving ----------------------------------------------------------------------------
    def _write(self, data: bytes) -> None:
        """Write ``data`` to the line; paced at ``baudrate`` in small chunks (10 bits a byte)."""
        baud = self.config.baudrate
        step = _PACING_CHUNK if baud else max(len(data), 1)
        for i in range(0, len(data), step):
            chunk = data[i : i + step]
            size = len(chunk)
            with self._write_lock:
                master = self._master
                if master is None:
                    return
                try:
                    while chunk:
                        chunk = chunk[os.write(master, chunk) :]
                except OSError:
                    return  # nobody reads the line (buffer full) or it closed: the bytes are lost
            if baud:
                time.sleep(size * 10.0 / baud)

    def _serve(self) -> None:
        assert self._master is not None and self._wake is not None
        master, wake = self._master, self._wake[0]
        while self._running.is_set():
            with self._lock:
                busy = self._blocker is not None or any(a.motion.is_moving(self._clock()) for a in self._axes.values())
            try:
                ready, _, _ = select.select([master, wake], [], [], 0.002 if busy else 0.05)
            except (OSError, ValueError):
                return
            data = b""
            if master in ready:
                try:
                    data = os.read(master, 4096)
                except BlockingIOError:
                    data = b""
                except OSError:
                    return
            if wake in ready:
                os.read(wake, 64)
            out: list[str] = []
            with self._lock:
                now = self._clock()
                out += self._check_mechanical_stops(now)
                if data and not self._silent:
                    self._feed(data.decode("latin-1"))
                out += self._process(now)
            for text in out:
                self._write(text.encode("latin-1"))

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
        out = []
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
        s, w = ax.settings, ax.word
        if op == "P":
            n = int(round(ax.motion.position(now)))
            return self._ok(str(n), f"Current {w} position is {n}")
        if op == "O":
            return "! Illegal argument"
        values: dict[str, tuple[str, str]] = {
            "S": (str(ax.velocity_mode_speed if self._unit.mode is _Mode.VELOCITY else s.speed), f"Target {w} speed is {{}} positions/sec"),
            "A": (str(s.accel), f"{w} acceleration is {{}} positions/sec^2"),
            "B": (str(s.base), f"{w} base speed is {{}} positions/sec"),
            "U": (str(s.upper), f"Maximum {w} speed is {{}} positions/sec"),
            "L": (str(s.lower), f"Minimum {w} speed is {{}} positions/sec"),
            "R": (f"{ax.resolution:.4f}", f"{w} resolution is {{}} seconds arc per position"),
            "N": (str(ax.lo), f"Minimum {w} position is {{}}"),
            "X": (str(ax.hi), f"Maximum {w} position is {{}}"),
        }
        value, sentence = values[op]
        return self._ok(value, sentence.format(value))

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
            base = ax.pending if ax.pending is not None else int(round(ax.motion.target))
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
        return _UnitSettings(u.echo, u.verbose, u.limits, u.mode, {k: replace(a.settings) for k, a in self._axes.items()})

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
            "A await, I immediate, S slaved, H HP HT halt, R RP RT reset, ED EE echo, F FT FV feedback,",
            "L LE LD limits, C CI CV speed control, V version, O voltage/temperature, DS DR DF defaults",
        ]
        return "\r\n".join(lines) + "\r\n*"

    _UNIT_COMMANDS: dict[str, Callable[[PtuEmulator, float], str | None]] = {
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
        "F": lambda self, now: self._ok("V" if self._unit.verbose else "T", "Verbose ASCII feedback mode"),
        "FT": lambda self, now: self._flag("verbose", False),
        "FV": lambda self, now: self._flag("verbose", True),
        "L": lambda self, now: self._ok(
            "E" if self._unit.limits else "D", f"Position limits are {'enabled' if self._unit.limits else 'disabled'}"
        ),
        "LE": lambda self, now: self._flag("limits", True),
        "LD": lambda self, now: self._flag("limits", False),
        "C": lambda self, now: self._ok(
            self._unit.mode.value,
            "independent (default) speed control mode"
            if self._unit.mode is _Mode.INDEPENDENT
            else "pure velocity speed control mode",
        ),
        "CI": lambda self, now: self._flag("mode", _Mode.INDEPENDENT),
        "CV": lambda self, now: self._flag("mode", _Mode.VELOCITY),
        "V": lambda self, now: f"* {self.config.firmware}",
        "O": lambda self, now: self._ok("120,78,78", "Input voltage is 12.0 volts, temperature is 78 F"),
        "?": lambda self, now: self._help(),
        "DS": lambda self, now: self._save(),
        "DR": lambda self, now: self._restore(self._saved, now),
        "DF": lambda self, now: self._factory(now),
    }


def _parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m saccade_sim.ptu_emulator", description="Serve an emulated PTU-D46 on a pseudo-terminal."
    )
    p.add_argument("--link", help="create/replace this symlink to the pty (e.g. /tmp/ptu)")
    p.add_argument("--pan-limits", type=float, nargs=2, default=(-90.0, 90.0), metavar=("MIN", "MAX"), help="degrees")
    p.add_argument("--tilt-limits", type=float, nargs=2, default=(-47.0, 31.0), metavar=("MIN", "MAX"), help="degrees")
    p.add_argument("--resolution", type=float, default=46.2857, help="arc-seconds per position")
    p.add_argument("--max-speed", type=float, default=150.0, help="deg/s")
    p.add_argument("--speed", type=float, default=60.0, help="desired speed at power-up, deg/s")
    p.add_argument("--accel", type=float, default=200.0, help="deg/s^2")
    p.add_argument("--reset-duration", type=float, default=3.0, help="seconds")
    p.add_argument("--baud", type=int, default=9600, help="output pacing in baud (0: none)")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: serve until interrupted; prints the pty path (and the link) on stdout."""
    args = _parse_args(argv)
    config = EmulatorConfig.from_degrees(
        tuple(args.pan_limits),
        tuple(args.tilt_limits),
        args.resolution,
        max_speed=args.max_speed,
        speed=args.speed,
        accel=args.accel,
        reset_duration=args.reset_duration,
        baudrate=args.baud or None,
    )
    emulator = PtuEmulator(config, link_path=args.link)
    path = emulator.start()
    print(path if args.link is None else f"{path} (linked from {args.link})", flush=True)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        stop.wait()
    finally:
        emulator.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
