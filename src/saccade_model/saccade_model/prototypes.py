"""Prototype selection by batch K-means in the joint input-output space (paper sec. 4.1).

K-means is started from ``K`` samples picked at random (distinct rows where the data allow), so no
cluster starts empty; otherwise it is standard batch (Lloyd) K-means: assign every sample to its
nearest centre, move every centre to the mean of its samples, until the assignment no longer
changes (or the total squared centre shift falls to ``tol`` times the mean feature variance, or
``max_iter``). Two implementations of the same iterations:

* ``method="kdtree"`` (default): the assignment step is an exact nearest-centre query in a
  :class:`scipy.spatial.cKDTree` built over the centres, the update is ``np.bincount``. With
  ``K = 16 000`` centres most clusters hold one or two samples and this is ~20x faster than dense
  distance matrices (see ``bench/bench_learner.py``).
* ``method="sklearn"``: :class:`sklearn.cluster.KMeans` (``algorithm="lloyd"``, ``n_init=1``) started
  from the same samples; kept as the reference of the maths.

A centre whose cluster becomes empty during the iterations (only possible with duplicate samples,
or rarely later on) keeps its previous position with ``method="kdtree"`` (scikit-learn relocates it);
the result reports how many clusters ended empty.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from saccade_core.validation import finite_array, integer, non_negative_number

__all__ = ["PrototypeResult", "kmeans_prototypes", "replace_nearest"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class PrototypeResult:
    """Outcome of :func:`kmeans_prototypes`."""

    prototypes: FloatArray  # (K, n_features) cluster centres, in the samples' units
    labels: npt.NDArray[np.int64]  # (N,) index of each sample's prototype
    counts: npt.NDArray[np.int64]  # (K,) samples per prototype
    init_indices: npt.NDArray[np.int64]  # (K,) samples the centres started from
    n_iter: int  # centre updates performed
    inertia: float  # sum of squared distances of the samples to their prototypes
    converged: bool
    n_empty: int  # prototypes with no sample at the end
    message: str

    @property
    def n_prototypes(self) -> int:
        """Number of prototypes ``K``."""
        return int(self.prototypes.shape[0])


def _initial_indices(samples: FloatArray, k: int, rng: np.random.Generator) -> npt.NDArray[np.int64]:
    """``k`` random sample indices, all of distinct rows when there are at least ``k`` distinct rows."""
    _, first = np.unique(samples, axis=0, return_index=True)
    if first.size >= k:
        return np.sort(rng.choice(first, size=k, replace=False)).astype(np.int64)
    rest = np.setdiff1d(np.arange(samples.shape[0]), first)
    return np.sort(np.concatenate([first, rng.choice(rest, size=k - first.size, replace=False)])).astype(np.int64)


def _lloyd_kdtree(
    samples: FloatArray, centres: FloatArray, max_iter: int, shift_tol: float, workers: int
) -> tuple[FloatArray, npt.NDArray[np.int64], FloatArray, int, bool]:
    """Lloyd iterations with a kd-tree assignment step; returns centres, labels, distances, n_iter, converged.

    Iterations are counted as scikit-learn counts them, so that both methods report the same ``n_iter``.
    """
    k, n_features = centres.shape
    distances, labels = cKDTree(centres).query(samples, k=1, workers=workers)
    for n_iter in range(1, max_iter + 1):
        counts = np.bincount(labels, minlength=k)
        filled = counts > 0
        sums = np.column_stack([np.bincount(labels, weights=samples[:, f], minlength=k) for f in range(n_features)])
        updated = centres.copy()
        updated[filled] = sums[filled] / counts[filled, None]
        shift = float(np.sum((updated - centres) ** 2))
        centres = updated
        distances, new_labels = cKDTree(centres).query(samples, k=1, workers=workers)
        if np.array_equal(new_labels, labels):
            # scikit-learn's count: the assignment that confirms the fixed point is an iteration too
            return centres, new_labels.astype(np.int64), distances, min(n_iter + 1, max_iter), True
        if shift <= shift_tol:
            return centres, new_labels.astype(np.int64), distances, n_iter, True
        labels = new_labels
    return centres, labels.astype(np.int64), distances, max_iter, False


def _lloyd_sklearn(
    samples: FloatArray, centres: FloatArray, max_iter: int, tol: float, rng: np.random.Generator
) -> tuple[FloatArray, npt.NDArray[np.int64], FloatArray, int, bool]:
    from sklearn.cluster import KMeans  # imported here: heavy, and only this method needs it  # noqa: PLC0415

    km = KMeans(
        n_clusters=centres.shape[0],
        init=centres,
        n_init=1,
        algorithm="lloyd",
        max_iter=max_iter,
        tol=tol,
        random_state=int(rng.integers(2**31 - 1)),
    ).fit(samples)
    labels = km.labels_.astype(np.int64)
    proto = np.asarray(km.cluster_centers_, dtype=np.float64)
    distances = np.sqrt(np.sum((samples - proto[labels]) ** 2, axis=1))
    return proto, labels, distances, int(km.n_iter_), int(km.n_iter_) < max_iter


def kmeans_prototypes(
    samples: npt.ArrayLike,
    n_prototypes: int,
    *,
    max_iter: int = 300,
    tol: float = 0.0,
    method: Literal["kdtree", "sklearn"] = "kdtree",
    workers: int = -1,
    random_state: int | np.random.Generator | None = None,
) -> PrototypeResult:
    """Batch K-means prototypes of ``samples (N, n_features)`` started from ``n_prototypes`` random samples.

    ``n_prototypes`` equal to 0 or to ``N`` keeps every sample as a prototype (no clustering).
    ``tol`` is relative, as in scikit-learn: iterations also stop once the total squared centre
    shift is at most ``tol * mean(var(samples, axis=0))``; ``tol=0`` runs to a fixed assignment.
    ``workers`` is passed to the kd-tree queries (-1: all cores).
    """
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] == 0:
        raise ValueError(f"samples must be a non-empty 2-D array (N, n_features), got shape {x.shape}")
    finite_array("samples", x)
    n = x.shape[0]
    integer(f"n_prototypes (at most the {n} samples)", n_prototypes, 0, n)
    integer("max_iter", max_iter, minimum=1)
    non_negative_number("tol", tol)

    if method not in ("kdtree", "sklearn"):
        raise ValueError(f"method must be 'kdtree' or 'sklearn', got {method!r}")
    k = int(n_prototypes)
    if k in (0, n):
        every = np.arange(n, dtype=np.int64)
        return PrototypeResult(
            prototypes=x.copy(),
            labels=every,
            counts=np.ones(n, np.int64),
            init_indices=every,
            n_iter=0,
            inertia=0.0,
            converged=True,
            n_empty=0,
            message=f"K = {k} with N = {n}: every sample is a prototype",
        )
    rng = np.random.default_rng(random_state)
    init = _initial_indices(x, k, rng)
    if method == "kdtree":
        shift_tol = float(tol * np.mean(np.var(x, axis=0)))
        centres, labels, distances, n_iter, converged = _lloyd_kdtree(x, x[init].copy(), int(max_iter), shift_tol, workers)
    else:
        centres, labels, distances, n_iter, converged = _lloyd_sklearn(x, x[init].copy(), int(max_iter), float(tol), rng)
    counts = np.bincount(labels, minlength=k).astype(np.int64)
    n_empty = int(np.sum(counts == 0))
    state = f"converged after {n_iter} iterations" if converged else f"did not converge in {n_iter} iterations"
    empties = f"; {n_empty} prototypes have no sample" if n_empty else ""
    return PrototypeResult(
        prototypes=centres,
        labels=labels,
        counts=counts,
        init_indices=init,
        n_iter=n_iter,
        inertia=float(np.sum(distances**2)),
        converged=converged,
        n_empty=n_empty,
        message=f"K-means ({method}) with K = {k}, N = {n}: {state}{empties}",
    )


_REPLACE_BLOCK = 256  # observations placed per kd-tree over the memory


def replace_nearest(memory: FloatArray, rows: FloatArray) -> npt.NDArray[np.int64]:
    """Write each of ``rows`` over its nearest row of ``memory`` (in place), in order; returns the rows written.

    The life-long update of a fixed-size prototype memory (paper sec. 7): a row may land on one
    written earlier in the same call when that is the nearest.
    """
    slots = np.empty(rows.shape[0], dtype=np.int64)
    for start in range(0, rows.shape[0], _REPLACE_BLOCK):
        slots[start : start + _REPLACE_BLOCK] = _replace_block(memory, rows[start : start + _REPLACE_BLOCK])
    return slots


def _replace_block(memory: FloatArray, block: FloatArray) -> npt.NDArray[np.int64]:
    k = min(block.shape[0] + 1, memory.shape[0])  # at most len(block) slots change: one candidate survives
    dist, idx = cKDTree(memory).query(block, k=k)
    dist, idx = dist.reshape(block.shape[0], k), idx.reshape(block.shape[0], k)
    written: list[int] = []  # slots overwritten within this block, in order
    slots = np.empty(block.shape[0], dtype=np.int64)
    for i, row in enumerate(block):
        fresh = ~np.isin(idx[i], written)
        best, best_d = (int(idx[i][fresh][0]), float(dist[i][fresh][0])) if fresh.any() else (-1, np.inf)
        if written:
            d_new = np.sqrt(np.sum((memory[written] - row) ** 2, axis=1))
            j = int(np.argmin(d_new))
            if d_new[j] < best_d:
                best = written[j]
        memory[best] = row
        if best not in written:
            written.append(best)
        slots[i] = best
    return slots
