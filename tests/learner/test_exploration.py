"""Exploration planner (eqs. 4-5): limits, coverage against a random walk, determinism, validation."""

from __future__ import annotations

import numpy as np
import pytest

from saccade_core.head import HeadLimits
from saccade_learner.exploration import ExplorationPlanner, kernel_density
from saccade_model.gain import estimate_gain

LIMITS = HeadLimits(pan_min=-90.0, pan_max=90.0, tilt_min=-47.0, tilt_max=31.0, resolution=0.0129)


def _random_walk(start: np.ndarray, n: int, box_side: float, seed: int) -> np.ndarray:
    """Same cropped box, uniformly random choice (no density): the baseline the planner must beat."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([LIMITS.pan_min, LIMITS.tilt_min]), np.array([LIMITS.pan_max, LIMITS.tilt_max])
    states = [np.asarray(start, float)]
    for _ in range(n):
        c = states[-1]
        states.append(rng.uniform(np.maximum(c - box_side / 2, lo), np.minimum(c + box_side / 2, hi)))
    return np.array(states)


def _occupancy(states: np.ndarray, cell: float) -> tuple[float, float]:
    """Fraction of grid cells visited, and the coefficient of variation of the per-cell counts."""
    nx, ny = int(np.ceil(180 / cell)), int(np.ceil(78 / cell))
    ix = np.clip(((states[:, 0] - LIMITS.pan_min) / cell).astype(int), 0, nx - 1)
    iy = np.clip(((states[:, 1] - LIMITS.tilt_min) / cell).astype(int), 0, ny - 1)
    counts = np.bincount(ix * ny + iy, minlength=nx * ny)
    return float(np.mean(counts > 0)), float(counts.std() / counts.mean())


def test_stays_within_limits_and_box() -> None:
    planner = ExplorationPlanner(LIMITS, box_side=50.0, random_state=0)
    states = planner.trajectory((85.0, -45.0), 400)
    assert np.all(states[:, 0] >= LIMITS.pan_min) and np.all(states[:, 0] <= LIMITS.pan_max)
    assert np.all(states[:, 1] >= LIMITS.tilt_min) and np.all(states[:, 1] <= LIMITS.tilt_max)
    assert np.all(np.abs(np.diff(states, axis=0)) <= 25.0 + 1e-12)
    low, high = planner.search_box((85.0, 30.0))
    np.testing.assert_allclose(low, [60.0, 5.0])
    np.testing.assert_allclose(high, [90.0, 31.0])


def test_covers_more_uniformly_than_a_random_walk() -> None:
    n = 300
    planned = [_occupancy(ExplorationPlanner(LIMITS, box_side=50.0, random_state=s).trajectory((0, 0), n), 10.0) for s in range(3)]
    walked = [_occupancy(_random_walk(np.zeros(2), n, 50.0, s), 10.0) for s in range(3)]
    plan_cover, plan_cv = np.mean(planned, axis=0)
    walk_cover, walk_cv = np.mean(walked, axis=0)
    assert plan_cover > walk_cover + 0.05
    assert plan_cv < 0.8 * walk_cv
    assert plan_cover > 0.9  # 300 saccades fill nearly all 10-degree cells, as in the paper's Fig. 3


def test_picks_the_least_dense_candidate() -> None:
    planner = ExplorationPlanner(LIMITS, n_candidates=200, box_side=50.0, random_state=1)
    visited = np.random.default_rng(2).normal([-10, 0], 3, (500, 2))  # a crowd left of the current state
    candidates_rng = np.random.default_rng(1)
    pan, tilt = planner.next_state((0.0, 0.0), visited)
    # The same candidates, evaluated independently.
    cands = candidates_rng.uniform([-25, -25], [25, 25], (200, 2))
    dens = np.array([np.exp(-0.5 * np.sum((visited - c) ** 2, 1)).sum() for c in cands])
    np.testing.assert_allclose((pan, tilt), cands[np.argmin(dens)])
    np.testing.assert_allclose(kernel_density(cands, visited), dens, rtol=1e-9, atol=1e-300)
    assert pan > -5.0  # away from the crowd


def test_deterministic_for_a_random_state() -> None:
    a = ExplorationPlanner(LIMITS, random_state=42).trajectory((10, 5), 50)
    b = ExplorationPlanner(LIMITS, random_state=np.random.default_rng(42)).trajectory((10, 5), 50)
    c = ExplorationPlanner(LIMITS, random_state=43).trajectory((10, 5), 50)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_the_automatic_box_is_the_field_of_view_learned_from_the_motion_vectors() -> None:
    """Until motion is seen the box is small (5 deg); then its half-sides are the half field of view per axis,
    (w/2, h/2) over the image motion per degree: for any lens, not only the default rig's."""
    rng = np.random.default_rng(0)
    for focal, size in ((460.0, (640, 480)), (900.0, (640, 480)), (520.0, (752, 480))):
        planner = ExplorationPlanner(LIMITS, random_state=1)
        np.testing.assert_allclose(planner.half_box, [2.5, 2.5])
        start = rng.uniform(-20, 20, (200, 2))
        shift = rng.uniform(-4, 4, (200, 2))
        pixels = rng.uniform(-100, 100, (200, 2))
        ppd = focal * np.pi / 180.0  # a pinhole near the centre: focal px per radian
        inputs = np.hstack([start, start + shift, pixels, pixels - [10.0, 0.0]])
        outputs = np.hstack([pixels + ppd * shift * [1, 1], pixels - [10.0, 0.0] + ppd * shift])
        planner.observe(inputs, outputs, size)
        np.testing.assert_allclose(planner.pixels_per_degree_, ppd, rtol=1e-9)
        np.testing.assert_allclose(planner.half_box, 0.5 * np.asarray(size) / ppd, rtol=1e-9)
        low, high = planner.search_box((0.0, 0.0))
        np.testing.assert_allclose(high - low, np.minimum(np.asarray(size) / ppd, [180.0, 78.0]), rtol=1e-9)
    planner.observe(np.zeros((0, 8)), np.zeros((0, 4)), size)  # nothing new: the box stays
    np.testing.assert_allclose(planner.half_box, 0.5 * np.asarray(size) / ppd, rtol=1e-9)


def test_the_gain_is_the_median_of_the_last_200_saccades_pooled() -> None:
    """The planner keeps only two norms per motion vector; its gain equals the medians over the pooled rows of the
    last 200 saccades (at most 500 rows each), bit for bit, also once older saccades drop out."""
    rng = np.random.default_rng(4)
    planner = ExplorationPlanner(LIMITS, random_state=1)
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    for n in range(230):
        rows = int(rng.integers(1, 700))
        inputs, outputs = rng.normal(0.0, 40.0, (rows, 8)), rng.normal(0.0, 40.0, (rows, 4))
        planner.observe(inputs, outputs, (640, 480))
        seen = [*seen, (inputs[:500], outputs[:500])][-200:]
        if n % 23 == 0 or n == 229:
            pooled = estimate_gain(np.vstack([x for x, _ in seen]), np.vstack([y for _, y in seen]))
            assert planner.pixels_per_degree_ == pooled


def test_validation() -> None:
    planner = ExplorationPlanner(LIMITS)
    with pytest.raises(ValueError, match="outside the head limits"):
        planner.next_state((95.0, 0.0), np.zeros((0, 2)))
    with pytest.raises(ValueError, match=r"shape \(n, 2\).*\(3, 3\)"):
        planner.next_state((0.0, 0.0), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="n_candidates"):
        ExplorationPlanner(LIMITS, n_candidates=0)
    with pytest.raises(ValueError, match="box_side must be 'auto' or a positive number"):
        ExplorationPlanner(LIMITS, box_side=-1.0)
    with pytest.raises(ValueError, match="image_size"):
        planner.observe(np.zeros((1, 8)), np.zeros((1, 4)), (0, 480))
    assert LIMITS.contains(*planner.next_state((0.0, 0.0), np.zeros((0, 2))))
