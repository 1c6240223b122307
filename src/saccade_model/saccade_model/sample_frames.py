"""The framing of a sample-set file: where each record lies, and what is wrong with one that does not hold.

One scan serves the reader (:meth:`saccade_model.samples.SampleSet.load`), a resuming writer
(:class:`saccade_model.samples.SampleSetWriter`) and :func:`saccade_model.salvage.salvage`, so
the three agree on every file. A record is framed as ``b"SREC" | u32 length | u32 crc32(payload) |
payload``; the CRC covers the payload only, so a damaged marker or length field leaves a payload that
can still be proved intact:

- ``intact``: marker, length and CRC hold.
- ``repaired``: one field of the frame is damaged, the payload is not: the marker is wrong but the
  length and CRC hold, or the length is wrong but the bytes up to the next intact record (or the end
  of the file) pass the CRC. :attr:`Frame.field` names the damaged field, :attr:`Frame.length` the
  true payload length.
- ``torn``: the last record of the file was cut short (its length reaches beyond the end of the file,
  no intact record follows and the bytes there fail its CRC): a write interrupted by a kill.
- ``damaged``: anything else (a payload failing its CRC, a damaged CRC field, garbage); the stretch
  runs to the next intact record.

Pure: no ROS.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from typing import Literal

__all__ = ["FRAME_SIZE", "RECORD_MARK", "Frame", "frame_field_bytes", "scan_frames"]

RECORD_MARK = b"SREC"
_FRAME = struct.Struct("<II")  # payload length, payload crc32
FRAME_SIZE = len(RECORD_MARK) + _FRAME.size

Status = Literal["intact", "repaired", "torn", "damaged"]


@dataclass(frozen=True)
class Frame:
    """One record's place in a file and its condition (see the module docstring)."""

    offset: int  # where the record starts
    end: int  # where the next one starts (the end of the file for the last)
    status: Status
    declared: int  # the payload length its length field declares (0 when the file ends inside the frame head)
    length: int = 0  # the payload's true length (intact and repaired records)
    field: str = ""  # repaired: the damaged field, "marker" or "length"
    reason: str = ""  # torn or damaged: why

    @property
    def payload_slice(self) -> slice:
        """The payload's bytes (intact and repaired records)."""
        return slice(self.offset + FRAME_SIZE, self.offset + FRAME_SIZE + self.length)

    def describe(self) -> str:
        """What is wrong with the record, for a person (empty for an intact one)."""
        if self.status == "repaired" and self.field == "marker":
            return f"its marker field is damaged; its length ({self.length} bytes) and CRC32 hold, so the payload is intact"
        if self.status == "repaired":
            return (
                f"its length field is damaged (it declares {self.declared} bytes); the {self.length} bytes up to "
                f"byte {self.end} pass its CRC32, so the payload is intact"
            )
        return self.reason


def frame_field_bytes(frame: Frame) -> tuple[int, bytes]:
    """``(offset, bytes)`` that mend a repaired frame's damaged field in place."""
    if frame.field == "marker":
        return frame.offset, RECORD_MARK
    return frame.offset + len(RECORD_MARK), struct.pack("<I", frame.length)


def _intact_at(data: bytes, offset: int) -> bool:
    if data[offset : offset + len(RECORD_MARK)] != RECORD_MARK or offset + FRAME_SIZE > len(data):
        return False
    length, crc = _FRAME.unpack_from(data, offset + len(RECORD_MARK))
    end = offset + FRAME_SIZE + length
    return bool(end <= len(data) and zlib.crc32(data[offset + FRAME_SIZE : end]) == crc)


def _next_intact(data: bytes, offset: int) -> int:
    """Offset of the first intact record at or after ``offset`` (``len(data)`` if none)."""
    candidate = data.find(RECORD_MARK, offset)
    while candidate != -1:
        if _intact_at(data, candidate):
            return candidate
        candidate = data.find(RECORD_MARK, candidate + 1)
    return len(data)


def _frame_at(data: bytes, offset: int) -> Frame:
    """The record starting at ``offset`` (see the module docstring for the four conditions)."""
    head = data[offset : offset + FRAME_SIZE]
    if len(head) < FRAME_SIZE:  # the file ends inside a frame head
        if head[: len(RECORD_MARK)] == RECORD_MARK[: len(head)]:
            return Frame(offset, len(data), "torn", 0, reason=f"the file ends {len(head)} bytes into its {FRAME_SIZE}-byte frame head")
        return Frame(offset, len(data), "damaged", 0, reason=f"bad record marker {head[: len(RECORD_MARK)]!r} (expected {RECORD_MARK!r})")
    marker_ok = head[: len(RECORD_MARK)] == RECORD_MARK
    length, crc = _FRAME.unpack_from(head, len(RECORD_MARK))
    start, end = offset + FRAME_SIZE, offset + FRAME_SIZE + length
    fits = end <= len(data)
    if marker_ok and fits and zlib.crc32(data[start:end]) == crc:
        return Frame(offset, end, "intact", length, length)
    if not marker_ok and fits and zlib.crc32(data[start:end]) == crc:
        return Frame(offset, end, "repaired", length, length, field="marker")
    following = _next_intact(data, offset + 1)
    if marker_ok and following - start != length and zlib.crc32(data[start:following]) == crc:
        return Frame(offset, following, "repaired", length, following - start, field="length")
    if marker_ok and not fits and following == len(data):
        return Frame(
            offset,
            len(data),
            "torn",
            length,
            reason=f"{len(data) - start} of the {length} payload bytes its frame declares are there, and they fail its CRC32 (a write cut short)",
        )
    if not marker_ok:
        reason = f"bad record marker {head[: len(RECORD_MARK)]!r} (expected {RECORD_MARK!r})"
    elif not fits:
        reason = f"its length field ({length} bytes) overruns intact later records"
    else:
        reason = "its payload fails its CRC32 check (corrupt record)"
    return Frame(offset, following, "damaged", length, reason=reason)


def scan_frames(data: bytes, offset: int) -> list[Frame]:
    """Every record of ``data`` from ``offset`` (the end of the header) on, in file order."""
    frames: list[Frame] = []
    while offset < len(data):
        frames.append(_frame_at(data, offset))
        offset = frames[-1].end
    return frames
