"""Salvage a damaged sample set: keep every intact saccade record, drop only what is damaged.

:meth:`SampleSet.load <saccade_model.samples.SampleSet.load>` refuses a file with damage before
its end (one flipped byte in a record's payload or length field), and a resuming writer cuts a torn
tail; neither can tell how much of a file is still good. :func:`salvage` can: every record carries
its own marker, length and CRC32, so after a damaged stretch the scan resumes at the next record
that is intact, and the copy holds every saccade that was (renumbered in order, the metadata kept).
A record whose length field alone is damaged is kept too: its payload, up to the next intact record
or the end of the file, still passes its CRC.

    python -m saccade_model.salvage DAMAGED.samples SALVAGED.samples

Exit status: 0 when the copy holds the whole file (nothing was damaged), 3 when a partial copy was
written (what was lost is printed), 1 when nothing could be salvaged (the header is unreadable, or
the input cannot be read), 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import os
import sys
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from saccade_model.samples import (
    _FRAME,
    _FRAME_SIZE,
    _HEADER,
    _MAGIC,
    _RECORD_MARK,
    SaccadeRecord,
    SampleSet,
    SampleSetError,
    SampleSetMetadata,
    _decode_payload,
    _frame_is_intact,
    _read,
)

__all__ = ["SalvageResult", "main", "salvage"]


@dataclass(frozen=True)
class SalvageResult:
    """What :func:`salvage` kept and lost (``success``: nothing was lost)."""

    source: Path
    destination: Path
    saccades: int  # intact records kept
    samples: int  # their motion vectors
    damaged: tuple[tuple[int, int], ...]  # (byte offset, length) of each stretch dropped
    file_size: int

    @property
    def lost_bytes(self) -> int:
        """Bytes of the source that no kept record covers (beyond the header)."""
        return sum(length for _, length in self.damaged)

    @property
    def success(self) -> bool:
        """Whether the copy holds the whole source."""
        return not self.damaged

    @property
    def message(self) -> str:
        """One line for a person."""
        kept = f"{self.saccades} saccades ({self.samples} motion vectors) written to {self.destination}"
        if self.success:
            return f"{self.source}: intact; {kept}"
        where = ", ".join(f"{length} bytes at byte {offset}" for offset, length in self.damaged[:5])
        more = f" and {len(self.damaged) - 5} more" if len(self.damaged) > 5 else ""
        return f"{self.source}: {len(self.damaged)} damaged stretch(es) dropped ({where}{more}; {self.lost_bytes} bytes); {kept}"


def _header(path: Path, data: bytes) -> tuple[SampleSetMetadata, int]:
    """The metadata and where the records begin; :class:`SampleSetError` if the header itself is damaged."""
    fixed = len(_MAGIC) + _HEADER.size
    if data[: len(_MAGIC)] != _MAGIC or len(data) < fixed:
        raise SampleSetError(f"{path}: not a sample-set file, or its header is cut (starts with {data[:len(_MAGIC)]!r}): nothing to salvage")
    _, json_length, json_crc = _HEADER.unpack_from(data, len(_MAGIC))
    text = data[fixed : fixed + json_length]
    if len(text) != json_length or zlib.crc32(text) != json_crc:
        raise SampleSetError(f"{path}: the header's metadata is damaged (length {json_length}, CRC mismatch): nothing to salvage")
    try:
        return SampleSetMetadata.from_json(text.decode("utf-8")), fixed + json_length
    except (UnicodeDecodeError, ValueError, TypeError, KeyError, IndexError) as err:
        raise SampleSetError(f"{path}: malformed header metadata: {err}") from err


def _next_intact(data: bytes, offset: int) -> int:
    """Offset of the first intact record at or after ``offset`` (``len(data)`` if none)."""
    candidate = data.find(_RECORD_MARK, offset)
    while candidate != -1:
        if _frame_is_intact(data, candidate):
            return candidate
        candidate = data.find(_RECORD_MARK, candidate + 1)
    return len(data)


def _decoded(payload: bytes, where: str) -> SaccadeRecord | None:
    """The record in a payload that passed its CRC, or ``None`` if its contents do not hold together."""
    try:
        return _decode_payload(payload, int.from_bytes(payload[:4], "little"), where)
    except SampleSetError:
        return None


def _with_repaired_length(data: bytes, offset: int, end: int) -> bytes | None:
    """The payload of a record at ``offset`` whose length field is damaged, if the bytes up to ``end`` (the next
    intact record or the end of the file) pass the record's CRC; else ``None``."""
    if data[offset : offset + len(_RECORD_MARK)] != _RECORD_MARK or end - offset < _FRAME_SIZE:
        return None
    crc = _FRAME.unpack_from(data, offset + len(_RECORD_MARK))[1]
    payload = data[offset + _FRAME_SIZE : end]
    return payload if zlib.crc32(payload) == crc else None


def salvage(source: str | os.PathLike[str], destination: str | os.PathLike[str]) -> SalvageResult:
    """Write every intact record of the sample set ``source`` to a new file ``destination`` (atomically).

    ``destination`` must not exist (``FileExistsError``) and differ from ``source``. Raises
    :class:`SampleSetError` when the header is damaged (no metadata, nothing to salvage).
    """
    src, dst = Path(source), Path(destination)
    if dst.exists():
        raise FileExistsError(f"{dst}: exists; salvage writes a new file and never overwrites one")
    file, data = _read(src)
    metadata, offset = _header(file, data)
    records: list[SaccadeRecord] = []
    damaged: list[tuple[int, int]] = []
    while offset < len(data):
        if _frame_is_intact(data, offset):
            length = _FRAME.unpack_from(data, offset + len(_RECORD_MARK))[0]
            payload = data[offset + _FRAME_SIZE : offset + _FRAME_SIZE + length]
            record = _decoded(payload, f"{file}: record at byte {offset}")
            if record is not None:
                records.append(record)
            else:
                damaged.append((offset, _FRAME_SIZE + length))
            offset += _FRAME_SIZE + length
            continue
        resume = _next_intact(data, offset + 1)
        repaired = _with_repaired_length(data, offset, resume)
        record = _decoded(repaired, f"{file}: record at byte {offset}") if repaired is not None else None
        if record is not None:  # only the length field was damaged: the payload up to the next record passes its CRC
            records.append(record)
        else:
            damaged.append((offset, resume - offset))
        offset = resume
    SampleSet(records, metadata).save(dst)
    return SalvageResult(file, dst, len(records), sum(r.n_samples for r in records), tuple(damaged), len(data))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m saccade_model.salvage DAMAGED OUT`` (see the module docstring for the exit status)."""
    parser = argparse.ArgumentParser(prog="python -m saccade_model.salvage", description=__doc__.split("\n\n")[0])
    parser.add_argument("source", help="the damaged sample set")
    parser.add_argument("destination", help="the new file to write (must not exist)")
    args = parser.parse_args(argv)
    try:
        result = salvage(args.source, args.destination)
    except (SampleSetError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(result.message)
    return 0 if result.success else 3


if __name__ == "__main__":
    raise SystemExit(main())
