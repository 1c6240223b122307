"""The PTU-D46 emulator built from the rig file: a real driver over a real pty reads the rig's unit.

Both ways of building it: :meth:`EmulatorConfig.from_rig` in process, and the CLI
``python -m saccade_sim.ptu_emulator`` with its default rig. The driver reads limits
(``PN PX TN TX``) and resolution (``PR TR``) from the unit, so what it reports is what the
emulated unit says on the wire.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from saccade_ptu_driver import PtuDriver
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator, config_from_args, parse_args
from saccade_sim.rig import Rig


def _assert_driver_reads_the_rig(driver: PtuDriver, rig: Rig) -> None:
    expected, step = rig.ptu.limits, rig.ptu.resolution_deg
    limits, resolution = driver.limits, driver.resolution
    for name in ("pan_min", "pan_max", "tilt_min", "tilt_max"):
        got, want = getattr(limits, name), getattr(expected, name)
        assert abs(got - want) <= step * (1 + 1e-6), (name, got, want, step)  # within one step
    assert resolution.pan == pytest.approx(step, rel=1e-6) and resolution.tilt == pytest.approx(step, rel=1e-6)
    assert resolution.pan_arcsec == pytest.approx(step * 3600.0, rel=1e-6)


def test_from_rig_takes_steps_resolution_and_motion_from_the_rig(rig: Rig) -> None:
    config = EmulatorConfig.from_rig(rig, baudrate=None)
    assert (config.pan_min, config.pan_max) == rig.ptu.pan_limit_steps == (-6976, 6976)  # 90 deg / 0.0129 deg
    assert (config.tilt_min, config.tilt_max) == rig.ptu.tilt_limit_steps == (-3643, 2403)
    assert config.pan_resolution == config.tilt_resolution == pytest.approx(46.44)  # 0.0129 deg in arc-seconds
    assert config != EmulatorConfig()  # not the built-in paper defaults (46.2857")
    per_deg = 1.0 / rig.ptu.resolution_deg
    assert config.max_speed == config.speed == round(rig.ptu.max_speed_deg_s * per_deg)
    assert config.accel == round(rig.ptu.acceleration_deg_s2 * per_deg)
    assert config.base_speed == round(rig.ptu.base_speed_deg_s * per_deg)
    assert config.baudrate is None
    slower = EmulatorConfig.from_rig(rig, speed=30.0)
    assert slower.speed == round(30.0 * per_deg) and slower.max_speed == config.max_speed


@pytest.fixture
def rig_emulator(rig: Rig, tmp_path: Path) -> Iterator[PtuEmulator]:
    emulator = PtuEmulator(EmulatorConfig.from_rig(rig, baudrate=None), link_path=tmp_path / "ptu")
    emulator.start()
    yield emulator
    emulator.stop()


def test_driver_on_the_emulated_rig_unit_reads_the_rigs_limits_and_resolution(rig_emulator: PtuEmulator, rig: Rig) -> None:
    with PtuDriver(rig_emulator.port, timeout=0.5) as driver:
        _assert_driver_reads_the_rig(driver, rig)
        # and the reachable extreme is one the rig's own quantisation gives
        assert driver.axis_info("pan").max_position == rig.ptu.to_steps(rig.ptu.pan_max_deg, 0.0)[0]


def test_cli_serves_the_default_rigs_unit(rig: Rig, tmp_path: Path) -> None:
    link = tmp_path / "cli-ptu"
    proc = subprocess.Popen([sys.executable, "-m", "saccade_sim.ptu_emulator", "--link", str(link), "--baud", "0"], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert str(link) in proc.stdout.readline()
        with PtuDriver(str(link), timeout=1.0) as driver:
            _assert_driver_reads_the_rig(driver, rig)
    finally:
        proc.terminate()
        assert proc.wait(timeout=5) == 0


def test_cli_options_override_the_rig(rig: Rig, capsys: pytest.CaptureFixture[str]) -> None:
    config = config_from_args(parse_args(["--pan-limits", "-45", "45", "--max-speed", "30"]))
    assert (config.pan_min, config.pan_max) == (-3488, 3488)  # 45 deg at the rig's 0.0129 deg per position
    assert (config.tilt_min, config.tilt_max) == rig.ptu.tilt_limit_steps
    assert config.max_speed == config.speed == round(30.0 / rig.ptu.resolution_deg)
    with pytest.raises(SystemExit):
        parse_args(["--resolution", "0"])
    assert "must be a finite number > 0, got '0'" in capsys.readouterr().err
