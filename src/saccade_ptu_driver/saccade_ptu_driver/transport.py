"""Byte transports to a PTU and a line reader over them.

:class:`Transport` is what :class:`~saccade_ptu_driver.driver.PtuDriver` needs: open, close, write
bytes, read whatever arrives within a timeout. :class:`SerialTransport` implements it with
pyserial's ``serial_for_url``, so a device (``/dev/ttyUSB0``), a pseudo-terminal or a symlink to
one (``/tmp/ptu``), and URLs (``socket://host:4000``, ``rfc2217://...``, ``loop://``) all work.
Low-level failures (``serial.SerialException``, ``OSError``) become
:class:`~saccade_ptu_driver.errors.PtuConnectionError` raised ``from`` them.

:class:`LineReader` assembles lines (ended by ``\\n``) with timeouts and keeps a partial line
across calls, so a reply split over several reads, or one that has not ended yet, is never lost.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any, Protocol, runtime_checkable

import serial

from saccade_core.validation import integer, positive_number

from .errors import PtuConnectionError

__all__ = ["LineReader", "SerialTransport", "Transport"]


@runtime_checkable
class Transport(Protocol):
    """A byte stream to the unit."""

    @property
    def description(self) -> str:
        """Where it leads (a device path or URL), for messages."""
        ...

    @property
    def is_open(self) -> bool:
        """Whether :meth:`open` succeeded and :meth:`close` was not called since."""
        ...

    def open(self) -> None:
        """(Re)open the stream; :class:`PtuConnectionError` if that fails."""
        ...

    def close(self) -> None:
        """Close the stream; never raises, idempotent."""
        ...

    def write(self, data: bytes) -> None:
        """Send ``data``; :class:`PtuConnectionError` if the stream failed."""
        ...

    def read(self, timeout: float) -> bytes:
        """Whatever arrives within ``timeout`` seconds (at least one byte, else ``b""``).

        ``timeout=0`` returns only what is already waiting. :class:`PtuConnectionError` if the
        stream failed or vanished.
        """
        ...


class SerialTransport:
    """:class:`Transport` over ``serial.serial_for_url`` (device paths, ptys, pyserial URLs).

    ``baudrate`` defaults to the PTU-D46's 9600 (8N1, no handshake); ``write_timeout`` (s) bounds
    a blocked write; ``read_slice`` (s) is the longest a single low-level read blocks, which bounds
    how far past its deadline :meth:`read` may return. Extra keyword arguments go to
    ``serial_for_url``.
    """

    def __init__(
        self,
        url: str,
        *,
        baudrate: int = 9600,
        write_timeout: float = 2.0,
        read_slice: float = 0.02,
        **serial_kwargs: Any,
    ) -> None:
        if not isinstance(url, str) or not url:
            raise ValueError(f"url must be a non-empty device path or pyserial URL, got {url!r}")
        integer("baudrate", baudrate, minimum=1)
        positive_number("read_slice", read_slice, unit="s")
        self._url = url
        self._baudrate = int(baudrate)
        self._write_timeout = float(write_timeout)
        self._read_slice = float(read_slice)
        self._kwargs = serial_kwargs
        self._serial: serial.Serial | None = None

    @property
    def description(self) -> str:
        """The device path or URL."""
        return self._url

    @property
    def baudrate(self) -> int:
        """The line's speed, bits/s (what a reply of ``n`` characters takes: ``10 n / baudrate`` s at 8N1)."""
        return self._baudrate

    @property
    def is_open(self) -> bool:
        """Whether the port is open."""
        return self._serial is not None and bool(self._serial.is_open)

    def open(self) -> None:
        """Open (or reopen) the port at the same path/URL; :class:`PtuConnectionError` on failure."""
        self.close()
        try:
            self._serial = serial.serial_for_url(
                self._url,
                baudrate=self._baudrate,
                bytesize=serial.EIGHTBITS,
                parity=serial.PARITY_NONE,
                stopbits=serial.STOPBITS_ONE,
                timeout=self._read_slice,
                write_timeout=self._write_timeout,
                **self._kwargs,
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise PtuConnectionError(f"cannot open PTU port {self._url!r}: {exc}") from exc

    def close(self) -> None:
        """Close the port (errors while closing a vanished port are ignored)."""
        ser, self._serial = self._serial, None
        if ser is not None:
            with contextlib.suppress(serial.SerialException, OSError):  # the device is gone already
                ser.close()

    def _port(self) -> serial.Serial:
        if self._serial is None or not self._serial.is_open:
            raise PtuConnectionError(f"PTU port {self._url!r} is not open")
        return self._serial

    def write(self, data: bytes) -> None:
        """Write all of ``data``; :class:`PtuConnectionError` if the port failed or timed out."""
        port = self._port()
        try:
            port.write(data)
            port.flush()
        except (serial.SerialException, OSError) as exc:
            raise PtuConnectionError(f"write to PTU port {self._url!r} failed: {exc}") from exc

    def read(self, timeout: float) -> bytes:
        """Bytes arriving within ``timeout`` s (all that is waiting once one has come)."""
        port = self._port()
        deadline = time.monotonic() + max(float(timeout), 0.0)
        try:
            while True:
                waiting = port.in_waiting
                if waiting:
                    return bytes(port.read(waiting))
                if time.monotonic() >= deadline:
                    return b""
                first = port.read(1)  # blocks at most read_slice
                if first:
                    waiting = port.in_waiting
                    return bytes(first) + (bytes(port.read(waiting)) if waiting else b"")
        except (serial.SerialException, OSError) as exc:
            raise PtuConnectionError(f"read from PTU port {self._url!r} failed: {exc}") from exc


class LineReader:
    """Lines from a :class:`Transport`, ended by ``\\n`` (the ``\\r`` before it is kept).

    A line longer than ``max_line`` bytes without a newline (a flood of noise) is cut and handed
    out as a line of its own, so the buffer never grows without bound.
    """

    def __init__(self, transport: Transport, *, max_line: int = 4096) -> None:
        if max_line < 16:
            raise ValueError(f"max_line must be >= 16 bytes, got {max_line!r}")
        self._transport = transport
        self._buffer = bytearray()
        self._max_line = int(max_line)

    @property
    def pending(self) -> bytes:
        """The partial line received so far (no newline yet)."""
        return bytes(self._buffer)

    def clear(self) -> bytes:
        """Drop and return the partial line."""
        data = bytes(self._buffer)
        self._buffer.clear()
        return data

    def _take_line(self) -> bytes | None:
        i = self._buffer.find(b"\n")
        if i < 0:
            if len(self._buffer) >= self._max_line:
                line = bytes(self._buffer[: self._max_line])
                del self._buffer[: self._max_line]
                return line
            return None
        line = bytes(self._buffer[: i + 1])
        del self._buffer[: i + 1]
        return line

    def readline(self, timeout: float) -> bytes | None:
        """The next complete line (with its ``\\n``) within ``timeout`` s, else ``None``."""
        deadline = time.monotonic() + max(float(timeout), 0.0)
        while True:
            line = self._take_line()
            if line is not None:
                return line
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            self._buffer += self._transport.read(remaining)

    def available_lines(self) -> list[bytes]:
        """Every complete line that has already arrived (no waiting)."""
        self._buffer += self._transport.read(0.0)
        lines = []
        while (line := self._take_line()) is not None:
            lines.append(line)
        return lines
