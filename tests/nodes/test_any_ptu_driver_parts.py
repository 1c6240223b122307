"""The pure parts that let the nodes use any PTU driver: the step learned from positions, a URDF's joint limits, where
the range comes from and the one line that says so, and the settling judged from 10 Hz positions alone."""

from __future__ import annotations

import math

import numpy as np
import pytest

from saccade_core.head import HeadLimits
from saccade_ros.joint_steps import StepEstimator, float_gcd
from saccade_ros.limit_sources import assumption_line, head_range, provisional_step
from saccade_ros.position_settling import PositionSettling
from saccade_ros.urdf_limits import joint_limits_deg
from saccade_sim.motion import TrapezoidalAxis

ARCSEC = 46.44  # the emulated unit's resolution, arc-seconds per position (PR)


def _flir_positions_deg(counts: np.ndarray) -> np.ndarray:
    """What a node reads from flir_ptu: count * resolution, the resolution a float in radians, back in degrees."""
    res = float(np.float32(math.radians(ARCSEC / 3600.0)))  # flir_ptu keeps the resolution as a C float
    return np.degrees(counts * res)


def _sampled_moves(n_moves: int, seed: int) -> np.ndarray:
    """Positions (steps) of a pan axis sampled at 10 Hz over random trapezoidal moves (60 deg/s, 300 deg/s^2)."""
    rng = np.random.default_rng(seed)
    per_deg = 3600.0 / ARCSEC
    axis = TrapezoidalAxis(speed=60 * per_deg, accel=300 * per_deg, base_speed=0.0, now=0.0)
    t, out = 0.0, [0]
    for _ in range(n_moves):
        end = t + axis.command(round(rng.uniform(-40, 40) * per_deg), t)
        while t < end + 0.2:
            t += 0.1
            out.append(round(axis.position(t)))
    return np.asarray(out)


def test_the_step_is_learned_from_sampled_moves_and_not_before() -> None:
    positions = _flir_positions_deg(_sampled_moves(4, seed=1))
    est = StepEstimator()
    answers = []
    for p in positions:
        est.add(float(p))
        answers.append(est.step)
    assert answers[0] is None and answers[5] is None  # too few positions: no guess
    assert answers[-1] == pytest.approx(ARCSEC / 3600.0, rel=1e-6)
    assert est.quantised
    # an offset of the driver (a calibration) shifts no step
    shifted = StepEstimator()
    for p in positions + 0.3 * ARCSEC / 3600.0:
        shifted.add(float(p))
    assert shifted.step == pytest.approx(ARCSEC / 3600.0, rel=1e-6)


def test_a_steady_cruise_does_not_pass_for_the_step() -> None:
    """Samples 37 steps apart (a unit cruising at a constant speed) are all multiples of 37 steps: no answer from them
    until the axis has stood at a few places."""
    est = StepEstimator()
    for k in range(30):
        est.add(k * 37 * STEP)
    assert est.step is None
    for end in (1234, -567, 89, 3001, -2203, 640, 17, -998):  # moves that end, the ends reported twice
        est.add(end * STEP)
        est.add(end * STEP)
    assert est.step == pytest.approx(STEP, rel=1e-9)


def test_positions_on_no_grid_give_no_step() -> None:
    est = StepEstimator()
    for p in np.random.default_rng(2).uniform(-30, 30, 40):
        est.add(float(p))
    assert est.step is None and not est.quantised


def test_float_gcd() -> None:
    q = 0.0129
    assert float_gcd(465 * q, 466 * q, 1e-9) == pytest.approx(q)
    assert float_gcd(0.0, 7 * q, 1e-9) == pytest.approx(7 * q)
    assert float_gcd(12 * q, 18 * q, 1e-9) == pytest.approx(6 * q)


URDF = """<robot name="head"><link name="base"/><link name="pan"/><link name="tilt"/>
  <joint name="ptu_pan" type="revolute"><parent link="base"/><child link="pan"/>
    <limit lower="-1.5707963" upper="1.5707963" velocity="1.0472" effort="30"/></joint>
  <joint name="ptu_tilt" type="revolute"><parent link="pan"/><child link="tilt"/>
    <limit lower="-0.8203047" upper="0.5410521" velocity="1.0472" effort="30"/></joint>
  <joint name="spin" type="continuous"><parent link="tilt"/><child link="base"/></joint>
</robot>"""


def test_urdf_joint_limits_in_degrees() -> None:
    pan, tilt = joint_limits_deg(URDF, ("ptu_pan", "ptu_tilt"))
    assert (pan.lower, pan.upper) == pytest.approx((-90.0, 90.0), abs=1e-5)
    assert (tilt.lower, tilt.upper) == pytest.approx((-47.0, 31.0), abs=1e-5)
    assert pan.velocity == pytest.approx(60.0, abs=1e-3)


@pytest.mark.parametrize(
    ("text", "names", "quoted"),
    [
        (URDF, ("pan", "ptu_tilt"), "no joint 'pan'"),
        (URDF, ("ptu_pan", "spin"), "joint 'spin' (continuous) has no <limit"),
        (URDF.replace('lower="-1.5707963"', 'lower="left"'), ("ptu_pan", "ptu_tilt"), "must be numbers"),
        (URDF.replace('upper="1.5707963"', 'upper="-2"'), ("ptu_pan", "ptu_tilt"), "must be below upper"),
        ("<robot", ("ptu_pan", "ptu_tilt"), "not valid XML"),
        ("<sdf/>", ("ptu_pan", "ptu_tilt"), "must be <robot>, got <sdf>"),
    ],
)
def test_urdf_errors_name_the_joint(text: str, names: tuple[str, str], quoted: str) -> None:
    with pytest.raises(ValueError, match=quoted.replace("(", r"\(").replace(")", r"\)")):
        joint_limits_deg(text, names)


def test_the_range_comes_from_the_unit_then_the_urdf_then_the_parameters() -> None:
    unit = HeadLimits(-150.0, 150.0, -45.0, 30.0, 0.0514)
    urdf = ((-90.0, 90.0), (-47.0, 31.0))
    assert head_range(unit, urdf, "topic robot_description", None, None).origin == "ptu/limits"
    r = head_range(None, urdf, "topic robot_description", (-60.0, 120.0), None)
    assert (r.pan, r.tilt) == ((-60.0, 90.0), (-47.0, 31.0))
    assert r.origin == "the URDF's joint limits (topic robot_description) narrowed by the parameters pan_limits_deg/tilt_limits_deg"
    r = head_range(None, None, "", (-90.0, 90.0), (-47.0, 31.0))
    assert r.origin == "the parameters pan_limits_deg/tilt_limits_deg" and r.with_step(0.0129).resolution == 0.0129
    assert provisional_step(r) == pytest.approx(1e-4 * 78.0)
    with pytest.raises(ValueError, match="tilt_limits_deg is not set: give the range in degrees"):
        head_range(None, None, "", (-90.0, 90.0), None)
    with pytest.raises(ValueError, match="leaves nothing of ptu/limits"):
        head_range(unit, None, "", (160.0, 170.0), None)


def test_the_one_line_names_what_is_missing_and_what_is_assumed() -> None:
    r = head_range(None, None, "", (-90.0, 90.0), (-47.0, 31.0))
    line = assumption_line(5.0, r, "learned from the joint_states positions (0.0129 deg)", motion_reports=False)
    assert line == (
        "no ptu/limits from the PTU driver within 5 s of its first joint_states: using pan [-90, 90] deg, tilt "
        "[-47, 31] deg from the parameters pan_limits_deg/tilt_limits_deg; step: learned from the joint_states "
        "positions (0.0129 deg); settling judged from joint_states alone (no ptu/moving, ptu/arrived)"
    )


STEP = ARCSEC / 3600.0


def _samples(axis: TrapezoidalAxis, t0: float, t1: float, period: float = 0.1, phase: float = 0.03) -> list[tuple[float, tuple[float, float]]]:
    """10 Hz samples (whole steps, in degrees) of a pan move, tilt at 0."""
    times = np.arange(t0 + phase, t1, period)
    return [(float(t), (round(axis.position(t)) * STEP, 0.0)) for t in times]


def test_settled_from_the_first_sample_at_the_target_once_the_next_agrees() -> None:
    per_deg = 1.0 / STEP
    axis = TrapezoidalAxis(speed=60 * per_deg, accel=300 * per_deg, base_speed=0.0, now=0.0)
    end = axis.command(round(20.0 * per_deg), 0.02)  # the command takes 20 ms to reach the unit
    judge = PositionSettling((0.0, 0.0), (20.0, 0.0), commanded_at=0.0, tolerance=2 * STEP, agree=0.5 * STEP)
    samples = _samples(axis, 0.0, 2.0)
    first_there = next(t for t, p in samples if abs(p[0] - 20.0) <= 2 * STEP)
    assert end <= first_there < end + 0.1
    seen = []
    for t, p in samples:
        judge.add(t, p)
        seen.append((t, judge.settled_since))
    assert all(since is None for t, since in seen if t <= first_there)  # the first sample there is not enough alone
    assert [since for t, since in seen if t > first_there][0] == pytest.approx(first_there)  # the next confirms it
    assert judge.moved


def test_a_sample_measured_before_the_command_or_passing_the_target_does_not_settle() -> None:
    judge = PositionSettling((0.0, 0.0), (0.0, 0.0), commanded_at=1.0, tolerance=2 * STEP, agree=0.5 * STEP)
    judge.add(0.9, (0.0, 0.0))  # measured before the command: ignored
    judge.add(1.05, (0.0, 0.0))
    assert judge.settled_since is None and judge.samples == 1
    judge.add(1.15, (0.0, 0.0))
    assert judge.settled_since == pytest.approx(1.05)  # already there: the two samples after the command say so
    moving = PositionSettling((0.0, 0.0), (10.0, 0.0), commanded_at=0.0, tolerance=2 * STEP, agree=0.5 * STEP)
    for t, pan in ((0.1, 2.0), (0.2, 9.99), (0.3, 10.0 + 3 * STEP), (0.4, 10.0)):  # overshoot beyond tolerance breaks the run
        moving.add(t, (pan, 0.0))
    assert moving.settled_since is None


def test_with_the_step_unknown_rest_after_motion_or_five_samples_in_place() -> None:
    judge = PositionSettling((0.0, 0.0), (5.0, 0.0), commanded_at=0.0, tolerance=None, agree=1e-6)
    for t, pan in ((0.1, 0.0), (0.2, 0.0), (0.3, 2.5), (0.4, 4.99), (0.5, 4.99)):
        judge.add(t, (pan, 0.0))
    assert judge.settled_since == pytest.approx(0.4)  # it moved and came to rest (truncated a step short)
    stays = PositionSettling((1.0, 0.0), (1.004, 0.0), commanded_at=0.0, tolerance=None, agree=1e-6)
    for k in range(1, 5):
        stays.add(0.1 * k, (1.0, 0.0))
        assert stays.settled_since is None  # the unit may not have started yet
    stays.add(0.5, (1.0, 0.0))
    assert stays.settled_since == pytest.approx(0.1)
