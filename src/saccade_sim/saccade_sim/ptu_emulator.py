"""A PTU-D46 pan-tilt unit emulated on a pseudo-terminal, speaking the unit's ASCII protocol.

A driver opens :meth:`PtuEmulator.start`'s path (or the ``link_path`` symlink to it) exactly like
the unit's serial port. The unit itself (commands, replies in the unit's words, motion in real
time under speed and acceleration limits) is :class:`saccade_sim.ptu_unit.PtuUnit`, whose
docstring lists the protocol served; :meth:`PtuEmulator.state` gives the simulator the *actual*
position at any instant, also mid-move.

Units: positions (steps) on the wire, as on the unit; resolution in arc-seconds per position
(default 46.2857", i.e. 0.0129 deg: the paper's unit). Angles from :meth:`PtuEmulator.position_deg`
are ``positions * resolution / 3600`` in the unit's own sign (the simulator decides how the unit is
mounted).

:meth:`PtuEmulator.stop` then :meth:`PtuEmulator.start` is an unplug/replug (the port vanishes,
the unit keeps its state); a new instance is a power cycle. Fault hooks for tests:
:meth:`~PtuEmulator.inject` (raw bytes: noise, partial lines, ``!P``), :meth:`~PtuEmulator.send_line`
(an unsolicited line), :meth:`~PtuEmulator.set_silent` (a unit that stops answering).

CLI: ``python -m saccade_sim.ptu_emulator [--rig NAME] [--link /tmp/ptu] [--pan-limits MIN MAX] ...``
emulates the PTU of a rig file (default ``bumblebee_ptu_d46``, :meth:`EmulatorConfig.from_rig`: its
limits, resolution, speed and acceleration; options override them), prints the pty path and serves
until interrupted.

The line is paced both ways at the configured ``baudrate`` (10 bits a byte; ``--baud 0``: unpaced): a
driver's write lands in the pty at once, but the unit has each byte only a character time after the
one before, and each command acts once its delimiter has arrived: of ``PP1200 TP-300 `` written at
9600 baud, the pan starts 7.3 ms later and the tilt 14.6 ms; replies leave on their own schedule, one
after another, while the incoming line keeps being read.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import queue
import select
import signal
import threading
import time
import tty
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path

from saccade_core.validation import positive_number

from .ptu_unit import ARCSEC_PER_DEGREE, EmulatorConfig, EmulatorState, PtuUnit
from .rig import load_rig

__all__ = ["EmulatorConfig", "EmulatorState", "PtuEmulator", "config_from_args", "main", "parse_args"]

_PACING_CHUNK = 8  # bytes written at once when pacing: replies arrive in pieces, as on a line


def _check_link_path(link: Path) -> None:
    """Refuse to replace anything at ``link`` but an earlier pty link: a symlink into ``/dev`` or a dangling one.

    The emulator replaces its link atomically and removes it when it stops; a regular file, a
    directory, or a symlink to something else at that path is someone else's and stays.
    """
    if not os.path.lexists(link):
        return
    if not link.is_symlink():
        raise ValueError(f"refusing to replace {link}: it exists and is not a symlink to a pty")
    target = os.readlink(link)
    if target.startswith("/dev/") or not os.path.exists(link):
        return
    raise ValueError(f"refusing to replace {link}: it is a symlink to {target!r}, not to a pty")


class PtuEmulator:
    """A PTU-D46 on a pseudo-terminal, serving :class:`~saccade_sim.ptu_unit.PtuUnit`'s protocol.

    ``link_path``: a symlink created (or replaced) at :meth:`start` pointing at the pty, and
    removed at :meth:`stop`, so a driver can reopen "the same device" after a restart.
    ``clock``: monotonic seconds (injectable for tests of the motion; the serving thread waits in
    real time). ``on_command``: called on the serving thread after the unit took up commands (keep it
    short: the line waits for it).
    """

    def __init__(
        self,
        config: EmulatorConfig | None = None,
        *,
        link_path: str | os.PathLike[str] | None = None,
        clock: Callable[[], float] = time.monotonic,
        on_command: Callable[[], None] | None = None,
    ) -> None:
        self.config = config or EmulatorConfig()
        self._on_command = on_command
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
        self._tx_free = 0.0  # when the outgoing line has sent its last queued byte (time.monotonic)
        self._rx: deque[tuple[float, str]] = deque()  # bytes on their way in: (when the unit has each, the byte)
        self._rx_free = 0.0  # when the incoming line has carried its last byte
        self.unit = PtuUnit(self.config, clock())

    # -- life cycle -------------------------------------------------------------------------
    @property
    def commands_received(self) -> int:
        """How many commands the unit has taken up (for tests: was anything sent?)."""
        return self.unit.commands_received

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
        if self._link is not None:
            _check_link_path(self._link)
        master, slave = os.openpty()
        tty.setraw(slave)  # raw, no echo, no CR/LF translation: bytes pass as on a serial line
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self._slave_path = os.ttyname(slave)
        self._wake = os.pipe()
        if self._link is not None:
            self._link.parent.mkdir(parents=True, exist_ok=True)
            tmp = self._link.with_name(f".{self._link.name}.{os.getpid()}.tmp")
            tmp.unlink(missing_ok=True)
            os.symlink(self._slave_path, tmp)
            os.replace(tmp, self._link)
        self.unit.clear_input()
        self._rx.clear()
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
            return self.unit.state(self._clock())

    def now(self) -> float:
        """The emulator's clock, seconds (monotonic)."""
        return self._clock()

    def state_at(self, when: float) -> EmulatorState:
        """The state at ``when`` (the emulator's clock) as the current motion plan has it: exact within the plan (also
        ahead of now), and before the latest command the position that command started from."""
        with self._lock:
            return self.unit.state(when)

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
            self._rx.clear()
            self.unit.clear_input()

    # -- serving ----------------------------------------------------------------------------
    def _char_time(self) -> float:
        """Seconds one byte takes on the line (10 bits: 8N1), 0 when unpaced."""
        baud = self.config.baudrate
        return 10.0 / baud if baud else 0.0

    def _write(self, data: bytes) -> None:
        """Write ``data`` to the line; paced at ``baudrate`` in small chunks (10 bits a byte), each written once its
        last byte would have crossed the line: no byte arrives sooner than on a real serial line, and a reply
        queued behind another starts when that one's last byte has left (the outgoing line's own schedule)."""
        char = self._char_time()
        step = _PACING_CHUNK if char else max(len(data), 1)
        with self._write_lock:  # the outgoing line's schedule: after what is already on its way
            start = max(time.monotonic(), self._tx_free)
            self._tx_free = start + len(data) * char
        for i in range(0, len(data), step):
            chunk = data[i : i + step]
            if char:  # on a schedule from the first byte, so oversleeping does not add up
                time.sleep(max(start + (i + len(chunk)) * char - time.monotonic(), 0.0))
            with self._write_lock:
                master = self._master
                if master is None:
                    return
                try:
                    while chunk:
                        chunk = chunk[os.write(master, chunk) :]
                except OSError:
                    return  # nobody reads the line (buffer full) or it closed: the bytes are lost

    def _arrive(self, data: bytes, now: float) -> None:
        """Put bytes just read on their way in: at ``baudrate`` the unit has the ``k``-th byte of a burst ``k``
        character times after the line was free (a driver's write lands in the pty at once; on a serial line
        each byte takes its time, and a command acts when its delimiter arrives)."""
        char = self._char_time()
        start = max(now, self._rx_free)
        for k, byte in enumerate(data.decode("latin-1"), start=1):
            self._rx.append((start + k * char, byte))
        self._rx_free = start + len(data) * char

    def _arrived(self, now: float) -> str:
        """The bytes on their way in that have reached the unit by ``now``."""
        text = []
        while self._rx and self._rx[0][0] <= now:
            text.append(self._rx.popleft()[1])
        return "".join(text)

    def _serve(self) -> None:
        assert self._master is not None and self._wake is not None
        master, wake = self._master, self._wake[0]
        replies: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
        writer = threading.Thread(target=self._send_replies, args=(replies,), name="ptu-emulator replies", daemon=True)
        writer.start()
        try:
            self._serve_line(master, wake, replies)
        finally:
            replies.put(None)
            writer.join(timeout=5.0)

    def _send_replies(self, replies: queue.SimpleQueue[bytes | None]) -> None:
        """The outgoing line: the unit's replies in order, paced, while the incoming line keeps being read."""
        while (data := replies.get()) is not None:
            self._write(data)

    def _serve_line(self, master: int, wake: int, replies: queue.SimpleQueue[bytes | None]) -> None:
        while self._running.is_set():
            with self._lock:
                timeout = 0.002 if self.unit.busy(self._clock()) else 0.05
                if self._rx:
                    timeout = min(timeout, max(self._rx[0][0] - time.monotonic(), 0.0))
            try:
                ready, _, _ = select.select([master, wake], [], [], timeout)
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
            with self._lock:
                if data and not self._silent:
                    self._arrive(data, time.monotonic())
                text = self._arrived(time.monotonic())
                now = self._clock()
                taken = self.unit.commands_received
                out = self.unit.receive(text, now) if text else self.unit.poll(now)
                taken = self.unit.commands_received - taken
            for reply in out:
                replies.put(reply.encode("latin-1"))
            if taken and self._on_command is not None:
                self._on_command()


def _positive(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from exc
    try:
        return positive_number("value", value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}") from exc


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m saccade_sim.ptu_emulator",
        description="Serve an emulated PTU-D46 on a pseudo-terminal, built from a rig file (its ptu section); the options below override the rig's values.",
    )
    p.add_argument("--link", help="create/replace this symlink to the pty (e.g. /tmp/ptu)")
    p.add_argument("--rig", default="bumblebee_ptu_d46", help="rig name in config/rigs or a YAML path (default: %(default)s)")
    p.add_argument("--pan-limits", type=float, nargs=2, metavar=("MIN", "MAX"), help="degrees (default: the rig's)")
    p.add_argument("--tilt-limits", type=float, nargs=2, metavar=("MIN", "MAX"), help="degrees (default: the rig's)")
    p.add_argument("--resolution", type=_positive, help="arc-seconds per position (default: the rig's)")
    p.add_argument("--max-speed", type=_positive, help="deg/s (default: the rig's)")
    p.add_argument("--speed", type=_positive, help="desired speed at power-up, deg/s (default: the maximum speed)")
    p.add_argument("--accel", type=_positive, help="deg/s^2 (default: the rig's)")
    p.add_argument("--reset-duration", type=float, default=3.0, help="seconds")
    p.add_argument("--baud", type=int, default=9600, help="line speed in baud, both ways (0: unpaced)")
    return p.parse_args(argv)


def config_from_args(args: argparse.Namespace) -> EmulatorConfig:
    """The emulated unit of ``args.rig``'s PTU, with the values given on the command line instead of the rig's."""
    rig = load_rig(args.rig)
    overrides: dict[str, float] = {}
    if args.pan_limits is not None:
        overrides.update(pan_min_deg=args.pan_limits[0], pan_max_deg=args.pan_limits[1])
    if args.tilt_limits is not None:
        overrides.update(tilt_min_deg=args.tilt_limits[0], tilt_max_deg=args.tilt_limits[1])
    if args.resolution is not None:
        overrides["resolution_deg"] = args.resolution / ARCSEC_PER_DEGREE
    if args.max_speed is not None:
        overrides["max_speed_deg_s"] = args.max_speed
    if args.accel is not None:
        overrides["acceleration_deg_s2"] = args.accel
    if overrides:
        rig = dataclasses.replace(rig, ptu=dataclasses.replace(rig.ptu, **overrides))
    return EmulatorConfig.from_rig(rig, speed=args.speed, reset_duration=args.reset_duration, baudrate=args.baud or None)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: serve until interrupted; prints the pty path (and the link) on stdout."""
    args = parse_args(argv)
    config = config_from_args(args)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):  # before the path is printed: a caller may stop us right after reading it
        signal.signal(sig, lambda *_: stop.set())
    emulator = PtuEmulator(config, link_path=args.link)
    path = emulator.start()
    print(path if args.link is None else f"{path} (linked from {args.link})", flush=True)
    try:
        stop.wait()
    finally:
        emulator.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
