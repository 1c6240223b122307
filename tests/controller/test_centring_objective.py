"""Centring objective (paper eq. 2) on a forward model, and searching it."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from pinhole_head import PinholeMotionModel

from saccade_controller.baselines import pinhole_target
from saccade_controller.objective import CentringObjective, ForwardPredictor, centring_error
from saccade_controller.search import PAPER_RULES, minimum_search
from saccade_core.head import HeadLimits

FloatArray = npt.NDArray[np.float64]
LIMITS = HeadLimits(-90.0, 90.0, -47.0, 31.0, 0.0129)


class LinearMotionModel:
    """``p(t+1) = p(t) + J (s(t+1) - s(t))`` per camera (px per degree): a known, exact forward model."""

    J_LEFT = np.array([[8.0, 0.3], [-0.2, 8.1]])
    J_RIGHT = np.array([[8.2, -0.1], [0.4, 7.9]])

    def __init__(self) -> None:
        self.calls: list[FloatArray] = []

    def predict(self, inputs: FloatArray) -> FloatArray:
        self.calls.append(np.array(inputs))
        d = inputs[:, 2:4] - inputs[:, 0:2]
        return np.hstack([inputs[:, 4:6] + d @ self.J_LEFT.T, inputs[:, 6:8] + d @ self.J_RIGHT.T])


def test_centring_error_is_eq2() -> None:
    assert centring_error((3.0, 4.0), (0.0, 0.0)) == 5.0
    assert centring_error((10.0, -7.0), (-10.0, 7.0)) == 0.0  # symmetric about the centre counts as centred
    np.testing.assert_allclose(centring_error(np.ones((5, 2)), np.ones((5, 2))), np.full(5, math.sqrt(8.0)))


def test_one_batched_predict_with_the_papers_input_layout() -> None:
    model = LinearMotionModel()
    assert isinstance(model, ForwardPredictor)
    obj = CentringObjective(model, (10.0, -5.0), (40.0, 20.0), (30.0, 21.0), image_size=(640, 480))
    points = np.array([[10.0, -5.0], [5.0, -2.0], [0.0, 0.0]])
    values = obj(points)
    assert len(model.calls) == 1
    np.testing.assert_array_equal(model.calls[0], [[10.0, -5.0, *p, 40.0, 20.0, 30.0, 21.0] for p in points])
    assert values.shape == (3,)
    assert values[0] == pytest.approx(math.hypot(70.0, 41.0))  # no move: eq. 2 of the current pixels
    pred = obj.predict_pixels(points)
    np.testing.assert_allclose(values, centring_error(pred[:, 0:2], pred[:, 2:4]))


def test_linear_model_zero_error_at_the_analytic_centring_state_and_search_finds_it() -> None:
    state, pl, pr = np.array([10.0, -5.0]), np.array([140.0, 60.0]), np.array([110.0, 58.0])
    j = LinearMotionModel.J_LEFT + LinearMotionModel.J_RIGHT
    target = state - np.linalg.solve(j, pl + pr)
    obj = CentringObjective(LinearMotionModel(), state, pl, pr)
    assert obj(target[None, :])[0] == pytest.approx(0.0, abs=1e-9)
    res = minimum_search(obj, state, LIMITS, PAPER_RULES)
    assert res.success, res.message
    assert np.max(np.abs(res.x - target)) < LIMITS.resolution
    assert res.fun < 0.2  # px: within one PTU step of a zero


@pytest.mark.parametrize(("state", "pixel"), [((0.0, 0.0), (150.0, -90.0)), ((30.0, 20.0), (-200.0, 150.0)), ((-45.0, -30.0), (250.0, 100.0))])
def test_search_on_an_exact_pinhole_model_agrees_with_the_geometric_baseline(state: tuple[float, float], pixel: tuple[float, float]) -> None:
    model = PinholeMotionModel(focal=460.0)
    obj = CentringObjective(model, state, pixel, pixel, image_size=(640, 480))
    res = minimum_search(obj, state, LIMITS, PAPER_RULES)
    assert res.success, res.message
    assert len(model.calls) == res.nit and all(c.shape == (9, 8) for c in model.calls)
    expected = pinhole_target(state, pixel, pixel, 460.0)
    assert np.max(np.abs(res.x - expected)) < 2 * LIMITS.resolution
    assert obj(np.array([expected]))[0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "quoted"),
    [
        ({"p_left": (math.nan, 0.0)}, "p_left must be a finite centred pixel (x, y) in px, got (nan, 0.0)"),
        ({"p_right": (0.0, math.inf)}, "p_right must be a finite centred pixel (x, y) in px, got (0.0, inf)"),
        ({"p_left": (1.0, 2.0, 3.0)}, "got (1.0, 2.0, 3.0)"),
        ({"p_left": (320.0, 0.0)}, "p_left (320.0, 0.0) px lies outside the 640x480 image (centred x in [-319.5, 319.5]"),
        ({"p_right": (0.0, -240.0)}, "p_right (0.0, -240.0) px lies outside the 640x480 image"),
        ({"state": (math.nan, 0.0)}, "state must be a finite (pan, tilt) pair in degrees, got (nan, 0.0)"),
        ({"image_size": (640, 0)}, "image_size must be positive integers (width, height), got (640, 0)"),
    ],
)
def test_bad_inputs_rejected_with_the_value_quoted(kwargs: dict[str, object], quoted: str) -> None:
    args: dict[str, object] = {"state": (0.0, 0.0), "p_left": (10.0, 5.0), "p_right": (8.0, 5.0), "image_size": (640, 480)}
    args.update(kwargs)
    with pytest.raises(ValueError) as info:
        CentringObjective(LinearMotionModel(), **args)  # type: ignore[arg-type]
    assert quoted in str(info.value)


def test_edge_pixels_inside_the_image_are_accepted_and_no_image_size_means_no_range_check() -> None:
    CentringObjective(LinearMotionModel(), (0.0, 0.0), (319.5, -239.5), (-319.5, 239.5), image_size=(640, 480))
    CentringObjective(LinearMotionModel(), (0.0, 0.0), (5000.0, 0.0), (0.0, 0.0))


def test_bad_model_or_points_rejected() -> None:
    with pytest.raises(TypeError, match="model must have predict"):
        CentringObjective(object(), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))  # type: ignore[arg-type]

    class Wrong:
        def predict(self, inputs: FloatArray) -> FloatArray:
            return np.zeros((inputs.shape[0], 2))

    with pytest.raises(ValueError, match=r"returned shape \(3, 2\) for inputs \(3, 8\); expected \(3, 4\)"):
        CentringObjective(Wrong(), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))(np.zeros((3, 2)))
    obj = CentringObjective(LinearMotionModel(), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    with pytest.raises(ValueError, match=r"points must have shape \(M, 2\).*got \(2,\)"):
        obj(np.zeros(2))
