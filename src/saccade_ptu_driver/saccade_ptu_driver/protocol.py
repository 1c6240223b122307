"""The PTU-D46 ASCII protocol, pure: encoding commands and parsing reply lines.

No I/O here. The unit's rules (PTU-D46 User's Manual v2.14):

* commands are ASCII, case-insensitive, ended by a space or a carriage return; several may
  share a line, separated by spaces (:func:`encode`);
* replies end the line: ``*`` (done), ``* <value>`` (a query; terse ``* 0``, verbose
  ``* Current Pan position is 0``), ``! <message>`` (refused, e.g.
  ``! Maximum allowable Pan position is 3090``);
* with echo on the unit first echoes the command, so a line reads ``PP * 0``: whatever precedes
  the reply marker is kept as :attr:`OkReply.prefix` (an echo, or line noise);
* limit hits are reported asynchronously as ``!P`` / ``!T`` at any time, also inside another
  reply (``!P* 0``), and a reset ends with ``!T!T!P!P*``: :func:`parse_line` takes these out
  into :attr:`events` wherever they stand.

Values on the wire are PTU *positions* (steps), positions/s and positions/s^2; resolutions are
arc-seconds per position. :func:`positions_to_degrees` / :func:`degrees_to_positions` convert
with the resolution the unit reports.
"""

from __future__ import annotations

import enum
import re
from collections.abc import Iterable
from dataclasses import dataclass

from saccade_core.validation import finite_number, integer, positive_number

from .errors import PtuCommandError, PtuError, PtuLimitError, PtuProtocolError

__all__ = [
    "ARCSEC_PER_DEGREE",
    "Axis",
    "Command",
    "ErrorReply",
    "Expect",
    "OkReply",
    "OtherLine",
    "Reply",
    "axis_command",
    "degrees_to_positions",
    "encode",
    "error_from_reply",
    "parse_line",
    "parse_number",
    "positions_to_degrees",
    "require_number",
    "unit",
]

ARCSEC_PER_DEGREE = 3600.0

_MARKER = re.compile(r"!([PT])")
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_COMMAND = re.compile(r"^[A-Za-z?@_][A-Za-z0-9?@_(),.+-]*$")


class Axis(enum.Enum):
    """An axis of the unit; the value is the letter that starts its commands."""

    PAN = "P"
    TILT = "T"

    @property
    def label(self) -> str:
        """``"pan"`` or ``"tilt"``."""
        return self.name.lower()

    @property
    def word(self) -> str:
        """The unit's own word for the axis in its messages: ``"Pan"`` or ``"Tilt"``."""
        return self.name.capitalize()


class Expect(enum.Enum):
    """What a successful reply to a command must carry."""

    ACK = "ack"  # '*' with or without text
    NUMBER = "number"  # '* <number>' (terse) or '* <text with one number>' (verbose)
    TEXT = "text"  # '* <text>' (e.g. the firmware version)


@dataclass(frozen=True)
class Command:
    """One command as sent (``text``, e.g. ``"PP1200"``) and what its reply must carry."""

    text: str
    expect: Expect = Expect.ACK

    def __post_init__(self) -> None:
        if not _COMMAND.match(self.text):
            raise ValueError(f"not a PTU command: {self.text!r} (one token, no spaces or control characters)")


def axis_command(axis: Axis, op: str, value: int | None = None) -> Command:
    """``<axis><op>[value]``: e.g. ``axis_command(Axis.PAN, "P", 120)`` is ``PP120``.

    With ``value=None`` it is a query and its reply must carry a number.
    """
    if len(op) != 1 or op.upper() not in "POSABULRNX":
        raise ValueError(f"not an axis operation: {op!r} (one of P O S A B U L R N X)")
    if value is None:
        return Command(f"{axis.value}{op.upper()}", Expect.NUMBER)
    return Command(f"{axis.value}{op.upper()}{integer('axis command argument', value)}", Expect.ACK)


def unit(text: str, expect: Expect = Expect.ACK) -> Command:
    """A unit-wide command such as ``H``, ``A``, ``R``, ``ED``, ``FT``, ``CI``, ``V`` (text reply)."""
    return Command(text.upper(), expect)


def encode(commands: Iterable[Command]) -> bytes:
    """The bytes for ``commands`` on one line: space-separated, each ended by a space."""
    texts = [c.text for c in commands]
    if not texts:
        raise ValueError("encode needs at least one command")
    return ("".join(f"{t} " for t in texts)).encode("ascii")


@dataclass(frozen=True)
class OkReply:
    """``*`` or ``* <value>``; ``prefix`` is what stood before the ``*`` (echo or noise)."""

    value: str
    prefix: str = ""
    events: tuple[Axis, ...] = ()
    raw: str = ""

    @property
    def number(self) -> float | None:
        """The (first) number in :attr:`value`, or ``None`` (see :func:`parse_number`)."""
        return parse_number(self.value)


@dataclass(frozen=True)
class ErrorReply:
    """``! <message>``: the unit refused the command."""

    message: str
    prefix: str = ""
    events: tuple[Axis, ...] = ()
    raw: str = ""

    @property
    def is_limit(self) -> bool:
        """Whether the message is about a bound (position, speed): the unit's own words."""
        m = self.message.lower()
        return m.startswith(("maximum", "minimum", "value")) or "cannot exceed" in m or "cannot be less" in m

    @property
    def axis(self) -> Axis | None:
        """The axis the message names, if any."""
        words = self.message.lower().split()
        if "pan" in words:
            return Axis.PAN
        if "tilt" in words:
            return Axis.TILT
        return None

    @property
    def number(self) -> float | None:
        """The bound the message quotes, e.g. 3090 in ``Maximum allowable Pan position is 3090``."""
        return parse_number(self.message)


@dataclass(frozen=True)
class OtherLine:
    """A line that is no reply: unsolicited text, line noise, or only ``!P``/``!T`` events."""

    text: str
    events: tuple[Axis, ...] = ()
    raw: str = ""


Reply = OkReply | ErrorReply | OtherLine


def parse_number(text: str) -> float | None:
    """The first number in ``text`` (``"* 0"`` -> 0, ``"Current Pan position is -12"`` -> -12).

    Returns ``None`` where there is none. ``"Pan acceleration is 2000 positions/sec^2"`` gives
    2000: the value comes before any unit.
    """
    m = _NUMBER.search(text)
    return float(m.group(0)) if m else None


def parse_line(line: bytes | str) -> Reply:
    """Parse one line the unit sent (with or without its ``\\r\\n``).

    Bytes are decoded as Latin-1, so line noise never fails to decode. Carriage returns inside
    the line (an echoed ``PP\\r``) count as spaces. ``!P`` / ``!T`` events are taken out
    wherever they stand; then the first ``*`` or ``!`` starts the reply and what precedes it is the
    prefix (an echoed command, or noise).
    """
    text = line.decode("latin-1") if isinstance(line, (bytes, bytearray)) else line
    raw = text.rstrip("\r\n")
    text = raw.replace("\r", " ").replace("\n", " ")
    events = tuple(Axis(m.group(1)) for m in _MARKER.finditer(text))
    text = _MARKER.sub("", text).strip()
    cut = [i for i in (text.find("*"), text.find("!")) if i >= 0]
    if not cut:
        return OtherLine(text, events, raw)
    i = min(cut)
    prefix, body = text[:i].strip(), text[i + 1 :].strip()
    if text[i] == "*":
        return OkReply(body, prefix, events, raw)
    return ErrorReply(body, prefix, events, raw)


def error_from_reply(command: Command, reply: ErrorReply) -> PtuError:
    """The domain error for the unit's refusal of ``command``, quoting the unit's words."""
    msg = f"the unit refused {command.text!r}: {reply.message!r}"
    if reply.is_limit:
        axis = reply.axis
        return PtuLimitError(
            msg,
            axis=axis.label if axis else "",
            limit=reply.number,
            value=_argument(command.text),
            command=command.text,
            unit_message=reply.message,
        )
    return PtuCommandError(msg, command=command.text, unit_message=reply.message)


def _argument(text: str) -> float | None:
    m = re.search(r"[-+]?\d+$", text)
    return float(m.group(0)) if m else None


def positions_to_degrees(positions: float, resolution_arcsec: float) -> float:
    """Degrees for ``positions`` steps of ``resolution_arcsec`` arc-seconds each."""
    return float(positions) * float(resolution_arcsec) / ARCSEC_PER_DEGREE


def degrees_to_positions(degrees: float, resolution_arcsec: float) -> int:
    """The nearest whole number of positions for ``degrees``; ``ValueError`` if not finite."""
    angle = finite_number("angle", degrees)
    return round(angle * ARCSEC_PER_DEGREE / positive_number("resolution", resolution_arcsec, unit="arc-seconds per position"))


def require_number(command: Command, reply: OkReply) -> float:
    """The number ``reply`` carries; :class:`PtuProtocolError` quoting the line if none."""
    value = reply.number
    if value is None:
        raise PtuProtocolError(f"reply to {command.text!r} carries no number: {reply.raw!r}", command=command.text, line=reply.raw)
    return value
