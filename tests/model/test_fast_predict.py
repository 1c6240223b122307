"""The compiled one-feature forward model (``ForwardModel.feature_predictor``) against ``ForwardModel.predict``.

Real fitted models on the synthetic rig; each local model, with and without the head geometry,
states near the feature's start and far from it (where the neighbours come from the prototypes
left out of the candidates), batches of 1, 9 (a search's grid, which shares one neighbour pool)
and 170 (the coarse look).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
from motion_model import synthetic_samples

from saccade_model.fast_predict import FeaturePredictor
from saccade_model.forward_model import ForwardModel

FloatArray = npt.NDArray[np.float64]


@pytest.fixture(scope="module")
def samples() -> tuple[FloatArray, FloatArray]:
    inputs, outputs, _, _ = synthetic_samples(150, 60, random_state=3)
    rng = np.random.default_rng(3)
    return inputs, outputs + rng.normal(0.0, 0.3, outputs.shape)  # matching noise: the local models have work to do


@pytest.fixture(scope="module", params=["average", "affine", "linear", "geometry"])
def model(request: pytest.FixtureRequest, samples: tuple[FloatArray, FloatArray]) -> ForwardModel:
    inputs, outputs = samples
    if request.param == "geometry":
        return ForwardModel(n_prototypes=1500, n_neighbours=24, geometry="fit", local_model="average", random_state=0).fit(inputs, outputs)
    return ForwardModel(n_prototypes=1500, n_neighbours=24, geometry="none", local_model=request.param, random_state=0).fit(inputs, outputs)


def _full_inputs(state: FloatArray, p_left: FloatArray, p_right: FloatArray, states: FloatArray) -> FloatArray:
    m = states.shape[0]
    return np.column_stack([np.tile(state, (m, 1)), states, np.tile(p_left, (m, 1)), np.tile(p_right, (m, 1))])


@pytest.mark.parametrize("n_candidates", [None, 24])
def test_predictions_equal_the_models_for_grids_near_and_far(model: ForwardModel, n_candidates: int | None) -> None:
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(12):
        state = rng.uniform([-40.0, -30.0], [40.0, 20.0])
        p_left = rng.uniform([-280.0, -200.0], [280.0, 200.0])
        p_right = p_left + rng.uniform([-40.0, -3.0], [-5.0, 3.0])
        fast = FeaturePredictor(model, state, p_left, p_right, n_candidates=n_candidates)
        for step in (30.0, 3.0, 0.05):  # a search's first, middle and last grids
            centre = state + rng.uniform(-20.0, 20.0, 2)
            grid = centre + step * np.array([(i, j) for j in (-1, 0, 1) for i in (-1, 0, 1)], dtype=np.float64)
            for states in (grid, grid[4:5]):
                expected = model.predict(_full_inputs(state, p_left, p_right, states))
                worst = max(worst, float(np.max(np.abs(fast.predict(states) - expected))))
        coarse = state + rng.uniform(-60.0, 60.0, (170, 2))
        worst = max(worst, float(np.max(np.abs(fast.predict(coarse) - model.predict(_full_inputs(state, p_left, p_right, coarse))))))
    assert worst < 1e-6, f"largest difference {worst} px"


def test_the_factory_and_the_class_agree(model: ForwardModel) -> None:
    state, p_left, p_right = np.array([5.0, -3.0]), np.array([120.0, -40.0]), np.array([100.0, -41.0])
    states = np.array([[7.0, -1.0], [-10.0, 4.0]])
    np.testing.assert_array_equal(
        model.feature_predictor(state, p_left, p_right).predict(states), FeaturePredictor(model, state, p_left, p_right).predict(states)
    )


def test_bad_arguments_are_refused_with_the_value(model: ForwardModel) -> None:
    with pytest.raises(ValueError, match="n_candidates must be an integer >= 24, got 5"):
        FeaturePredictor(model, (0.0, 0.0), (0.0, 0.0), (-10.0, 0.0), n_candidates=5)
    fast = FeaturePredictor(model, (0.0, 0.0), (0.0, 0.0), (-10.0, 0.0))
    with pytest.raises(ValueError, match=r"states must be finite; 1 entries of \(1, 2\) are NaN or inf"):
        fast.predict([[1.0, float("nan")]])
    assert fast.predict(np.empty((0, 2))).shape == (0, 4)
