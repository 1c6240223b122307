"""No-learning pinhole baseline (paper ref. [7]): formula, signs, exactness for the ideal head, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pinhole_head import project, rotation

from saccade_controller.baselines import GeometricBaseline, pinhole_target
from saccade_core.head import HeadLimits

LIMITS = HeadLimits(-90.0, 90.0, -47.0, 31.0, 0.0129)


def test_hand_computed_values_at_tilt_zero() -> None:
    # mean pixel (90, 50), f = 460: dpan = -atan(90/460), dtilt = -atan(50 / sqrt(460^2 + 90^2))
    pan, tilt = pinhole_target((0.0, 0.0), (100.0, 50.0), (80.0, 50.0), 460.0)
    assert pan == pytest.approx(-11.070202578, abs=1e-8)
    assert tilt == pytest.approx(-6.088893441, abs=1e-8)
    assert pan == pytest.approx(-math.degrees(math.atan(90.0 / 460.0)), abs=1e-12)
    assert tilt == pytest.approx(-math.degrees(math.atan(50.0 / math.hypot(460.0, 90.0))), abs=1e-12)
    # a pure pan step keeps the formula a plain offset
    pan2, tilt2 = pinhole_target((25.0, 0.0), (100.0, 50.0), (80.0, 50.0), 460.0)
    assert (pan2 - 25.0, tilt2) == pytest.approx((pan, tilt), abs=1e-12)


@pytest.mark.parametrize(
    ("pixel", "sign"),
    [((100.0, 0.0), (-1, 0)), ((-100.0, 0.0), (1, 0)), ((0.0, 80.0), (0, -1)), ((0.0, -80.0), (0, 1))],
)
def test_signs_follow_the_conventions(pixel: tuple[float, float], sign: tuple[int, int]) -> None:
    """Feature right of centre -> pan right (negative); feature below centre -> tilt down (negative)."""
    pan, tilt = pinhole_target((0.0, 0.0), pixel, pixel, 320.0)
    assert (int(np.sign(round(pan, 12))), int(np.sign(round(tilt, 12)))) == sign


def test_centred_feature_needs_no_move() -> None:
    assert pinhole_target((12.0, -20.0), (5.0, 3.0), (-5.0, -3.0), 460.0) == pytest.approx((12.0, -20.0), abs=1e-12)


@pytest.mark.parametrize(("state", "pixel"), [((0.0, 25.0), (-180.0, 120.0)), ((-40.0, -35.0), (250.0, -200.0)), ((60.0, 10.0), (3.0, 230.0))])
def test_exact_for_the_ideal_pinhole_head_at_any_tilt(state: tuple[float, float], pixel: tuple[float, float]) -> None:
    focal = 460.0
    ray = rotation(*state) @ np.array([pixel[0], pixel[1], focal])
    assert np.allclose(project(ray, state, focal), pixel)
    target = pinhole_target(state, pixel, pixel, focal)
    np.testing.assert_allclose(project(ray, target, focal), [0.0, 0.0], atol=1e-9)


def test_target_clipped_to_limits() -> None:
    base = GeometricBaseline(460.0, LIMITS)
    assert base.target((85.0, 0.0), (-300.0, 0.0), (-300.0, 0.0)) == (90.0, 0.0)
    pan, tilt = base.target((0.0, -40.0), (0.0, 200.0), (0.0, 200.0))
    assert tilt == -47.0 and pan == pytest.approx(0.0, abs=1e-12)
    assert base.target((0.0, 0.0), (100.0, 50.0), (80.0, 50.0)) == pinhole_target((0.0, 0.0), (100.0, 50.0), (80.0, 50.0), 460.0)


@pytest.mark.parametrize(
    ("args", "quoted"),
    [
        (((0.0, 0.0), (math.nan, 1.0), (0.0, 0.0), 460.0), "p_left must be a finite centred pixel (x, y) in px, got (nan, 1.0)"),
        (((0.0, 0.0), (0.0, 0.0), (0.0,), 460.0), "p_right must be a finite centred pixel (x, y) in px, got (0.0,)"),
        (((math.inf, 0.0), (0.0, 0.0), (0.0, 0.0), 460.0), "got (inf, 0.0)"),
        (((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), 0.0), "focal_length_px must be > 0 px, got 0.0"),
        (((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), -460.0), "got -460.0"),
    ],
)
def test_bad_inputs_rejected_with_the_value_quoted(args: tuple[object, ...], quoted: str) -> None:
    with pytest.raises(ValueError) as info:
        pinhole_target(*args)  # type: ignore[arg-type]
    assert quoted in str(info.value)


def test_constructor_validates() -> None:
    with pytest.raises(ValueError, match="got nan"):
        GeometricBaseline(math.nan, LIMITS)
    with pytest.raises(TypeError, match="limits must be a HeadLimits, got tuple"):
        GeometricBaseline(460.0, ((-90, 90), (-47, 31)))  # type: ignore[arg-type]
