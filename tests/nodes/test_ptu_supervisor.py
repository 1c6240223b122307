"""The ptu_driver node's cores without ROS: limit policy, the supervisor over a real pty (ptu/cmd: tests/ros/test_ptu_command.py)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

from saccade_ptu_driver import PtuDriver, PtuLimits
from saccade_ptu_driver.supervisor import LimitMode, PtuCommand, PtuSupervisor, decide
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator

LIMITS = PtuLimits(-90.0, 90.0, -47.0, 31.0, 1.6, 150.0, 1.6, 150.0)
# A quick unit: 20000 positions/s, no output pacing (the node tests use the paced rig unit).
FAST = EmulatorConfig(max_speed=40000, speed=20000, accel=200000, base_speed=1000, reset_duration=0.3, baudrate=None)


def test_clamp_moves_an_out_of_limit_target_onto_the_limit_and_says_so() -> None:
    d = decide(PtuCommand(120.0, -50.0, 200.0, None), LIMITS, LimitMode.CLAMP)
    assert d.command == PtuCommand(90.0, -47.0, 150.0, None)
    assert d.clamped and not d.rejected
    assert len(d.messages) == 3
    assert "pan target +120.0000 deg" in d.messages[0] and "maximum +90.0000 deg" in d.messages[0]
    assert "tilt target -50.0000 deg" in d.messages[1] and "minimum -47.0000 deg" in d.messages[1]
    assert "pan speed +200.0000 deg/s" in d.messages[2] and "+150.0000 deg/s" in d.messages[2]


def test_reject_refuses_the_whole_command_naming_value_and_limit() -> None:
    d = decide(PtuCommand(10.0, 40.0), LIMITS, "reject")
    assert d.rejected and d.command is None
    assert d.messages == (("tilt target +40.0000 deg (+0.69813 rad) is beyond the unit's maximum +31.0000 deg (+0.54105 rad); command rejected, nothing sent"),)


def test_within_limits_passes_unchanged_and_zero_speed_means_the_units_speed() -> None:
    d = decide(PtuCommand(-89.9, 30.9, 0.0, -20.0), LIMITS, LimitMode.REJECT)
    assert d.command == PtuCommand(-89.9, 30.9, None, 20.0) and not d.clamped and d.messages == ()


@pytest.mark.parametrize("mode", list(LimitMode))
def test_non_finite_values_are_refused_in_every_mode(mode: LimitMode) -> None:
    for command in (PtuCommand(math.nan, 0.0), PtuCommand(0.0, math.inf), PtuCommand(0.0, 0.0, math.nan, None)):
        d = decide(command, LIMITS, mode)
        assert d.rejected and "not a finite number" in d.messages[0]
    assert decide(PtuCommand(None, None), LIMITS, mode).rejected


def _steps_until(supervisor: PtuSupervisor, done, timeout: float = 5.0):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        snapshot = supervisor.step()
        if done(snapshot):
            return snapshot
        time.sleep(0.02)
    raise AssertionError(f"not within {timeout} s; last {snapshot}")


def test_supervisor_moves_clamps_survives_an_unplug_and_goes_on(tmp_path: Path) -> None:
    link = tmp_path / "ptu"
    emulator = PtuEmulator(FAST, link_path=link)
    emulator.start()
    reports: list[tuple[int, str]] = []
    supervisor = PtuSupervisor(
        PtuDriver(str(link), timeout=0.5, connect=False), reconnect_interval=0.1, report=lambda level, text: reports.append((level, text))
    )
    try:
        s = _steps_until(supervisor, lambda s: s.connected and s.state is not None and not s.state.moving)
        assert s.limits is not None and s.limits.pan_max == pytest.approx(90.0, abs=0.02)
        supervisor.submit(PtuCommand(500.0, 0.0))  # replaced before it is sent: latest wins
        supervisor.submit(PtuCommand(100.0, 10.0))
        s = _steps_until(supervisor, lambda s: s.state is not None and not s.state.moving and s.commands_sent == 1)
        assert (s.state.pan, s.state.tilt) == pytest.approx((s.limits.pan_max, 10.0), abs=0.02)
        assert s.commands_clamped == 1 and any("clamped" in text for _, text in reports)
        assert emulator.position_deg()[0] <= 90.0 + 1e-9

        emulator.stop()  # the port vanishes
        s = _steps_until(supervisor, lambda s: not s.connected)
        assert s.state is None and s.disconnects == 1 and "PTU" in s.last_error
        ok, message = supervisor.halt()
        assert not ok and "not connected" in message
        emulator.start()
        _steps_until(supervisor, lambda s: s.connected and s.state is not None)
        supervisor.submit(PtuCommand(-20.0, 5.0, 40.0, None))  # pan at 40 deg/s, tilt at the unit's speed
        s = _steps_until(supervisor, lambda s: s.state is not None and not s.state.moving and s.commands_sent == 2)
        assert (s.state.pan, s.state.tilt) == pytest.approx((-20.0, 5.0), abs=0.02)
        pan_speed, tilt_speed = supervisor.driver.speed()
        assert pan_speed == pytest.approx(40.0, abs=0.02) and tilt_speed == pytest.approx(FAST.speed * 46.2857 / 3600, rel=1e-3)
        assert s.stats.reconnects == 1 and any("reconnected" in text for _, text in reports)
    finally:
        supervisor.driver.close()
        emulator.stop()


def test_a_refused_or_impossible_position_reply_is_a_counted_link_error_and_the_supervisor_goes_on(tmp_path: Path) -> None:
    """Line noise as the CI saw it ('! Illegal' in reply to TP; '* 99999999') never ends the I/O nor becomes a state."""
    from saccade_ptu_driver.errors import PtuCommandError

    link = tmp_path / "ptu"
    emulator = PtuEmulator(FAST, link_path=link)
    emulator.start()
    reports: list[tuple[int, str]] = []
    driver = PtuDriver(str(link), timeout=0.5, connect=False)
    supervisor = PtuSupervisor(driver, reconnect_interval=0.1, report=lambda level, text: reports.append((level, text)))
    try:
        _steps_until(supervisor, lambda s: s.connected and s.state is not None)
        real = driver.position_steps
        faults = iter([PtuCommandError("the unit refused 'TP': 'Illega* 0'"), (99999999, 0)])

        def noisy() -> tuple[int, int]:
            fault = next(faults, None)
            if fault is None:
                return real()
            if isinstance(fault, Exception):
                raise fault
            return fault

        driver.position_steps = noisy  # type: ignore[method-assign]
        first = supervisor.step()  # the refused query
        assert first.connected and "Illega" in first.last_error
        second = supervisor.step()  # the impossible position: refused as a garbled reply, never published as a state
        assert "position 99999999, outside its limits" in second.last_error
        assert second.state is None or abs(second.state.pan) <= 90.0 + 0.02
        third = _steps_until(supervisor, lambda s: s.state is not None and s.connected)
        assert abs(third.state.pan) < 1.0  # sampled again, as before the noise
        assert sum("in a row" in text for _, text in reports) == 2
    finally:
        driver.close()
        emulator.stop()
