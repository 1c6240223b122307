"""Requested paths stay inside the data directory, name regular files of bounded size, and errors quote no contents."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from saccade_model.samples import SampleSetError, SampleSetMetadata, SampleSetWriter
from saccade_ros.sandbox import PathRefused, request_path, writable_path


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


def test_a_file_to_write_lies_in_an_existing_directory_ends_in_the_suffix_and_is_not_reserved(tmp_path: Path) -> None:
    data = tmp_path / "data"
    (data / "runs").mkdir(parents=True)
    model = data / "forward.model"
    reserved = (model, data / "forward.model.previous", data / "mine.samples")
    assert writable_path(data, "run2.samples", suffix=".samples", reserved=reserved) == (data / "run2.samples").resolve()
    assert writable_path(data, str(data / "runs" / "a.samples"), suffix=".samples") == (data / "runs" / "a.samples").resolve()
    for bad, words in (
        ("new/deeper/x.samples", "a request creates no directories"),
        ("notes.txt", "must end with '.samples'"),
        (".hidden.samples", "not start with a dot"),
        (".samples", "must end with"),
        ("forward.model", "one of the node.s own files"),
        ("mine.samples", "one of the node.s own files"),
        ("../x.samples", "outside the data directory"),
    ):
        with pytest.raises(PathRefused, match=words):
            writable_path(data, bad, suffix=".samples", reserved=reserved)
    assert not (data / "new").exists()
    os.symlink(model, data / "alias.samples")  # a link to a reserved file is that file
    model.write_bytes(b"model")
    with pytest.raises(PathRefused, match="own files"):
        writable_path(data, "alias.samples", suffix=".samples", reserved=reserved)


def test_an_existing_file_is_appended_to_only_when_it_is_a_sample_set_no_other_writer_holds(tmp_path: Path) -> None:
    SampleSetWriter.check_appendable(tmp_path / "new.samples")  # a new file: fine
    junk = tmp_path / "junk.samples"
    junk.write_bytes(b"root:x:0:0:root:/root:/bin/bash\n")
    with pytest.raises(SampleSetError, match="not a sample-set file") as info:
        SampleSetWriter.check_appendable(junk)
    assert "root" not in str(info.value).replace(str(tmp_path), "")
    busy = tmp_path / "busy.samples"
    with SampleSetWriter(busy, SampleSetMetadata()):
        with pytest.raises(SampleSetError, match="another writer is appending"):
            SampleSetWriter.check_appendable(busy)
    SampleSetWriter.check_appendable(busy)  # the writer is gone
