"""A PTU client we did not write, the PyPI ``flirptu`` (0.0.1a2), drives the emulator on a real pty at 9600 baud.

flirptu talks to the unit over a serial port (pyserial), so it opens the emulator's pty link as it would
``/dev/ttyUSB0``: no TCP bridge. At connection it queries the echo state (``E``), the resolutions
(``PR``/``TR``), the limits (``PN PX TN TX``), the top speeds (``PU``/``TU``) and the speed control mode,
each parsed from the unit's verbose sentences by position (``response[26:]``, ``split()[5]``); a reply
worded differently from the unit's makes its constructor raise or read nonsense.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import flirptu
import pytest
from ptu_helpers import FAST

from saccade_sim.ptu_emulator import PtuEmulator

UNIT = dataclasses.replace(FAST, baudrate=9600, pan_resolution=46.2857, tilt_resolution=23.1429)  # the line paced as the unit's


def test_flirptu_connects_reads_the_unit_moves_it_and_reads_the_positions_back(tmp_path: Path) -> None:
    with PtuEmulator(UNIT, link_path=tmp_path / "ptu") as emulator:
        ptu = flirptu.PTU(emulator.port, timeout=5)
        # what it read at connection, in the unit's units: positions, arc-seconds per position, positions/s
        assert ptu.echo is True
        assert (ptu.panResolution, ptu.tiltResolution) == (UNIT.pan_resolution, UNIT.tilt_resolution)
        assert (ptu.minPan, ptu.maxPan, ptu.minTilt, ptu.maxTilt) == (UNIT.pan_min, UNIT.pan_max, UNIT.tilt_min, UNIT.tilt_max)
        assert (ptu.maxPanSpeed, ptu.maxTiltSpeed) == (UNIT.max_speed, UNIT.max_speed)
        assert ptu.getTargetSpeed() == (UNIT.speed, UNIT.speed)
        # a move it waits for (A), read back as the unit reports it and as the emulated axes stand
        assert ptu.setPosition(1200, -300, blocking=True)
        assert ptu.getPosition() == (1200, -300)
        assert ptu.getTargetPosition() == (1200, -300)
        pan, tilt = emulator.position_deg()
        assert pan == pytest.approx(1200 * UNIT.pan_resolution / 3600) and tilt == pytest.approx(-300 * UNIT.tilt_resolution / 3600)
        assert ptu.setSpeed(4000, 3000)
        assert ptu.getTargetSpeed() == (4000, 3000)
        assert ptu.setPositionOffset(-200, 100, blocking=True)
        assert ptu.getPosition() == (1000, -200)
        # a target beyond the limits: the unit refuses it in its words, the client says so and nothing moves
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            assert not ptu.setPanPosition(UNIT.pan_max + 10)
        assert [str(w.message) for w in caught] == [f"Pan position response: ! Maximum allowable Pan position is {UNIT.pan_max}"]
        assert ptu.getPosition() == (1000, -200)
        assert ptu.halt()
        del ptu  # its finaliser halts the unit and closes the port: while the emulator still serves it
