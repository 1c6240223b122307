"""Fixtures of the PTU tests: an emulator on a real pty at a link path, a driver connected to it."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from ptu_helpers import FAST

from saccade_ptu_driver import PtuDriver
from saccade_sim.ptu_emulator import PtuEmulator


@pytest.fixture
def link(tmp_path: Path) -> str:
    """A symlink path for the emulator's pty in this test's own directory."""
    return str(tmp_path / "ptu")


@pytest.fixture
def emulator(link: str) -> Iterator[PtuEmulator]:
    emu = PtuEmulator(FAST, link_path=link)
    emu.start()
    yield emu
    emu.stop()


@pytest.fixture
def driver(emulator: PtuEmulator) -> Iterator[PtuDriver]:
    drv = PtuDriver(emulator.port, timeout=0.5)
    yield drv
    drv.close()
