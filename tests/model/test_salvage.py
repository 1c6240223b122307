"""Salvaging a damaged sample set keeps every intact saccade (real files, the command line's exit status)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from saccade_model.salvage import salvage
from saccade_model.samples import SaccadeRecord, SampleSet, SampleSetError, SampleSetMetadata, SampleSetWriter

N_SACCADES = 6


def _records() -> list[SaccadeRecord]:
    rng = np.random.default_rng(5)
    return [SaccadeRecord(start=(float(k), 1.0), end=(float(k + 1), -1.0), points=rng.normal(0, 100, (20 + k, 8)), stamp=k + 0.5) for k in range(N_SACCADES)]


@pytest.fixture
def sample_set(tmp_path: Path) -> tuple[Path, list[int]]:
    """A sample set of six saccades on disk, and the byte offset where each record starts."""
    path = tmp_path / "explore.samples"
    offsets = []
    with SampleSetWriter(path, SampleSetMetadata(rig="some_rig", scene="some_room", seed=3)) as writer:
        for record in _records():
            offsets.append(path.stat().st_size)
            writer.append(record)
    return path, offsets


def _damage(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "saccade_model.salvage", *args], capture_output=True, text=True, check=False, timeout=60)


def test_one_flipped_byte_mid_file_costs_one_saccade(sample_set: tuple[Path, list[int]], tmp_path: Path) -> None:
    path, offsets = sample_set
    _damage(path, offsets[2] + 40)  # in the third saccade's payload
    with pytest.raises(SampleSetError, match="record 2 .* CRC32"):
        SampleSet.load(path)
    out = tmp_path / "salvaged.samples"
    done = _run(str(path), str(out))
    assert done.returncode == 3, done.stdout + done.stderr  # a partial copy
    assert f"at byte {offsets[2]}" in done.stdout and "5 saccades" in done.stdout
    kept = SampleSet.load(out, strict=True)
    expected = [r for k, r in enumerate(_records()) if k != 2]
    assert kept.n_saccades == 5 and kept.metadata.rig == "some_rig"
    for got, want in zip(kept.records, expected, strict=True):
        assert np.array_equal(got.points, want.points) and np.array_equal(got.start, want.start) and got.stamp == want.stamp
    with SampleSetWriter(out, resume=True) as writer:  # the copy is a sample set like any other: it resumes
        assert writer.n_saccades == 5


def test_a_damaged_length_field_loses_nothing(sample_set: tuple[Path, list[int]], tmp_path: Path) -> None:
    path, offsets = sample_set
    for k in (1, N_SACCADES - 1):  # in the middle, and the last record (which resume used to cut off as torn)
        _damage(path, offsets[k] + 5)
    result = salvage(path, tmp_path / "salvaged.samples")
    assert result.success and result.saccades == N_SACCADES, result.message
    assert [offset for offset, _ in result.repaired] == [offsets[1], offsets[-1]] and "length field is damaged" in result.message
    kept = SampleSet.load(result.destination, strict=True)
    assert [r.n_samples for r in kept.records] == [r.n_samples for r in _records()]


def test_intact_torn_and_unsalvageable_files_say_so(sample_set: tuple[Path, list[int]], tmp_path: Path) -> None:
    path, offsets = sample_set
    intact = _run(str(path), str(tmp_path / "copy.samples"))
    assert intact.returncode == 0 and "intact; 6 saccades" in intact.stdout
    again = _run(str(path), str(tmp_path / "copy.samples"))
    assert again.returncode == 1 and "never overwrites" in again.stderr  # an existing file is left alone
    path.write_bytes(path.read_bytes()[: offsets[-1] + 30])  # a writer killed mid-append
    torn = salvage(path, tmp_path / "torn.samples")
    assert not torn.success and torn.saccades == N_SACCADES - 1 and torn.damaged == ((offsets[-1], 30),)
    _damage(path, 20)  # the header's metadata
    broken = _run(str(path), str(tmp_path / "none.samples"))
    assert broken.returncode == 1 and "header" in broken.stderr and not (tmp_path / "none.samples").exists()
