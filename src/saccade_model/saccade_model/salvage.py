"""Salvage a damaged sample set: keep every intact saccade record, drop only what is damaged.

:meth:`SampleSet.load <saccade_model.samples.SampleSet.load>` refuses a file with damage that
costs data (one flipped byte in a record's payload, garbage between records); :func:`salvage` copies
what is left: every record carries its own marker, length and CRC32, so after a damaged stretch the
scan resumes at the next record that is intact, and the copy holds every saccade that was (renumbered
in order, the metadata kept). It classifies records with the reader's own scan
(:mod:`saccade_model.sample_frames`): a record whose marker or length field alone is damaged (its
payload passes its CRC) is kept and reported as repaired, as the reader keeps it; a torn last record
(a write cut short) is dropped and reported, as the reader drops it.

    python -m saccade_model.salvage DAMAGED.samples SALVAGED.samples

Exit status: 0 when the copy holds every saccade of the file (nothing was lost; the records whose frame
was repaired are printed), 3 when a partial copy was written (what was lost is printed), 1 when
nothing could be salvaged (the header is unreadable, or the input cannot be read), 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from saccade_model.sample_frames import Frame, scan_frames
from saccade_model.samples import SaccadeRecord, SampleSet, SampleSetError, _decode_payload, _header, _read

__all__ = ["SalvageResult", "main", "salvage"]


@dataclass(frozen=True)
class SalvageResult:
    """What :func:`salvage` kept, repaired and lost (``success``: nothing was lost)."""

    source: Path
    destination: Path
    saccades: int  # intact records kept
    samples: int  # their motion vectors
    damaged: tuple[tuple[int, int], ...]  # (byte offset, length) of each stretch dropped (a torn last record included)
    file_size: int
    repaired: tuple[tuple[int, str], ...] = ()  # (byte offset, what was damaged) of each record kept with a damaged frame field

    @property
    def lost_bytes(self) -> int:
        """Bytes of the source that no kept record covers (beyond the header)."""
        return sum(length for _, length in self.damaged)

    @property
    def success(self) -> bool:
        """Whether the copy holds every saccade of the source."""
        return not self.damaged

    @property
    def message(self) -> str:
        """One line for a person."""
        kept = f"{self.saccades} saccades ({self.samples} motion vectors) written to {self.destination}"
        mended = "; ".join(f"the record at byte {offset} kept: {why}" for offset, why in self.repaired[:5])
        mended += f" and {len(self.repaired) - 5} more" if len(self.repaired) > 5 else ""
        if self.success:
            return f"{self.source}: {'intact' if not self.repaired else 'nothing lost; ' + mended}; {kept}"
        where = ", ".join(f"{length} bytes at byte {offset}" for offset, length in self.damaged[:5])
        more = f" and {len(self.damaged) - 5} more" if len(self.damaged) > 5 else ""
        return (
            f"{self.source}: {len(self.damaged)} damaged stretch(es) dropped ({where}{more}; {self.lost_bytes} bytes){'; ' + mended if mended else ''}; {kept}"
        )


def _decoded(payload: bytes, where: str, version: int) -> SaccadeRecord | None:
    """The record in a payload that passed its CRC (numbered as it says), or ``None`` if its contents do not hold together."""
    try:
        return _decode_payload(payload, int.from_bytes(payload[:4], "little"), where, version)
    except SampleSetError:
        return None


def salvage(source: str | os.PathLike[str], destination: str | os.PathLike[str]) -> SalvageResult:
    """Write every intact record of the sample set ``source`` to a new file ``destination`` (atomically).

    ``destination`` must not exist (``FileExistsError``) and differ from ``source``. Raises
    :class:`SampleSetError` when the header is damaged (no metadata, nothing to salvage).
    """
    src, dst = Path(source), Path(destination)
    if dst.exists():
        raise FileExistsError(f"{dst}: exists; salvage writes a new file and never overwrites one")
    file, data = _read(src)
    try:
        version, metadata, offset = _header(file, data)
    except SampleSetError as err:
        raise SampleSetError(f"{err}: nothing to salvage") from err
    records: list[SaccadeRecord] = []
    damaged: list[tuple[int, int]] = []
    repaired: list[Frame] = []
    for frame in scan_frames(data, offset):
        record = None
        if frame.status in ("intact", "repaired"):
            record = _decoded(data[frame.payload_slice], f"{file}: record at byte {frame.offset}", version)
        if record is None:
            damaged.append((frame.offset, frame.end - frame.offset))
            continue
        records.append(record)
        if frame.status == "repaired":
            repaired.append(frame)
    SampleSet(records, metadata).save(dst)
    return SalvageResult(
        file, dst, len(records), sum(r.n_samples for r in records), tuple(damaged), len(data), tuple((f.offset, f.describe()) for f in repaired)
    )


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
