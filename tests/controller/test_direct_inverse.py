"""The direct inverse learner: one sample per saccade, regression of eq. 1, targets within the limits."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
from pinhole_head import PinholeMotionModel

from saccade_controller.baselines import pinhole_target
from saccade_controller.direct_inverse import DirectInverseLearner, inverse_samples
from saccade_core.head import HeadLimits
from saccade_model.samples import SaccadeRecord, SampleSet

FloatArray = npt.NDArray[np.float64]
LIMITS = HeadLimits(-90.0, 90.0, -47.0, 31.0, 0.0129)
FOCAL = 460.0


def _pinhole_saccades(n: int, seed: int, per_saccade: int = 60) -> SampleSet:
    """Exploratory saccades of an ideal pinhole head: random states, ``per_saccade`` random features each."""
    rng = np.random.default_rng(seed)
    model = PinholeMotionModel(FOCAL)
    records = []
    for _ in range(n):
        s0 = rng.uniform([-50.0, -25.0], [50.0, 10.0])
        s1 = np.clip(s0 + rng.uniform(-25.0, 25.0, 2), [-90.0, -47.0], [90.0, 31.0])
        p = rng.uniform([-300.0, -220.0], [300.0, 220.0], (per_saccade, 2))
        inputs = np.column_stack([np.tile(s0, (per_saccade, 1)), np.tile(s1, (per_saccade, 1)), p, p - [10.0, 0.0]])
        after = model.predict(inputs)
        inside = np.all(np.abs(after[:, [0, 2]]) < 320, axis=1) & np.all(np.abs(after[:, [1, 3]]) < 240, axis=1)
        records.append(SaccadeRecord(start=s0, end=s1, points=np.hstack([inputs[inside, 4:8], after[inside]])))
    return SampleSet(records)


def test_one_sample_per_saccade_the_best_centred_vector() -> None:
    points = np.array(
        [
            [10.0, 5.0, 0.0, 5.0, 30.0, 2.0, -20.0, 2.0],  # after: (30, 2) + (-20, 2) -> ||(10, 4)||
            [50.0, 5.0, 40.0, 5.0, 3.0, 1.0, -2.0, -2.0],  # after: ||(1, -1)||: the best-centred one
            [-9.0, 7.0, -19.0, 7.0, 90.0, 9.0, 80.0, 9.0],
        ]
    )
    records = [
        SaccadeRecord(start=(1.0, 2.0), end=(4.0, -1.0), points=points),
        SaccadeRecord(start=(4.0, -1.0), end=(0.0, 0.0), points=np.empty((0, 8))),  # nothing matched
        SaccadeRecord(start=(0.0, 0.0), end=(-3.0, 5.0), points=points[:1]),
    ]
    inputs, targets, residual = inverse_samples(SampleSet(records))
    np.testing.assert_array_equal(inputs, [[1.0, 2.0, 50.0, 5.0, 40.0, 5.0], [0.0, 0.0, 10.0, 5.0, 0.0, 5.0]])
    np.testing.assert_array_equal(targets, [[4.0, -1.0], [-3.0, 5.0]])
    np.testing.assert_allclose(residual, [np.sqrt(2.0), np.hypot(10.0, 4.0)])
    learner = DirectInverseLearner(LIMITS).fit(SampleSet(records * 2))
    assert learner.n_samples_ == 4  # one per saccade with vectors, whatever the number of vectors


@pytest.mark.parametrize("method", ["local_linear", "knn", "linear"])
def test_learns_an_inverse_map_from_one_sample_per_saccade(method: str) -> None:
    train = _pinhole_saccades(400, 0)
    learner = DirectInverseLearner(LIMITS, method=method).fit(train)  # type: ignore[arg-type]
    assert learner.n_samples_ == 400
    rng = np.random.default_rng(1)
    errors = []
    for _ in range(60):
        state = rng.uniform([-40.0, -20.0], [40.0, 5.0])
        p = rng.uniform([-200.0, -150.0], [200.0, 150.0])
        goal = learner.target(state, p, p - [10.0, 0.0])
        assert LIMITS.contains(*goal)
        errors.append(np.hypot(*(np.array(goal) - pinhole_target(state, p, p - [10.0, 0.0], FOCAL))))
    median = float(np.median(errors))
    assert median < 4.0, median  # degrees: a usable inverse map, if far less precise than the forward model
    if method == "local_linear":
        assert median < 2.0, median


def test_targets_are_clipped_to_the_limits() -> None:
    learner = DirectInverseLearner(LIMITS).fit(_pinhole_saccades(100, 2))
    goal = learner.target((88.0, 29.0), (-310.0, -230.0), (-318.0, -230.0))  # needs beyond pan 90, tilt 31
    assert LIMITS.contains(*goal)
    assert goal[0] == 90.0 and goal[1] == 31.0


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="method must be one of .* got 'gp'"):
        DirectInverseLearner(LIMITS, method="gp")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_neighbours must be an integer >= 1, got 0"):
        DirectInverseLearner(LIMITS, n_neighbours=0)
    with pytest.raises(ValueError, match="kernel_scale must be > 0, got -1"):
        DirectInverseLearner(LIMITS, kernel_scale=-1.0)
    with pytest.raises(TypeError, match="HeadLimits"):
        DirectInverseLearner(((-90, 90), (-47, 31)))  # type: ignore[arg-type]
    learner = DirectInverseLearner(LIMITS)
    with pytest.raises(ValueError, match="not fitted"):
        learner.target((0.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    with pytest.raises(ValueError, match="need at least 2 samples"):
        learner.fit(SampleSet([]))
    learner.fit(_pinhole_saccades(20, 3))
    with pytest.raises(ValueError, match=r"p_left must be a finite centred pixel \(x, y\) in px, got \(nan, 0.0\)"):
        learner.target((0.0, 0.0), (float("nan"), 0.0), (0.0, 0.0))
    with pytest.raises(TypeError, match="SampleSet"):
        inverse_samples([])  # type: ignore[arg-type]
