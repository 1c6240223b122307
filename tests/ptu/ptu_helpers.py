"""Helpers of the PTU tests: a fast emulator config, a hand-driven clock, a raw serial port."""

from __future__ import annotations

import time

import serial

from saccade_sim.ptu_emulator import EmulatorConfig

# Fast unit for tests: 20000 positions/s (257 deg/s), 200000 positions/s^2, no output pacing.
FAST = EmulatorConfig(max_speed=40000, speed=20000, accel=200000, base_speed=1000, reset_duration=0.3, baudrate=None)


class FakeClock:
    """A monotonic clock the test moves by hand."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += dt


class RawPort:
    """A plain pyserial port on the emulator's pty, for protocol-level tests."""

    def __init__(self, path: str) -> None:
        self.serial = serial.serial_for_url(path, baudrate=9600, timeout=0.02)

    def send(self, text: str) -> None:
        self.serial.write(text.encode("ascii"))

    def lines(self, n: int, timeout: float = 2.0) -> list[str]:
        """The next ``n`` lines (CR LF stripped); fails if they do not come within ``timeout``."""
        buf = b""
        deadline = time.monotonic() + timeout
        while buf.count(b"\n") < n:
            assert time.monotonic() < deadline, f"only {buf!r} within {timeout} s, wanted {n} lines"
            buf += self.serial.read(max(1, self.serial.in_waiting))
        parts = buf.split(b"\n")
        assert parts[n] == b"", f"more than {n} lines: {buf!r}"
        return [p.decode("latin-1").rstrip("\r") for p in parts[:n]]

    def ask(self, text: str, n: int = 1, timeout: float = 2.0) -> list[str]:
        self.send(text)
        return self.lines(n, timeout)

    def silence(self, seconds: float = 0.1) -> bytes:
        """Whatever arrives within ``seconds`` (expected: nothing)."""
        end = time.monotonic() + seconds
        buf = b""
        while time.monotonic() < end:
            buf += self.serial.read(max(1, self.serial.in_waiting))
        return buf

    def close(self) -> None:
        self.serial.close()
