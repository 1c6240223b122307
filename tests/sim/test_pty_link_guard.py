"""The emulator's pty link never replaces (nor, on exit, deletes) a file that is not its own link."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator

FAST = EmulatorConfig(max_speed=40000, speed=20000, accel=200000, base_speed=1000, reset_duration=0.3, baudrate=None)


@pytest.mark.parametrize("kind", ["file", "directory", "foreign link"])
def test_an_existing_path_that_is_not_our_link_is_refused_and_kept(tmp_path: Path, kind: str) -> None:
    link = tmp_path / "ptu"
    if kind == "file":
        link.write_text("precious")
    elif kind == "directory":
        link.mkdir()
    else:
        (tmp_path / "elsewhere.txt").write_text("someone's")
        os.symlink(tmp_path / "elsewhere.txt", link)
    with pytest.raises(ValueError, match=f"refusing to replace {link}"):
        PtuEmulator(FAST, link_path=link).start()
    assert link.is_symlink() if kind == "foreign link" else link.exists()
    if kind == "file":
        assert link.read_text() == "precious"


def test_a_stale_link_of_an_earlier_run_is_replaced_and_removed_on_stop(tmp_path: Path) -> None:
    link = tmp_path / "ptu"
    os.symlink("/dev/pts/999999", link)  # a pty link whose emulator died
    emulator = PtuEmulator(FAST, link_path=link)
    emulator.start()
    try:
        assert link.is_symlink() and os.readlink(link) != "/dev/pts/999999"
    finally:
        emulator.stop()
    assert not link.exists() and not link.is_symlink()
