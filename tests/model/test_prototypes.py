"""K-means prototypes: the kd-tree Lloyd iterations equal scikit-learn's, fixed-point property, K limits."""

from __future__ import annotations

import numpy as np
import pytest
from motion_model import synthetic_samples

from saccade_model.prototypes import kmeans_prototypes


@pytest.fixture(scope="module")
def joint() -> np.ndarray:
    inputs, outputs, _, _ = synthetic_samples(30, per_saccade=80, random_state=5)
    return np.hstack([inputs, outputs])


def test_kdtree_lloyd_equals_sklearn(joint: np.ndarray) -> None:
    ours = kmeans_prototypes(joint, 400, random_state=3)
    ref = kmeans_prototypes(joint, 400, method="sklearn", random_state=3)
    np.testing.assert_array_equal(ours.init_indices, ref.init_indices)
    assert ours.converged and ref.converged
    np.testing.assert_array_equal(ours.labels, ref.labels)
    np.testing.assert_allclose(ours.prototypes, ref.prototypes, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ours.inertia, ref.inertia, rtol=1e-9)
    assert ours.n_iter == ref.n_iter


def test_result_is_a_lloyd_fixed_point(joint: np.ndarray) -> None:
    res = kmeans_prototypes(joint, 250, random_state=0)
    assert res.converged and res.n_empty == 0 and res.prototypes.shape == (250, 12)
    d2 = np.sum((joint[:, None, :] - res.prototypes[None]) ** 2, axis=2)
    np.testing.assert_array_equal(res.labels, np.argmin(d2, axis=1))  # nearest prototype
    for k in range(250):
        np.testing.assert_allclose(res.prototypes[k], joint[res.labels == k].mean(axis=0), atol=1e-9)
    np.testing.assert_allclose(res.inertia, d2[np.arange(len(joint)), res.labels].sum(), rtol=1e-9)
    start = np.sum((joint[:, None, :] - joint[res.init_indices][None]) ** 2, axis=2).min(axis=1).sum()
    assert res.inertia < start
    assert "converged" in res.message and res.counts.sum() == len(joint)


def test_k_limits(joint: np.ndarray) -> None:
    n = len(joint)
    with pytest.raises(ValueError, match=rf"K = {n + 1}, N = {n}"):
        kmeans_prototypes(joint, n + 1)
    for k in (0, n):
        res = kmeans_prototypes(joint, k)
        np.testing.assert_array_equal(res.prototypes, joint)
        np.testing.assert_array_equal(res.labels, np.arange(n))
        assert res.n_iter == 0 and res.converged
    with pytest.raises(ValueError, match=r"shape \(5,\)"):
        kmeans_prototypes(np.zeros(5), 1)
    with pytest.raises(ValueError, match="NaN"):
        kmeans_prototypes(np.full((4, 2), np.nan), 1)
    with pytest.raises(ValueError, match="method"):
        kmeans_prototypes(joint, 3, method="elkan")  # type: ignore[arg-type]


def test_duplicates_start_from_distinct_rows_and_random_state_is_honoured() -> None:
    rng = np.random.default_rng(1)
    base = rng.normal(size=(40, 3))
    data = np.vstack([base, base, base])  # every row three times
    res = kmeans_prototypes(data, 40, random_state=9)
    assert len(np.unique(data[res.init_indices], axis=0)) == 40
    assert res.n_empty == 0
    again = kmeans_prototypes(data, 40, random_state=9)
    np.testing.assert_array_equal(res.prototypes, again.prototypes)
    other = kmeans_prototypes(rng.normal(size=(300, 3)), 20, random_state=np.random.default_rng(4))
    assert other.prototypes.shape == (20, 3)


def test_max_iter_reports_non_convergence(joint: np.ndarray) -> None:
    res = kmeans_prototypes(joint, 50, max_iter=1, random_state=0)
    assert not res.converged and res.n_iter == 1 and "did not converge" in res.message
    # tol large enough stops at once, still reporting convergence
    loose = kmeans_prototypes(joint, 50, tol=1e6, random_state=0)
    assert loose.converged and loose.n_iter == 1
