"""Trapezoidal motion profile (saccade_sim.motion): durations, kinematic bounds, re-targeting."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from saccade_sim.motion import TrapezoidalAxis, move_duration


def test_move_duration_trapezoid_triangle_and_base_speed() -> None:
    # accelerate 1 s (50 u), cruise 900 u at 100 u/s (9 s), decelerate 1 s
    assert move_duration(1000, 100, 100) == pytest.approx(11.0)
    assert move_duration(-1000, 100, 100) == pytest.approx(11.0)
    # triangular: peak speed sqrt(a*d) = 50 < 100, 0.5 s up and 0.5 s down
    assert move_duration(25, 100, 100) == pytest.approx(1.0)
    # base speed 50: ramps 50->100 take 0.5 s and 37.5 u each; cruise 925 u
    assert move_duration(1000, 100, 100, base_speed=50) == pytest.approx(10.25)
    # base speed above the desired speed is the desired speed: constant-speed move
    assert move_duration(100, 10, 1, base_speed=1000) == pytest.approx(10.0)
    assert move_duration(0, 100, 100) == 0.0


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"distance": 1, "speed": 0, "accel": 1}, "speed must be > 0, got 0"),
        ({"distance": 1, "speed": 1, "accel": -2}, "accel must be > 0, got -2"),
        ({"distance": math.nan, "speed": 1, "accel": 1}, "distance must be finite, got nan"),
        ({"distance": 1, "speed": 1, "accel": 1, "base_speed": -1}, "base_speed must be >= 0, got -1"),
    ],
)
def test_move_duration_rejects_bad_arguments(kwargs: dict[str, float], needle: str) -> None:
    with pytest.raises(ValueError, match=re.escape(needle)):
        move_duration(**kwargs)


def _sample(axis: TrapezoidalAxis, t0: float, t1: float, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ts = np.arange(t0, t1, dt)
    ps = np.array([axis.position(t) for t in ts])
    vs = np.array([axis.velocity(t) for t in ts])
    return ts, ps, vs


def test_axis_reaches_target_within_speed_and_acceleration_limits() -> None:
    axis = TrapezoidalAxis(speed=100.0, accel=400.0, position=10.0, now=5.0)
    eta = axis.command(510.0, now=5.0)
    assert eta == pytest.approx(move_duration(500, 100, 400))
    assert axis.is_moving(5.0 + eta / 2)
    assert not axis.is_moving(5.0 + eta + 1e-6)
    _, ps, vs = _sample(axis, 5.0, 5.0 + eta + 0.1)
    assert ps[-1] == pytest.approx(510.0)
    assert np.all(np.diff(ps) >= -1e-9)  # monotone, no overshoot
    assert ps.max() <= 510.0 + 1e-9
    assert np.abs(vs).max() <= 100.0 + 1e-9
    assert np.abs(np.diff(vs) / 1e-3).max() <= 400.0 * 1.001
    assert axis.velocity(5.0 + eta + 0.1) == 0.0
    assert axis.position(0.0) == pytest.approx(10.0)  # before the command: where it started


def test_base_speed_jumps_and_is_not_exceeded_by_the_ramps() -> None:
    axis = TrapezoidalAxis(speed=100.0, accel=100.0, base_speed=30.0)
    eta = axis.command(1000.0, now=0.0)
    assert axis.velocity(0.0) == pytest.approx(30.0)  # starts at the base speed at once
    assert axis.velocity(eta - 1e-6) == pytest.approx(30.0, abs=1e-3)  # stops from the base speed
    assert eta == pytest.approx(move_duration(1000, 100, 100, 30))


def test_retarget_on_the_fly_reverses_smoothly() -> None:
    axis = TrapezoidalAxis(speed=100.0, accel=200.0)
    axis.command(1000.0, now=0.0)
    t_switch = 1.0  # at full speed 100 u/s by now
    p_switch = axis.position(t_switch)
    eta = axis.command(0.0, now=t_switch)
    _, ps, vs = _sample(axis, t_switch, t_switch + eta + 0.05)
    assert ps[0] == pytest.approx(p_switch)
    # keeps going forward while it decelerates: stop distance v^2 / (2a) = 25 u
    assert ps.max() == pytest.approx(p_switch + 25.0, abs=0.1)
    assert np.abs(np.diff(ps)).max() <= 100.0 * 1e-3 + 1e-9  # continuous position
    assert np.abs(np.diff(vs) / 1e-3).max() <= 200.0 * 1.001  # continuous velocity (no base speed)
    assert axis.position(t_switch + eta) == pytest.approx(0.0)
    assert not axis.is_moving(t_switch + eta)


def test_retarget_too_close_to_stop_overshoots_then_comes_back() -> None:
    axis = TrapezoidalAxis(speed=100.0, accel=100.0)
    axis.command(1000.0, now=0.0)
    p = axis.position(2.0)  # cruising at 100 u/s; needs 50 u to stop
    eta = axis.command(p + 10.0, now=2.0)
    _, ps, _ = _sample(axis, 2.0, 2.0 + eta + 0.01)
    assert ps.max() == pytest.approx(p + 50.0, abs=0.1)
    assert ps[-1] == pytest.approx(p + 10.0)


def test_halt_decelerates_and_stops_short_of_the_target() -> None:
    axis = TrapezoidalAxis(speed=100.0, accel=100.0)
    axis.command(1000.0, now=0.0)
    p, v = axis.position(3.0), axis.velocity(3.0)
    stop = axis.halt(3.0)
    assert v == pytest.approx(100.0)
    assert stop == pytest.approx(p + 50.0)
    assert axis.target == pytest.approx(stop)
    assert axis.is_moving(3.5) and not axis.is_moving(4.0 + 1e-9)
    assert axis.position(10.0) == pytest.approx(stop)
    assert stop < 1000.0


def test_speed_change_on_the_fly_and_acceleration_at_next_command() -> None:
    axis = TrapezoidalAxis(speed=100.0, accel=100.0)
    axis.command(10_000.0, now=0.0)
    axis.set_speed(20.0, now=2.0)
    assert axis.velocity(2.5) == pytest.approx(50.0)  # decelerating at 100 u/s^2
    assert axis.velocity(4.0) == pytest.approx(20.0)
    axis.set_accel(10.0)
    assert axis.velocity(4.1) == pytest.approx(20.0)  # not on the fly
    assert axis.accel == 10.0
    axis.command(20_000.0, now=5.0)
    axis.set_speed(100.0, now=5.0)
    assert axis.velocity(6.0) == pytest.approx(30.0)  # now ramps at 10 u/s^2
    with pytest.raises(ValueError, match=r"speed must be > 0, got 0\.0"):
        axis.set_speed(0.0, now=6.0)


def test_place_and_random_retargets_keep_kinematic_bounds() -> None:
    rng = np.random.default_rng(7)
    axis = TrapezoidalAxis(speed=300.0, accel=2000.0, base_speed=20.0)
    t = 0.0
    last = 0.0
    for _ in range(40):
        target = float(rng.uniform(-500, 500))
        axis.command(target, now=t)
        dt = float(rng.uniform(0.01, 0.3))
        _, ps, vs = _sample(axis, t, t + dt, 1e-4)
        assert np.abs(vs).max() <= 300.0 + 1e-6
        assert np.abs(np.diff(ps)).max() <= 300.0 * 1e-4 + 1e-9
        assert abs(ps[0] - last) <= 300.0 * 1e-4 + 1e-9
        t += dt
        last = axis.position(t)
    axis.command(123.0, now=t)
    assert axis.position(axis.arrival_time()) == pytest.approx(123.0)
    axis.place(-7.0, now=t + 100)
    assert axis.position(t + 100) == -7.0 and not axis.is_moving(t + 100)
