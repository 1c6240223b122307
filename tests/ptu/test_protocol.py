"""PTU-D46 protocol, pure: every reply form, events, echo, encoding, error mapping; the line reader."""

from __future__ import annotations

import pytest

from saccade_ptu_driver.errors import PtuCommandError, PtuLimitError, PtuProtocolError
from saccade_ptu_driver.protocol import (
    Axis,
    Command,
    ErrorReply,
    Expect,
    OkReply,
    OtherLine,
    axis_command,
    degrees_to_positions,
    encode,
    error_from_reply,
    parse_line,
    parse_number,
    positions_to_degrees,
    require_number,
    unit,
)
from saccade_ptu_driver.transport import LineReader


@pytest.mark.parametrize(
    ("line", "value", "number", "prefix"),
    [
        (b"*\r\n", "", None, ""),
        (b"* 0\r\n", "0", 0.0, ""),  # terse query
        (b"* -3090\r\n", "-3090", -3090.0, ""),
        (b"* 185.1428\r\n", "185.1428", 185.1428, ""),
        (b"* Current Pan position is -12\r\n", "Current Pan position is -12", -12.0, ""),  # verbose
        (b"PP * Current Pan position is 0\r\n", "Current Pan position is 0", 0.0, "PP"),  # echo + verbose
        (b"PP * 0\r\n", "0", 0.0, "PP"),  # echo + terse
        (b"pp1000 *\r\n", "", None, "pp1000"),  # echoed command, lower case
        (b"PP\r* 17\r\n", "17", 17.0, "PP"),  # echo of a CR-terminated command
        (b"* Pan acceleration is 2000 positions/sec^2", "Pan acceleration is 2000 positions/sec^2", 2000.0, ""),
        (b"\x00\xfe#* 5\r\n", "5", 5.0, "\x00\xfe#"),  # line noise before a reply
    ],
)
def test_ok_replies(line: bytes, value: str, number: float | None, prefix: str) -> None:
    reply = parse_line(line)
    assert isinstance(reply, OkReply)
    assert reply.value == value
    assert reply.number == number
    assert reply.prefix == prefix
    assert reply.events == ()
    assert reply.raw == line.decode("latin-1").rstrip("\r\n")


@pytest.mark.parametrize(
    ("line", "events", "number"),
    [
        ("!T!T!P!P*", (Axis.TILT, Axis.TILT, Axis.PAN, Axis.PAN), None),  # end of a reset
        ("!P* 0", (Axis.PAN,), 0.0),  # event just before a reply
        ("* 1!T23", (Axis.TILT,), 123.0),  # event inside a reply
        ("PP!P * Current Pan position is 7000", (Axis.PAN,), 7000.0),  # between echo and reply
    ],
)
def test_asynchronous_events_are_taken_out_wherever_they_stand(line: str, events: tuple[Axis, ...], number: float | None) -> None:
    reply = parse_line(line)
    assert isinstance(reply, OkReply)
    assert reply.events == events
    assert reply.number == number


@pytest.mark.parametrize(
    ("line", "axis", "number", "is_limit"),
    [
        ("! Maximum allowable Pan position is 3090", Axis.PAN, 3090.0, True),
        ("! Minimum allowable Tilt position is -907", Axis.TILT, -907.0, True),
        ("! Pan speed cannot exceed 2902 positions/sec", Axis.PAN, 2902.0, True),
        ("! Motor speed cannot be less than 31 pos/sec", None, 31.0, True),
        ("! Value out of range", None, None, True),
        ("! Illegal Command", None, None, False),
        ("! Illegal argument", None, None, False),
    ],
)
def test_error_replies_in_the_units_words(line: str, axis: Axis | None, number: float | None, is_limit: bool) -> None:
    reply = parse_line(line + "\r\n")
    assert isinstance(reply, ErrorReply)
    assert reply.message == line[2:]
    assert reply.axis is axis
    assert reply.number == number
    assert reply.is_limit is is_limit


def test_error_reply_with_an_event_in_front_is_still_an_error() -> None:
    reply = parse_line("!P! Illegal Command")
    assert isinstance(reply, ErrorReply) and reply.events == (Axis.PAN,) and reply.message == "Illegal Command"


@pytest.mark.parametrize(
    ("line", "text", "events"),
    [
        ("independent (default) speed control mode\r\n", "independent (default) speed control mode", ()),
        ("\r\n", "", ()),
        ("!P", "", (Axis.PAN,)),
        ("#$%^&garbage", "#$%^&garbage", ()),
    ],
)
def test_lines_that_are_no_reply(line: str, text: str, events: tuple[Axis, ...]) -> None:
    reply = parse_line(line)
    assert isinstance(reply, OtherLine)
    assert reply.text == text and reply.events == events


def test_encoding_commands() -> None:
    cmds = [axis_command(Axis.PAN, "P", 1200), axis_command(Axis.TILT, "P", -35), axis_command(Axis.PAN, "S")]
    assert encode(cmds) == b"PP1200 TP-35 PS "
    assert [c.expect for c in cmds] == [Expect.ACK, Expect.ACK, Expect.NUMBER]
    assert unit("ed") == Command("ED") and unit("v", Expect.TEXT).expect is Expect.TEXT
    with pytest.raises(ValueError, match="not a PTU command: 'PP 1'"):
        Command("PP 1")
    with pytest.raises(ValueError, match="not an axis operation: 'Q'"):
        axis_command(Axis.PAN, "Q")
    with pytest.raises(ValueError, match=r"must be an integer, got 1\.5"):
        axis_command(Axis.TILT, "P", 1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one command"):
        encode([])


def test_error_mapping_quotes_the_unit() -> None:
    cmd = Command("PP3200")
    err = error_from_reply(cmd, ErrorReply("Maximum allowable Pan position is 3090"))
    assert isinstance(err, PtuLimitError) and isinstance(err, ValueError)
    assert (err.axis, err.value, err.limit, err.command) == ("pan", 3200.0, 3090.0, "PP3200")
    assert "'PP3200'" in str(err) and "Maximum allowable Pan position is 3090" in str(err)
    err2 = error_from_reply(Command("POS"), ErrorReply("Illegal argument"))
    assert type(err2) is PtuCommandError and err2.unit_message == "Illegal argument"
    with pytest.raises(PtuProtocolError, match=r"reply to 'PP' carries no number: '\* hello'"):
        require_number(Command("PP", Expect.NUMBER), OkReply("hello", raw="* hello"))


def test_numbers_and_unit_conversions() -> None:
    assert parse_number("Current Tilt position is -907") == -907.0
    assert parse_number("no digits") is None
    assert positions_to_degrees(3090, 185.1428) == pytest.approx(158.9142, abs=1e-3)
    assert degrees_to_positions(0.0514, 185.1428) == 1
    assert degrees_to_positions(-90.0, 46.2857) == -7000
    with pytest.raises(ValueError, match="angle must be finite, got nan"):
        degrees_to_positions(float("nan"), 46.2857)
    with pytest.raises(ValueError, match="resolution must be > 0"):
        degrees_to_positions(1.0, 0.0)


class _ScriptedTransport:
    """Hands out pre-set chunks, one per read; nothing (timeout) once they are used up."""

    def __init__(self, chunks: list[bytes]) -> None:
        self.chunks = list(chunks)

    description = "script"
    is_open = True

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def write(self, data: bytes) -> None:
        pass

    def read(self, timeout: float) -> bytes:
        return self.chunks.pop(0) if self.chunks else b""


def test_line_reader_reassembles_split_lines_and_keeps_partial_ones() -> None:
    reader = LineReader(_ScriptedTransport([b"* 1", b"2\r", b"\n* 3\r\n* 4", b"5"]))
    assert reader.readline(0.05) == b"* 12\r\n"
    assert reader.readline(0.05) == b"* 3\r\n"
    assert reader.readline(0.01) is None  # '* 4' has not ended yet
    assert reader.pending == b"* 45"
    assert reader.clear() == b"* 45" and reader.pending == b""


def test_line_reader_cuts_a_flood_without_newlines() -> None:
    reader = LineReader(_ScriptedTransport([b"x" * 100, b"* 0\r\n"]), max_line=64)
    assert reader.available_lines() == [b"x" * 64]
    assert reader.readline(0.05) == b"x" * 36 + b"* 0\r\n"
    with pytest.raises(ValueError, match="max_line must be >= 16 bytes, got 2"):
        LineReader(_ScriptedTransport([]), max_line=2)
