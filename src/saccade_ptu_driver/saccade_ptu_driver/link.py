"""Command/reply exchanges with a PTU over a :class:`~saccade_ptu_driver.transport.Transport`.

:class:`PtuLink` sends commands on one line and reads one reply per command, each with a
deadline, and never trusts the line blindly:

* before sending, whatever arrived unasked is drained and parsed (asynchronous ``!P``/``!T``
  events are kept, stale replies and noise are counted), instead of being flushed unseen;
* while waiting, lines that are no reply (unsolicited text, noise) are skipped and counted, and
  a query's reply must carry a number; ``!P``/``!T`` are taken out wherever they stand;
* after a timeout or a malformed reply, the next exchange first waits for the line to fall quiet
  (0.1 s) and drops what comes, so a late reply is not taken for the next command's;
* port failures close the transport and raise :class:`PtuConnectionError`.

When the unit answered each command (:attr:`PtuLink.answered_at`) is known closer than when its
reply was read: on a serial line of known speed (the transport's ``baudrate``) a reply of ``n``
characters left the unit ``10 n / baudrate`` s before its last one arrived; the unit executes a
command as its delimiter arrives and answers at once.

One re-entrant lock (:attr:`PtuLink.lock`) guards every exchange.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

from .errors import PtuConnectionError, PtuProtocolError, PtuTimeout
from .protocol import Axis, Command, ErrorReply, Expect, OkReply, OtherLine, encode, error_from_reply, parse_line
from .state import PtuStats
from .transport import LineReader, Transport

__all__ = ["PtuLink"]

_log = logging.getLogger(__name__)
_RESYNC_QUIET = 0.1  # s of silence that ends a resynchronisation drain
_RESYNC_MAX = 1.0  # s at most spent draining


@dataclass
class _Counters:
    exchanges: int = 0
    unit_errors: int = 0
    timeouts: int = 0
    protocol_errors: int = 0
    connection_errors: int = 0
    reconnects: int = 0
    ignored_lines: int = 0
    stale_lines: int = 0
    limit_events_pan: int = 0
    limit_events_tilt: int = 0


class PtuLink:
    """Exchanges with the unit over ``transport``; ``timeout`` (s) is the default wait per reply.

    ``on_events(axes)`` is called (under :attr:`lock`) for every batch of ``!P``/``!T`` events seen
    outside a reset.
    """

    def __init__(
        self,
        transport: Transport,
        *,
        timeout: float,
        on_events: Callable[[Sequence[Axis]], None] | None = None,
    ) -> None:
        self.transport = transport
        self.lock = threading.RLock()
        self.counters = _Counters()
        self._reader = LineReader(transport)
        self._timeout = float(timeout)
        self._on_events = on_events
        self._resync = False
        baud = getattr(transport, "baudrate", None)
        self._char_s = 10.0 / baud if isinstance(baud, int) and baud > 0 else 0.0  # 8N1: ten bits a character
        self.answered_at: list[float] = []  # per command of the latest transact: when the unit answered (monotonic)

    @property
    def description(self) -> str:
        """The port's path or URL."""
        return self.transport.description

    @property
    def is_open(self) -> bool:
        """Whether the transport is open (it is closed after a port failure)."""
        return self.transport.is_open

    @property
    def stats(self) -> PtuStats:
        """A snapshot of the counters."""
        with self.lock:
            return PtuStats(**asdict(self.counters))

    def open(self) -> None:
        """(Re)open the transport; the first exchange then drains what the unit said before."""
        with self.lock:
            self.transport.close()
            self._reader.clear()
            try:
                self.transport.open()
            except PtuConnectionError:
                self.counters.connection_errors += 1
                raise
            self._resync = True

    def close(self) -> None:
        """Close the transport."""
        with self.lock:
            self.transport.close()

    def exchange(self, commands: Sequence[Command], *, timeout: float | None = None, events: bool = True) -> list[OkReply]:
        """Send ``commands`` on one line and return their replies; the first ``!`` reply raises.

        All replies are read before raising, so the line stays in step. ``events=False`` ignores
        ``!P``/``!T`` (a reset's own ``!T!T!P!P*``).
        """
        return self.checked(commands, self.transact(commands, timeout=timeout, events=events))

    @staticmethod
    def checked(commands: Sequence[Command], replies: Sequence[OkReply | ErrorReply]) -> list[OkReply]:
        """``replies`` as :class:`OkReply` list; the domain error of the first refusal otherwise."""
        for cmd, reply in zip(commands, replies, strict=True):
            if isinstance(reply, ErrorReply):
                raise error_from_reply(cmd, reply)
        return [r for r in replies if isinstance(r, OkReply)]

    def transact(self, commands: Sequence[Command], *, timeout: float | None = None, events: bool = True) -> list[OkReply | ErrorReply]:
        """Send ``commands`` and return one reply each, refusals included (nothing raised for them)."""
        wait = self._timeout if timeout is None else timeout
        with self.lock:
            try:
                self._drain(quiet=_RESYNC_QUIET if self._resync else 0.0)
                self._resync = False
                written = time.monotonic()
                self.transport.write(encode(commands))
                self.counters.exchanges += 1
                self.answered_at = []
                replies = [self._read_reply(cmd, wait, events, written) for cmd in commands]
            except PtuConnectionError:
                self.counters.connection_errors += 1
                self.transport.close()
                raise
            except PtuTimeout:
                self.counters.timeouts += 1
                self._resync = True
                raise
            except PtuProtocolError:
                self.counters.protocol_errors += 1
                self._resync = True
                raise
            self.counters.unit_errors += sum(isinstance(r, ErrorReply) for r in replies)
            return replies

    def _answered(self, raw: bytes, written: float) -> float:
        """When the unit began the reply whose line ``raw`` was read just now: its own part (from its ``*`` or ``!``)
        took a character time each, unless the line came faster than that (an unpaced emulator: then now)."""
        now = time.monotonic()
        start = raw.find(b"*") if b"*" in raw else raw.find(b"!")
        began = now - (len(raw) - start) * self._char_s if start >= 0 else now
        return began if began >= written else now

    def _read_reply(self, cmd: Command, timeout: float, events: bool, written: float = -float("inf")) -> OkReply | ErrorReply:
        deadline = time.monotonic() + timeout
        unusable: list[str] = []
        while True:
            raw = self._reader.readline(deadline - time.monotonic())
            if raw is None:
                if unusable:
                    raise PtuProtocolError(
                        f"no valid reply to {cmd.text!r} from {self.description!r} within {timeout:.3g} s; unusable: {unusable[-3:]!r}",
                        command=cmd.text,
                        line=unusable[-1],
                    )
                partial = self._reader.pending
                raise PtuTimeout(
                    f"no reply to {cmd.text!r} from {self.description!r} within {timeout:.3g} s" + (f" (partial line {partial!r})" if partial else ""),
                    command=cmd.text,
                    timeout=timeout,
                )
            reply = parse_line(raw)
            if events:
                self._note_events(reply.events)
            if isinstance(reply, OtherLine):
                if reply.text:
                    self.counters.ignored_lines += 1
                    _log.warning("PTU %s: ignored unsolicited line %r", self.description, reply.raw)
                continue
            if isinstance(reply, OkReply) and cmd.expect is Expect.NUMBER and reply.number is None:
                unusable.append(reply.raw)
                self.counters.ignored_lines += 1
                continue
            self.answered_at.append(self._answered(raw, written))
            return reply

    def _drain(self, quiet: float) -> None:
        """Consume what arrived unasked: events are noted, stale replies and noise counted."""
        lines = self._reader.available_lines()
        if quiet > 0:
            end = time.monotonic() + _RESYNC_MAX
            while time.monotonic() < end and (line := self._reader.readline(quiet)) is not None:
                lines.append(line)
        if self._reader.pending:  # nothing has been asked yet, so no part of it is our reply
            lines.append(self._reader.clear())
        for raw in lines:
            reply = parse_line(raw)
            self._note_events(reply.events)
            if isinstance(reply, OtherLine):
                self.counters.ignored_lines += bool(reply.text)
            else:
                self.counters.stale_lines += 1
                _log.info("PTU %s: discarded stale reply %r", self.description, reply.raw)

    def poll_events(self) -> None:
        """Drain the line now (no command sent): notes ``!P``/``!T`` that arrived meanwhile."""
        with self.lock:
            try:
                self._drain(quiet=0.0)
            except PtuConnectionError:
                self.counters.connection_errors += 1
                self.transport.close()
                raise

    def _note_events(self, events: Sequence[Axis]) -> None:
        if not events:
            return
        for ax in events:
            if ax is Axis.PAN:
                self.counters.limit_events_pan += 1
            else:
                self.counters.limit_events_tilt += 1
            _log.warning("PTU %s: %s axis hit a limit", self.description, ax.label)
        if self._on_events is not None:
            self._on_events(events)
