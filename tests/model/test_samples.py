"""Sample sets: round trip, crash safety (torn tails at every byte), corruption and version errors."""

from __future__ import annotations

import signal
import struct
import subprocess
import sys
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest

from saccade_model.samples import (
    FORMAT_VERSION,
    KIND_CENTER,
    RepairedRecordWarning,
    SaccadeRecord,
    SampleSet,
    SampleSetError,
    SampleSetMetadata,
    SampleSetWriter,
    TornRecordWarning,
)

META = SampleSetMetadata(rig="rig_a.yaml", scene="room.yaml", seed=7, image_size=(640, 480), extra={"note": "ds1"})


def _records(n: int, seed: int = 0) -> list[SaccadeRecord]:
    rng = np.random.default_rng(seed)
    states = rng.uniform(-40, 40, (n + 1, 2))
    return [
        SaccadeRecord(
            start=states[k],
            end=states[k + 1],
            target=states[k + 1] + 0.01,
            points=rng.normal(0, 100, (int(rng.integers(0, 6)), 8)),
            stamp=float(k),
            kind=KIND_CENTER if k % 3 == 2 else 0,
        )
        for k in range(n)
    ]


def _write(path: Path, records: list[SaccadeRecord]) -> None:
    with SampleSetWriter(path, META) as writer:
        for record in records:
            writer.append(record)


def _assert_same(loaded: SampleSet, records: list[SaccadeRecord]) -> None:
    assert loaded.n_saccades == len(records)
    for got, want in zip(loaded.records, records, strict=True):
        np.testing.assert_array_equal(got.points, want.points)
        np.testing.assert_array_equal(got.start, want.start)
        np.testing.assert_array_equal(got.end, want.end)
        np.testing.assert_array_equal(got.target, want.target)
        np.testing.assert_array_equal(got.stamp, want.stamp)  # NaN-aware
        assert got.kind == want.kind


def test_round_trip_and_array_views(tmp_path: Path) -> None:
    records = _records(12)
    _write(tmp_path / "a.samples", records)
    loaded = SampleSet.load(tmp_path / "a.samples")
    assert loaded.metadata == META
    _assert_same(loaded, records)
    n = sum(r.n_samples for r in records)
    assert loaded.inputs.shape == (n, 8) and loaded.outputs.shape == (n, 4) and loaded.saccade_index.shape == (n,)
    assert loaded.states.shape == (13, 2)
    np.testing.assert_array_equal(loaded.states[1:], np.array([r.end for r in records]))
    row = int(np.flatnonzero(loaded.saccade_index == 4)[0]) if np.any(loaded.saccade_index == 4) else None
    if row is not None:
        np.testing.assert_array_equal(loaded.inputs[row, :2], records[4].start)
        np.testing.assert_array_equal(loaded.inputs[row, 2:4], records[4].end)
        np.testing.assert_array_equal(loaded.inputs[row, 4:], loaded.points[row, :4])
        np.testing.assert_array_equal(loaded.outputs[row], loaded.points[row, 4:])
    # save() (atomic full rewrite) gives a file that loads identically
    loaded.save(tmp_path / "b.samples")
    _assert_same(SampleSet.load(tmp_path / "b.samples"), records)
    assert not list(tmp_path.glob(".*.tmp"))


def test_subset_renumbers_and_keeps_rows(tmp_path: Path) -> None:
    records = _records(10, seed=3)
    full = SampleSet(records, META)
    part = full.subset(slice(2, 6))
    assert part.n_saccades == 4
    mask = (full.saccade_index >= 2) & (full.saccade_index < 6)
    np.testing.assert_array_equal(part.inputs, full.inputs[mask])
    np.testing.assert_array_equal(part.saccade_index, full.saccade_index[mask] - 2)
    picked = full.subset(np.array([7, 1]))
    np.testing.assert_array_equal(picked.start_states, full.start_states[[7, 1]])


def test_kill_at_every_byte_of_the_last_record_keeps_earlier_saccades(tmp_path: Path) -> None:
    records = _records(5, seed=1)
    records[-1] = SaccadeRecord(start=(1, 2), end=(3, 4), points=np.ones((3, 8)))  # non-empty last record
    path = tmp_path / "run.samples"
    _write(path, records[:-1])
    safe = path.stat().st_size
    with SampleSetWriter(path, resume=True) as writer:
        writer.append(records[-1])
    full = path.read_bytes()
    assert len(full) > safe
    for cut in range(safe, len(full)):
        path.write_bytes(full[:cut])
        if cut == safe:
            _assert_same(SampleSet.load(path), records[:-1])
            continue
        with pytest.warns(TornRecordWarning, match="record \\(saccade 4\\)"):
            loaded = SampleSet.load(path)
        _assert_same(loaded, records[:-1])
        with pytest.raises(SampleSetError, match="torn"):
            SampleSet.load(path, strict=True)
    # resuming a torn file cuts the torn tail and continues numbering
    path.write_bytes(full[: len(full) - 7])
    with pytest.warns(TornRecordWarning):
        writer = SampleSetWriter(path, resume=True)
    assert writer.n_saccades == 4
    assert writer.append(records[-1]) == 4
    writer.close()
    _assert_same(SampleSet.load(path), records)


def test_corrupt_crc_names_the_record(tmp_path: Path) -> None:
    records = _records(4, seed=2)
    path = tmp_path / "c.samples"
    _write(path, records)
    data = bytearray(path.read_bytes())
    # flip the last byte of record 2's payload
    offset = data.index(b"SREC")
    for _ in range(2):
        length = struct.unpack_from("<I", data, offset + 4)[0]
        offset += 12 + length
    length = struct.unpack_from("<I", data, offset + 4)[0]
    data[offset + 12 + length - 1] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(SampleSetError, match=rf"c\.samples: record 2 at byte {offset}: .*CRC32"):
        SampleSet.load(path)


def test_wrong_magic_version_and_garbage_give_clear_errors(tmp_path: Path) -> None:
    path = tmp_path / "x.samples"
    path.write_bytes(b"PK\x03\x04 not a sample set at all")
    with pytest.raises(SampleSetError, match=r"x\.samples: not a sample-set file"):
        SampleSet.load(path)
    path.unlink()
    _write(path, _records(2))
    data = bytearray(path.read_bytes())
    struct.pack_into("<I", data, 8, FORMAT_VERSION + 1)
    path.write_bytes(bytes(data))
    with pytest.raises(SampleSetError, match=f"version {FORMAT_VERSION + 1}, this reader supports versions 1, {FORMAT_VERSION}"):
        SampleSet.load(path)
    path.write_bytes(b"SACSAMP\x00\x01")
    with pytest.raises(SampleSetError, match="truncated header"):
        SampleSet.load(path)
    with pytest.raises(SampleSetError, match="cannot read"):
        SampleSet.load(tmp_path / "missing.samples")


def test_garbage_between_records_is_corruption_not_a_tear(tmp_path: Path) -> None:
    records = _records(3, seed=4)
    path = tmp_path / "g.samples"
    _write(path, records)
    data = bytearray(path.read_bytes())
    first = data.index(b"SREC")
    second = data.index(b"SREC", first + 1)
    data[second - 1] ^= 0x55  # the last payload byte of record 0: its CRC fails, its frame holds
    path.write_bytes(bytes(data))
    with pytest.raises(SampleSetError, match=r"record 0 at byte .*fails its CRC32.*saccade_model\.salvage"):
        SampleSet.load(path)
    data[second - 1] ^= 0x55
    data[first + 4 : first + 8] = struct.pack("<I", 10**8)  # and its length field overruns the file: damaged beyond repair
    data[first + 20] ^= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(SampleSetError, match=r"record 0 .*overruns intact later records"):
        SampleSet.load(path)
    data[first : first + 4] = b"XXXX"
    path.write_bytes(bytes(data))
    with pytest.raises(SampleSetError, match=r"record 0 at byte .*bad record marker"):
        SampleSet.load(path)


def test_header_crc_checked(tmp_path: Path) -> None:
    path = tmp_path / "h.samples"
    _write(path, [])
    data = bytearray(path.read_bytes())
    data[-2] ^= 0x01  # inside the JSON metadata
    path.write_bytes(bytes(data))
    with pytest.raises(SampleSetError, match="header metadata fails its CRC32"):
        SampleSet.load(path)


def test_writer_refuses_to_clobber_and_checks_metadata_on_resume(tmp_path: Path) -> None:
    path = tmp_path / "w.samples"
    _write(path, _records(1))
    with pytest.raises(FileExistsError, match=r"w\.samples"):
        SampleSetWriter(path, META)
    with pytest.raises(ValueError, match="differs from the file"):
        SampleSetWriter(path, SampleSetMetadata(rig="other"), resume=True)
    with SampleSetWriter(path, resume=True), pytest.raises(SampleSetError, match="another SampleSetWriter"):
        SampleSetWriter(path, resume=True)
    SampleSetWriter(path, resume=True).close()  # the lock went with the first writer


def test_appends_never_rewrite_earlier_bytes(tmp_path: Path) -> None:
    path = tmp_path / "p.samples"
    records = _records(6, seed=5)
    with SampleSetWriter(path, META) as writer:
        previous = path.read_bytes()
        for record in records:
            writer.append(record)
            now = path.read_bytes()
            assert now[: len(previous)] == previous  # prefix preserved
            previous = now
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _assert_same(SampleSet.load(path), records)


def test_record_validation_quotes_shapes() -> None:
    with pytest.raises(ValueError, match=r"shape \(n, 8\).*\(3, 7\)"):
        SaccadeRecord(start=(0, 0), end=(1, 1), points=np.zeros((3, 7)))
    with pytest.raises(ValueError, match="start must be a finite"):
        SaccadeRecord(start=(np.nan, 0), end=(1, 1), points=np.zeros((0, 8)))
    with pytest.raises(ValueError, match="NaN"):
        SaccadeRecord(start=(0, 0), end=(1, 1), points=np.full((1, 8), np.nan))
    with pytest.raises(ValueError, match="JSON"):
        SampleSetMetadata(extra={"x": object()}).to_json()
    assert zlib.crc32(b"") == 0  # sanity of the checksum used


def test_sigkill_during_appends_keeps_every_completed_saccade(tmp_path: Path) -> None:
    """A real writer process killed with SIGKILL while appending: every saccade it reported done is on disk."""
    path = tmp_path / "killed.samples"
    code = (
        "import sys, numpy as np\n"
        "from saccade_model.samples import SaccadeRecord, SampleSetMetadata, SampleSetWriter\n"
        "rng = np.random.default_rng(0)\n"
        "with SampleSetWriter(sys.argv[1], SampleSetMetadata(rig='r')) as writer:\n"
        "    while True:\n"
        "        k = writer.append(SaccadeRecord(start=(0, 0), end=(1, 1), points=rng.normal(size=(500, 8))))\n"
        "        print(k, flush=True)\n"
    )
    process = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE, text=True)
    assert process.stdout is not None
    reported = [int(process.stdout.readline()) for _ in range(25)]
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=120)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TornRecordWarning)  # the kill may or may not land inside a write
        loaded = SampleSet.load(path)
    assert reported == list(range(25))
    assert loaded.n_saccades >= 25
    assert loaded.n_samples == 500 * loaded.n_saccades


def _offsets(path: Path) -> list[int]:
    """Where each record of an intact sample set starts."""
    data, offsets = path.read_bytes(), []
    offset = data.index(b"SREC")
    while offset < len(data):
        offsets.append(offset)
        offset += 12 + struct.unpack_from("<I", data, offset + 4)[0]
    return offsets


@pytest.mark.parametrize("field", ["length", "marker"])
def test_a_damaged_frame_field_of_the_last_record_loses_no_saccade(tmp_path: Path, field: str) -> None:
    """Every single-byte flip of the last record's length field (or marker): read, resumed and salvaged alike, all kept."""
    from saccade_model.salvage import salvage

    records = _records(5, seed=8)
    records[-1] = SaccadeRecord(start=(1, 2), end=(3, 4), points=np.ones((40, 8)))
    clean = tmp_path / "clean.samples"
    _write(clean, records)
    last = _offsets(clean)[-1]
    positions = range(last + 4, last + 8) if field == "length" else range(last, last + 4)
    for position in positions:
        for flip in (0x01, 0x80, 0xFF):
            data = bytearray(clean.read_bytes())
            data[position] ^= flip
            path = tmp_path / f"d{position}_{flip}.samples"
            path.write_bytes(bytes(data))
            with pytest.warns(RepairedRecordWarning, match=rf"record 4 at byte {last}: its {field} field is damaged"):
                _assert_same(SampleSet.load(path), records)
            with pytest.raises(SampleSetError, match=f"its {field} field"):
                SampleSet.load(path, strict=True)
            result = salvage(path, tmp_path / f"s{position}_{flip}.samples")
            assert result.success and result.saccades == 5 and result.repaired[0][0] == last, result.message
            assert ": intact;" not in result.message and f"its {field} field is damaged" in result.message
            with pytest.warns(RepairedRecordWarning, match="rewritten before resuming"):
                writer = SampleSetWriter(path, resume=True)
            assert writer.n_saccades == 5  # nothing cut off
            writer.append(records[0])
            writer.close()
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # mended: it reads clean
                _assert_same(SampleSet.load(path, strict=True), [*records, records[0]])


def test_reader_resume_and_salvage_agree_on_every_byte_of_the_last_record(tmp_path: Path) -> None:
    """One flipped byte anywhere in the last record: the reader, a resuming writer and salvage keep the same saccades."""
    from saccade_model.salvage import salvage

    records = _records(4, seed=9)
    records[-1] = SaccadeRecord(start=(1, 2), end=(3, 4), points=np.ones((2, 8)))
    clean = tmp_path / "clean.samples"
    _write(clean, records)
    last, size = _offsets(clean)[-1], clean.stat().st_size
    for position in range(last, size):
        data = bytearray(clean.read_bytes())
        data[position] ^= 0x10
        path = tmp_path / "d.samples"
        path.write_bytes(bytes(data))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RepairedRecordWarning)
            try:
                read: int | None = SampleSet.load(path).n_saccades
            except SampleSetError:
                read = None
            kept = salvage(path, tmp_path / f"s{position}.samples")
            try:
                with SampleSetWriter(path, resume=True) as writer:
                    resumed: int | None = writer.n_saccades
            except SampleSetError:
                resumed = None
        if read is None:  # damage that costs the record: the reader and resume refuse, salvage drops it and says so
            assert resumed is None and not kept.success and kept.saccades == 3, (position, kept.message)
        else:
            assert read == resumed == kept.saccades == 4 and kept.success, (position, read, resumed, kept.message)
