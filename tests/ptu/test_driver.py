"""PtuDriver against the emulator over a real pty: calibration, moves in real time, limits, halt, reset."""

from __future__ import annotations

import dataclasses
import math
import time

import pytest
from ptu_helpers import FAST

from saccade_ptu_driver import PtuCommandError, PtuDriver, PtuLimitError, PtuTimeout
from saccade_ptu_driver.protocol import Expect
from saccade_ptu_driver.transport import SerialTransport
from saccade_sim.motion import move_duration
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator

DEG = FAST.pan_resolution / 3600  # degrees per position of the FAST unit


def test_connect_reads_limits_and_resolution_from_the_unit(link: str) -> None:
    # an unusual unit (half-step, the manual's limits): nothing may be hard-coded
    config = dataclasses.replace(
        FAST,
        pan_min=-3090,
        pan_max=3090,
        tilt_min=-907,
        tilt_max=604,
        pan_resolution=185.1428,
        tilt_resolution=92.5714,
        max_speed=2902,
        min_speed=31,
        speed=1000,
    )
    with PtuEmulator(config, link_path=link) as emu, PtuDriver(emu.port, timeout=0.5) as drv:
        res = drv.resolution
        assert (res.pan_arcsec, res.tilt_arcsec) == (185.1428, 92.5714)
        assert res.pan == pytest.approx(0.051429, abs=1e-6) and res.tilt == pytest.approx(0.025714, abs=1e-6)
        lim, p, t = drv.limits, 185.1428 / 3600, 92.5714 / 3600
        assert (lim.pan_min, lim.pan_max) == pytest.approx((-3090 * p, 3090 * p))
        assert (lim.tilt_min, lim.tilt_max) == pytest.approx((-907 * t, 604 * t))
        assert (lim.pan_speed_max, lim.tilt_speed_min) == pytest.approx((2902 * p, 31 * t))
        info = drv.axis_info("tilt")
        assert (info.min_position, info.max_position, info.min_speed, info.max_speed) == (-907, 604, 31, 2902)
        drv.move_to(10.0, -10.0, wait=True)
        assert emu.position_deg() == pytest.approx((10.0, -10.0), abs=0.06)
        assert drv.position_steps() == (round(10 / (185.1428 / 3600)), round(-10 / (92.5714 / 3600)))
        assert drv.version().startswith("Pan-Tilt Controller v2.14.0")
        assert drv.stats.error_count == 0


def test_absolute_move_reaches_the_target_no_sooner_than_physics(driver: PtuDriver, emulator: PtuEmulator) -> None:
    t0 = time.monotonic()
    driver.move_to(60.0, -30.0, wait=True)
    elapsed = time.monotonic() - t0
    expected = move_duration(60.0 / DEG, FAST.speed, FAST.accel, FAST.base_speed)  # pan is the longer axis
    assert elapsed >= expected - 0.01
    assert elapsed <= expected + 1.0
    assert driver.position() == pytest.approx((60.0, -30.0), abs=DEG)
    assert emulator.position_deg() == pytest.approx((60.0, -30.0), abs=DEG)
    assert not driver.is_moving()


def test_relative_and_single_axis_moves(driver: PtuDriver, emulator: PtuEmulator) -> None:
    driver.move_to(20.0, 10.0, wait=True)
    driver.move_by(-5.0, 2.5, wait=True)
    assert driver.position() == pytest.approx((15.0, 12.5), abs=DEG)
    driver.move_to(None, -20.0, wait=True)
    assert driver.position() == pytest.approx((15.0, -20.0), abs=DEG)
    driver.move_by(dtilt=1.0)
    driver.move_by(dtilt=1.0)  # from the target of the first, even while it still moves
    driver.wait_until_done()
    assert driver.position() == pytest.approx((15.0, -18.0), abs=DEG)


def test_is_moving_and_measured_velocity(driver: PtuDriver) -> None:
    driver.set_speed(100.0, 100.0)
    driver.move_to(-80.0, None)
    time.sleep(0.3)  # well into the cruise at 100 deg/s
    assert driver.is_moving()
    driver.state()
    time.sleep(0.1)
    state = driver.state()
    assert state.moving
    assert state.pan_velocity == pytest.approx(-100.0, rel=0.15)
    assert state.tilt_velocity == 0.0
    pan, _ = driver.wait_until_done()
    assert pan == pytest.approx(-80.0, abs=DEG)
    assert not driver.state().moving


def test_out_of_limit_targets_raise_before_anything_is_sent(driver: PtuDriver, emulator: PtuEmulator) -> None:
    sent = emulator.commands_received
    with pytest.raises(
        PtuLimitError, match=r"pan target \+95\.0000 deg \(7389 positions\) is beyond the unit's maximum \+90\.0000 deg \(7000 positions, PX\)"
    ) as info:
        driver.move_to(95.0, 0.0)
    assert (info.value.axis, info.value.value, info.value.limit) == ("pan", 95.0, pytest.approx(90.0, abs=1e-3))
    with pytest.raises(PtuLimitError, match=r"tilt target -50\.0000 deg .* minimum -46\.99"):
        driver.move_to(0.0, -50.0)
    with pytest.raises(PtuLimitError, match="tilt target"):
        driver.move_by(0.0, 100.0)
    with pytest.raises(ValueError, match="pan target must be finite, got nan"):
        driver.move_to(math.nan, 0.0)
    with pytest.raises(
        PtuLimitError, match=r"pan speed 0 deg/s \(0 positions/s\) is outside the unit's bounds: its minimum is 1\.594 deg/s \(124 positions/s, PL\)"
    ):
        driver.set_speed(0.0, None)
    with pytest.raises(PtuLimitError, match=r"tilt speed 900 deg/s .* maximum is 514\.3 deg/s \(40000 positions/s, TU"):
        driver.move_to(1.0, 1.0, speed=(None, 900.0))
    with pytest.raises(PtuLimitError, match=r"pan acceleration must be at least one position/s\^2"):
        driver.set_acceleration(-1.0)
    assert emulator.commands_received == sent + 2  # only the two queries of move_by
    assert emulator.position_deg() == (0.0, 0.0)


def test_the_units_own_refusals_map_to_domain_errors(driver: PtuDriver) -> None:
    with pytest.raises(PtuLimitError, match=r"'PP99999'.*Maximum allowable Pan position is 7000") as info:
        driver.command("pp99999")
    assert (info.value.axis, info.value.value, info.value.limit) == ("pan", 99999.0, 7000.0)
    assert info.value.unit_message == "Maximum allowable Pan position is 7000"
    with pytest.raises(PtuLimitError, match="Tilt speed cannot exceed 40000 positions/sec"):
        driver.command("TS50000")
    with pytest.raises(PtuCommandError, match=r"'XYZ'.*Illegal Command") as cmd:
        driver.command("XYZ")
    assert not isinstance(cmd.value, PtuLimitError)
    assert driver.command("PX", expect=Expect.NUMBER).number == 7000
    assert driver.stats.unit_errors == 3
    assert driver.position() == (0.0, 0.0)  # the line is in step after refusals


def test_halt_mid_move_stops_before_the_target(driver: PtuDriver, emulator: PtuEmulator) -> None:
    driver.set_speed(60.0, 60.0)
    driver.move_to(80.0, 25.0)
    time.sleep(0.3)
    driver.halt()
    pan, tilt = driver.wait_until_done(timeout=2.0)
    assert 5.0 < pan < 70.0 and 5.0 < tilt < 25.0 - 1.0
    assert not emulator.state().moving
    assert emulator.position_deg() == pytest.approx((pan, tilt), abs=DEG)
    driver.move_to(0.0, 0.0)
    time.sleep(0.1)
    driver.halt(pan=True, tilt=False)
    driver.wait_until_done(timeout=2.0)
    assert driver.position()[1] == pytest.approx(0.0, abs=DEG)  # tilt went on to its target


def test_reset_homes_the_unit_and_rereads_limits(driver: PtuDriver, emulator: PtuEmulator) -> None:
    driver.move_to(30.0, 10.0, wait=True)
    t0 = time.monotonic()
    driver.reset(timeout=5.0)
    assert time.monotonic() - t0 >= FAST.reset_duration * 0.9
    assert driver.position() == (0.0, 0.0)
    assert not driver.is_moving()
    assert driver.limits.pan_max == pytest.approx(90.0, abs=1e-3)
    assert driver.stats.limit_events_pan == 0  # the reset's own !T!T!P!P are no limit hits


def test_speed_and_acceleration_set_and_query(driver: PtuDriver) -> None:
    driver.set_speed(45.0, 30.0)
    assert driver.speed() == pytest.approx((45.0, 30.0), abs=DEG)
    driver.set_speed(tilt=20.0)
    assert driver.speed() == pytest.approx((45.0, 20.0), abs=DEG)
    driver.set_acceleration(500.0, 250.0)
    assert driver.acceleration() == pytest.approx((500.0, 250.0), abs=DEG)
    t0 = time.monotonic()
    driver.move_to(20.0, None, speed=40.0, wait=True)  # speed given with the move: for that move only
    assert time.monotonic() - t0 >= move_duration(20.0, 40.0, 500.0, FAST.base_speed * DEG) - 0.01
    assert driver.speed() == pytest.approx((40.0, 20.0), abs=DEG)
    driver.move_to(0.0, None, wait=True)  # the next move without one runs at the standing speed again
    assert driver.speed() == pytest.approx((45.0, 20.0), abs=DEG)


def test_a_slow_command_does_not_slow_later_moves_and_known_speeds_are_not_resent(emulator: PtuEmulator) -> None:
    with PtuDriver(emulator.port, default_speed=60.0) as drv:
        drv.move_to(1.0, 1.0, speed=(2.0, 2.0))  # a tiny speed, as a stray ptu/cmd velocity would ask
        drv.halt()
        drv.wait_until_done(timeout=2.0)
        before = emulator.commands_received
        t0 = time.monotonic()
        drv.move_to(10.0, 5.0)
        assert emulator.commands_received - before == 4  # PS, TS back to 60 deg/s; PP, TP
        drv.wait_until_done(timeout=5.0)
        assert time.monotonic() - t0 < 2.0  # 60 deg/s again, not 2 deg/s (5 s)
        assert drv.speed() == pytest.approx((60.0, 60.0), abs=DEG)
        before = emulator.commands_received
        drv.move_to(0.0, 0.0)
        assert emulator.commands_received - before == 2  # PP, TP: the unit has the speeds already
        drv.wait_until_done(timeout=5.0)
        assert emulator.position_deg() == pytest.approx((0.0, 0.0), abs=DEG)


def test_default_speed_is_applied_and_zero_is_refused(emulator: PtuEmulator) -> None:
    with pytest.raises(ValueError, match="default_speed must be > 0 deg/s, got 0"):
        PtuDriver(emulator.port, default_speed=0)
    with PtuDriver(emulator.port, default_speed=25.0) as drv:
        assert drv.speed() == pytest.approx((25.0, 25.0), abs=DEG)
    with pytest.raises(PtuLimitError, match="maximum"):
        PtuDriver(emulator.port, default_speed=10_000.0)


def test_wait_until_done_times_out_clearly_instead_of_hanging(driver: PtuDriver) -> None:
    driver.set_speed(2.0, 2.0)
    driver.move_to(80.0, None)
    t0 = time.monotonic()
    with pytest.raises(PtuTimeout, match=r"motion not done within 0\.2 s: at pan \+0\.\d+") as info:
        driver.wait_until_done(timeout=0.2)
    assert time.monotonic() - t0 < 0.6
    assert info.value.command == "wait_until_done"
    driver.halt()
    driver.wait_until_done(timeout=2.0)


def test_inverted_pan_maps_the_units_direction_onto_ours(emulator: PtuEmulator) -> None:
    config_tilt_limits = (FAST.tilt_min * DEG, FAST.tilt_max * DEG)
    with PtuDriver(emulator.port, invert_pan=True, invert_tilt=True) as drv:
        lim = drv.limits
        assert (lim.tilt_min, lim.tilt_max) == pytest.approx((-config_tilt_limits[1], -config_tilt_limits[0]))
        drv.move_to(10.0, 30.0, wait=True)
        assert emulator.position_deg() == pytest.approx((-10.0, -30.0), abs=DEG)
        assert drv.position() == pytest.approx((10.0, 30.0), abs=DEG)
        with pytest.raises(PtuLimitError, match=r"tilt target \+47\.0000 deg .* maximum \+46\.99"):
            drv.move_to(0.0, 47.0)


def test_emulator_config_speeds_show_through_the_driver(link: str) -> None:
    config = EmulatorConfig.from_degrees(max_speed=300.0, speed=90.0, accel=1000.0, baudrate=None)
    with PtuEmulator(config, link_path=link) as emu, PtuDriver(emu.port) as drv:
        assert drv.speed() == pytest.approx((90.0, 90.0), abs=DEG)
        assert drv.limits.pan_speed_max == pytest.approx(300.0, abs=DEG)


def test_the_expected_arrival_is_when_the_unit_stops(emulator: PtuEmulator) -> None:
    with PtuDriver(emulator.port, default_speed=60.0) as drv:
        drv.set_acceleration(300.0, 300.0)
        assert drv.expected_arrival is None
        drv.state()  # a sample: where the move starts from
        t0 = time.monotonic()
        drv.move_to(30.0, -10.0)
        arrival = drv.expected_arrival
        assert arrival is not None
        expected = move_duration(30.0, 60.0, 300.0, FAST.base_speed * DEG)  # the longer axis' profile, base speed too
        assert arrival - t0 == pytest.approx(expected, abs=0.03)
        time.sleep(max(arrival - 0.08 - time.monotonic(), 0.0))
        assert emulator.position_deg()[0] < 30.0 - 0.5  # shortly before: still on its way
        time.sleep(max(arrival + 0.02 - time.monotonic(), 0.0))
        assert emulator.position_deg() == pytest.approx((30.0, -10.0), abs=DEG)  # just after: there


class _RecordingTransport(SerialTransport):
    """The serial transport, keeping every line the driver writes."""

    def __init__(self, url: str) -> None:
        super().__init__(url)
        self.written: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.written.append(bytes(data))
        super().write(data)


def test_the_longer_move_is_commanded_first(emulator: PtuEmulator) -> None:
    """Each axis starts as its own command reaches the unit (7 ms apart on a 9600-baud line), so the axis with the
    longer way to go is sent first, whichever it is."""
    transport = _RecordingTransport(emulator.port)
    with PtuDriver(transport, default_speed=60.0) as drv:
        drv.state()
        for pan, tilt, first in ((2.0, 20.0, b"TP"), (25.0, 19.0, b"PP"), (24.0, 0.0, b"TP"), (0.0, 2.0, b"PP")):
            transport.written.clear()
            drv.move_to(pan, tilt, wait=True, timeout=5.0)
            (line,) = [w for w in transport.written if b"P" in w and any(c.isdigit() for c in w.decode())]
            assert line.startswith(first), (pan, tilt, line)
            assert emulator.position_deg() == pytest.approx((pan, tilt), abs=DEG)
