"""Requested paths stay inside the data directory, name regular files of bounded size, and errors quote no contents."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from saccade_ros.sandbox import PathRefused, request_path


def test_inside_relative_or_absolute_is_allowed_and_outside_is_refused(tmp_path: Path) -> None:
    data = tmp_path / "data"
    (data / "runs").mkdir(parents=True)
    (data / "runs" / "a.samples").write_bytes(b"x" * 10)
    assert request_path(data, "runs/a.samples", read=True) == (data / "runs" / "a.samples").resolve()
    assert request_path(data, str(data / "runs" / "a.samples"), read=True) == (data / "runs" / "a.samples").resolve()
    assert request_path(data, "new/b.samples", read=False) == (data / "new" / "b.samples").resolve()
    for bad in ("/etc/passwd", "../outside.samples", "runs/../../x", str(tmp_path / "x.samples")):
        with pytest.raises(PathRefused, match="outside the data directory"):
            request_path(data, bad, read=bad != "../outside.samples")
    os.symlink("/etc/passwd", data / "link.samples")  # a link inside that points outside
    with pytest.raises(PathRefused, match="outside the data directory"):
        request_path(data, "link.samples", read=True)
    with pytest.raises(FileNotFoundError):
        request_path(data, "missing.samples", read=True)


def test_devices_fifos_directories_and_huge_files_are_refused_without_reading_them(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    os.mkfifo(data / "pipe.samples")
    os.symlink("/dev/zero", data / "zero.samples")
    (data / "dir.samples").mkdir()
    (data / "big.samples").write_bytes(b"root:x:0" * 1000)
    with pytest.raises(PathRefused, match="not a regular file"):
        request_path(data, "pipe.samples", read=True)  # would block on open
    with pytest.raises(PathRefused):
        request_path(data, "zero.samples", read=True)  # resolves outside (and is a device)
    with pytest.raises(PathRefused, match="is a directory"):
        request_path(data, "dir.samples", read=False)
    with pytest.raises(PathRefused, match=r"holds 8000 bytes, more than the 100 allowed") as info:
        request_path(data, "big.samples", read=True, max_bytes=100)
    assert "root:x" not in str(info.value)
    with pytest.raises(PathRefused, match="NUL"):
        request_path(data, "a\x00b", read=False)
