"""The forward model for one feature, compiled: what a centring search evaluates, without per-call overhead.

A centring search asks the forward model (eq. 3) the same question a few hundred times with one
thing changing: the candidate state ``s(t+1)``; the start state and the feature's two pixels stay
fixed. :class:`FeaturePredictor` does once what depends only on those, and evaluates each batch of
candidate states in one compiled call (``numba``):

* **Neighbours, exactly.** In the prototypes' metric the candidate state moves two coordinates
  (``free``); the other six are fixed, so each prototype's squared distance over them, ``base``, is
  computed once per feature. A query's squared distance to prototype ``k`` is then
  ``base[k] + |q - f_k|²`` with ``q``, ``f_k`` the two free coordinates. The prototypes with the
  smallest ``base`` (``n_candidates``: a quarter of them, at least ``64 D``) go into a k-d tree over
  ``(f_k, sqrt(base[k]))``, searched branch and bound from the previous query's ``D``-th distance;
  the prototypes left out are grouped in tiers of ``base`` and scanned only while a tier's smallest
  ``base`` could still beat the ``D``-th best. The ``D`` nearest are exact (the same set as the
  model's k-d tree, ties aside).
* **Local model.** The kernel weights (eqs. 7-8) and the chosen local model (eqs. 6-10), with the
  formulas of ``ForwardModel._predict_chunk``.
* **Geometry.** The head geometry's prediction at each state (:func:`geometry_kernel.geometry_add`: the
  pan and tilt rotations, the feature's triangulated depth, projection through both lenses).

The predictions equal ``ForwardModel.predict`` to floating-point round-off (tested); a state costs
a few microseconds.

Units: states degrees, pixels centred (the core's conventions).
"""

from __future__ import annotations

import hashlib
import math
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from numba import njit

from saccade_core.validation import finite_array, integer
from saccade_model import geometry_kernel
from saccade_model.geometry_kernel import N_GEOMETRY, geometry_add

if TYPE_CHECKING:
    from saccade_model.forward_model import ForwardModel

__all__ = ["SOURCES_DIGEST", "FeaturePredictor", "Kernel", "predict_into"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
_LOCAL_MODELS = {"average": 0, "affine": 1, "linear": 2}

# the packed per-feature settings (``FeaturePredictor._settings``)
_Z0, _DZ = 0, 8  # z0 (8,), dz (2, 8) row-major
_KERNEL_SCALE, _RIDGE, _D, _MODEL, _FREE0, _FREE1 = 24, 25, 26, 27, 28, 29
_N_SETTINGS = 30


@njit(cache=True)
def _push(d2: float, k: int, heap: FloatArray, index: IntArray, size: int) -> int:  # pragma: no cover - compiled
    """Adds ``(d2, k)`` to the max-heap ``heap[:size]``/``index`` of capacity ``len(heap)``, replacing the top
    when full (the caller checks ``d2`` beats it); returns the new size."""
    if size < heap.shape[0]:
        pos = size
        size += 1
        while pos > 0:  # sift up
            parent = (pos - 1) // 2
            if heap[parent] >= d2:
                break
            heap[pos], index[pos] = heap[parent], index[parent]
            pos = parent
        heap[pos], index[pos] = d2, k
        return size
    pos = 0  # replace the top, sift down
    while True:
        child = 2 * pos + 1
        if child >= size:
            break
        if child + 1 < size and heap[child + 1] > heap[child]:
            child += 1
        if heap[child] <= d2:
            break
        heap[pos], index[pos] = heap[child], index[child]
        pos = child
    heap[pos], index[pos] = d2, k
    return size


_LEAF = 16  # candidates per leaf of the per-feature tree


@njit(cache=True)
def _select(perm: IntArray, start: int, end: int, kth: int, points: FloatArray, axis: int) -> None:  # pragma: no cover
    """Reorders ``perm[start:end]`` so that ``perm[kth]`` is the point of that rank along ``axis``, those before it
    no larger, those after no smaller (quickselect, median-of-three pivots; linear time)."""
    lo, hi = start, end - 1
    while hi > lo:
        m = (lo + hi) // 2  # median of three to the middle
        a, b, c = points[perm[lo], axis], points[perm[m], axis], points[perm[hi], axis]
        if (a <= b <= c) or (c <= b <= a):
            pivot_at = m
        elif (b <= a <= c) or (c <= a <= b):
            pivot_at = lo
        else:
            pivot_at = hi
        pivot = points[perm[pivot_at], axis]
        i, j = lo, hi
        while i <= j:  # Hoare partition around the pivot's value
            while points[perm[i], axis] < pivot:
                i += 1
            while points[perm[j], axis] > pivot:
                j -= 1
            if i <= j:
                perm[i], perm[j] = perm[j], perm[i]
                i += 1
                j -= 1
        if kth <= j:
            hi = j
        elif kth >= i:
            lo = i
        else:
            return


@njit(cache=True)
def _build_tree(points: FloatArray) -> tuple[IntArray, FloatArray, IntArray]:  # pragma: no cover - compiled
    """A k-d tree over ``points (n, 3)``: ``perm`` (the points in leaf order), node boxes ``(m, 6)`` = (lo, hi)
    and node links ``(m, 4)`` = (start, end, left, right; -1 for a leaf). Children come after their parent."""
    n = points.shape[0]
    perm = np.arange(n)
    m_max = 2 * (n // _LEAF + 1) + 1
    boxes = np.empty((2 * m_max, 6))
    links = np.full((2 * m_max, 4), -1, dtype=np.int64)
    stack = np.empty((64, 3), dtype=np.int64)  # (start, end, node)
    links[0, 0], links[0, 1] = 0, n
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, n, 0
    top, count = 1, 1
    while top > 0:
        top -= 1
        start, end, node = stack[top, 0], stack[top, 1], stack[top, 2]
        for a in range(3):
            lo, hi = np.inf, -np.inf
            for j in range(start, end):
                v = points[perm[j], a]
                lo, hi = min(lo, v), max(hi, v)
            boxes[node, a], boxes[node, 3 + a] = lo, hi
        if end - start <= _LEAF:
            continue
        axis = 0
        for a in range(1, 3):
            if boxes[node, 3 + a] - boxes[node, a] > boxes[node, 3 + axis] - boxes[node, axis]:
                axis = a
        mid = (start + end) // 2
        _select(perm, start, end, mid, points, axis)
        for child, (lo_, hi_) in enumerate(((start, mid), (mid, end))):
            links[count, 0], links[count, 1] = lo_, hi_
            links[node, 2 + child] = count
            stack[top, 0], stack[top, 1], stack[top, 2] = lo_, hi_, count
            top += 1
            count += 1
    return perm, boxes[:count].copy(), links[:count].copy()


@njit(cache=True)
def _gap(boxes: FloatArray, node: int, x: float, y: float) -> float:  # pragma: no cover - compiled
    """Lower bound of the squared distance from the query ``(x, y)`` to the node's prototypes: the squared
    distance to its box in the free coordinates plus its smallest base."""
    dx = max(boxes[node, 0] - x, 0.0, x - boxes[node, 3])
    dy = max(boxes[node, 1] - y, 0.0, y - boxes[node, 4])
    return float(dx * dx + dy * dy + boxes[node, 2])


@njit(cache=True)
def _search_tree(
    x: float,
    y: float,
    cand: FloatArray,
    boxes: FloatArray,
    links: IntArray,
    cand_index: IntArray,
    bound: float,
    heap: FloatArray,
    index: IntArray,
    stack: IntArray,
    gaps: FloatArray,
) -> int:  # pragma: no cover - compiled
    """Branch and bound over the candidates' tree: the candidates ``cand (n, 3) = (fx, fy, base)`` (leaf order)
    within ``bound`` (squared) and among the ``len(heap)`` nearest go into the max-heap; returns its size."""
    d = heap.shape[0]
    size = 0  # stack, gaps: scratch (128,), each stacked node and its lower bound, computed when its parent was opened
    stack[0], gaps[0] = 0, _gap(boxes, 0, x, y)
    depth = 1
    while depth > 0:
        depth -= 1
        node, g = stack[depth], gaps[depth]
        limit = heap[0] if size == d else bound
        if g > limit or (size == d and g >= limit):
            continue
        left, right = links[node, 2], links[node, 3]
        if left >= 0:  # the nearer child last on the stack: visited first
            g_left, g_right = _gap(boxes, left, x, y), _gap(boxes, right, x, y)
            if g_left <= g_right:
                stack[depth], gaps[depth], stack[depth + 1], gaps[depth + 1] = right, g_right, left, g_left
            else:
                stack[depth], gaps[depth], stack[depth + 1], gaps[depth + 1] = left, g_left, right, g_right
            depth += 2
            continue
        for j in range(links[node, 0], links[node, 1]):
            ex, ey = x - cand[j, 0], y - cand[j, 1]
            d2 = cand[j, 2] + ex * ex + ey * ey  # as the full scan computes it
            if d2 <= bound and (size < d or d2 < heap[0]):
                size = _push(d2, cand_index[j], heap, index, size)
    return size


@njit(cache=True)
def _sort_heap(best: FloatArray, index: IntArray) -> None:  # pragma: no cover - compiled
    """The max-heap, sorted ascending: reversed first (a heap's deeper levels hold its smaller values, so the
    reversed heap is nearly ascending), then insertion sort (it is small)."""
    d = best.shape[0]
    for t in range(d // 2):
        best[t], best[d - 1 - t] = best[d - 1 - t], best[t]
        index[t], index[d - 1 - t] = index[d - 1 - t], index[t]
    for t in range(1, d):
        b, k = best[t], index[t]
        pos = t
        while pos > 0 and best[pos - 1] > b:
            best[pos], index[pos] = best[pos - 1], index[pos - 1]
            pos -= 1
        best[pos], index[pos] = b, k


_Index = tuple[FloatArray, FloatArray, IntArray, IntArray, FloatArray, IntArray, IntArray, FloatArray]


@njit(cache=True)
def _nearest(
    x: float,
    y: float,
    index_: _Index,
    base: FloatArray,
    free_xy: FloatArray,
    seed: IntArray,
    best: FloatArray,
    index: IntArray,
    stack: IntArray,
    gaps: FloatArray,
) -> None:  # pragma: no cover - compiled
    """The ``len(best)`` prototypes nearest to the query ``(x, y)`` (free coordinates), exactly, into ``best``
    (squared distances, ascending) and ``index``.

    ``seed``: the neighbours of a nearby query (-1: none); their largest distance to this query bounds
    the search (at least ``d`` prototypes lie within it). The candidates' tree answers when its
    ``d``-th best lies within the smallest base left out; otherwise the prototypes left out are
    scanned in tiers of increasing base until the next tier's base cannot beat the ``d``-th best.
    """
    d = best.shape[0]
    bound = np.inf
    if seed[0] >= 0:
        bound = 0.0
        for t in range(d):
            k = seed[t]
            ex, ey = x - free_xy[k, 0], y - free_xy[k, 1]
            bound = max(bound, base[k] + ex * ex + ey * ey)
    cand, boxes, links, cand_index, rest, rest_index, tier_start, tier_lo = index_
    size = _search_tree(x, y, cand, boxes, links, cand_index, bound, best, index, stack, gaps)
    for tier in range(tier_lo.shape[0]):  # the prototypes left out, when they could still beat the d-th best
        top = best[0] if size == d else bound
        if tier_lo[tier] > top or (size == d and tier_lo[tier] >= top):
            break
        for j in range(tier_start[tier], tier_start[tier + 1]):
            b = rest[j, 0]
            top = best[0] if size == d else bound
            if b > top or (size == d and b >= top):
                continue
            ex, ey = x - rest[j, 1], y - rest[j, 2]
            d2 = b + ex * ex + ey * ey
            if d2 <= bound and (size < d or d2 < best[0]):
                size = _push(d2, rest_index[j], best, index, size)
    _sort_heap(best, index)


@njit(cache=True)
def _weighted_least_squares(
    x: FloatArray, w: FloatArray, outputs: FloatArray, idx: IntArray, u_offset: FloatArray, ridge: float, gram: FloatArray, rhs: FloatArray
) -> FloatArray:  # pragma: no cover - compiled
    """``C`` of the weighted ridge regression ``outputs[idx] - u_offset ~ x C`` (weights ``w``): the normal equations
    accumulated into the zeroed ``gram (p, p)`` and ``rhs (p, 4)``, then solved."""
    d, n_in = x.shape
    for t in range(d):
        for i in range(n_in):
            wxi = w[t] * x[t, i]
            for j in range(i, n_in):
                gram[i, j] += wxi * x[t, j]
            for c in range(4):
                rhs[i, c] += wxi * (outputs[idx[t], c] - u_offset[c])
    for i in range(n_in):
        gram[i, i] += ridge
        for j in range(i):
            gram[i, j] = gram[j, i]
    return _solve(gram, rhs)


@njit(cache=True)
def _solve(gram: FloatArray, rhs: FloatArray) -> FloatArray:  # pragma: no cover - compiled
    """``gram^-1 rhs`` for the symmetric positive-definite ``gram (p, p)`` (normal equations with a ridge):
    Cholesky in place, with ``numpy.linalg.solve`` when a pivot is not positive (a ridge of 0)."""
    p = gram.shape[0]
    low = np.zeros((p, p))
    for j in range(p):
        acc = gram[j, j]
        for k in range(j):
            acc -= low[j, k] * low[j, k]
        if not acc > 0.0:
            return np.asarray(np.linalg.solve(gram, rhs), dtype=np.float64)
        low[j, j] = math.sqrt(acc)
        for i in range(j + 1, p):
            acc = gram[i, j]
            for k in range(j):
                acc -= low[i, k] * low[j, k]
            low[i, j] = acc / low[j, j]
    x = rhs.copy()
    for c in range(rhs.shape[1]):
        for i in range(p):  # forward: L y = b
            acc = x[i, c]
            for k in range(i):
                acc -= low[i, k] * x[k, c]
            x[i, c] = acc / low[i, i]
        for i in range(p - 1, -1, -1):  # back: L^T x = y
            acc = x[i, c]
            for k in range(i + 1, p):
                acc -= low[k, i] * x[k, c]
            x[i, c] = acc / low[i, i]
    return x


@njit(cache=True)  # one compiled loop over the neighbours per local model: its length is the three models' maths side by side
def _local_model(
    z: FloatArray, d2s: FloatArray, idx: IntArray, prototypes: FloatArray, outputs: FloatArray, kernel_scale: float, model: int, ridge: float, out: FloatArray
) -> None:  # pragma: no cover - compiled
    """ForwardModel._predict_chunk for one query ``z`` (scaled metric coordinates) with its ``d`` neighbours
    (ascending squared distances, rows of ``prototypes``/``outputs``) into ``out (4,)``; ``model``: 0 average,
    1 affine, 2 linear."""
    d = idx.shape[0]
    n_in = prototypes.shape[1]
    half = max(1, d // 2)
    sigma = 0.0
    for t in range(half):
        sigma += math.sqrt(d2s[t])
    sigma = kernel_scale * (sigma / half)
    sigma2 = sigma * sigma
    if model == 0:  # the weighted average, accumulated with the weights (eq. 7, relative to the nearest)
        total, a0, a1, a2, a3 = 0.0, 0.0, 0.0, 0.0, 0.0
        for t in range(d):
            relative = d2s[t] - d2s[0]
            if sigma2 > 0:
                wt = math.exp(relative * (-0.5 / sigma2))
            else:
                wt = 1.0 if relative == 0 else 0.0
            k = idx[t]
            total += wt
            a0 += wt * outputs[k, 0]
            a1 += wt * outputs[k, 1]
            a2 += wt * outputs[k, 2]
            a3 += wt * outputs[k, 3]
        out[0], out[1], out[2], out[3] = a0 / total, a1 / total, a2 / total, a3 / total
        return
    w = np.empty(d)
    total = 0.0
    for t in range(d):
        relative = d2s[t] - d2s[0]
        if sigma2 > 0:
            w[t] = math.exp(relative * (-0.5 / sigma2))
        else:
            w[t] = 1.0 if relative == 0 else 0.0
        total += w[t]
    for t in range(d):
        w[t] /= total
    x = np.empty((d, n_in))
    for t in range(d):
        for j in range(n_in):
            x[t, j] = prototypes[idx[t], j]
    gram = np.zeros((n_in, n_in))
    rhs = np.zeros((n_in, 4))
    if model == 1:  # affine, centred on the weighted means: u_mean - x_mean C
        scale = sigma if sigma > 0 else 1.0
        x_mean = np.zeros(n_in)
        u_mean = np.zeros(4)
        for t in range(d):
            for j in range(n_in):
                x[t, j] = (x[t, j] - z[j]) / scale
                x_mean[j] += w[t] * x[t, j]
            for c in range(4):
                u_mean[c] += w[t] * outputs[idx[t], c]
        for t in range(d):
            for i in range(n_in):
                x[t, i] -= x_mean[i]
        coef = _weighted_least_squares(x, w, outputs, idx, u_mean, ridge, gram, rhs)
        for c in range(4):
            acc = u_mean[c]
            for j in range(n_in):
                acc -= x_mean[j] * coef[j, c]
            out[c] = acc
        return
    spread2 = 0.0  # linear: rows a_d / s, s the weighted RMS norm of the a_d; the paper's u = C a
    for t in range(d):
        for j in range(n_in):
            spread2 += w[t] * x[t, j] * x[t, j]
    spread = math.sqrt(spread2) if spread2 > 0 else 1.0
    for t in range(d):
        for i in range(n_in):
            x[t, i] /= spread
    coef = _weighted_least_squares(x, w, outputs, idx, np.zeros(4), ridge, gram, rhs)
    for c in range(4):
        acc = 0.0
        for j in range(n_in):
            acc += (z[j] / spread) * coef[j, c]
        out[c] = acc


Kernel = tuple[FloatArray, _Index, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, IntArray]
"""A feature's compiled forward model (:attr:`FeaturePredictor.kernel`), for :func:`predict_into`."""


def _compiled_predict(geometry_digest: str) -> Callable[..., None]:
    """``_predict``, compiled with the head geometry kernel's code in its cache key: numba's cache checks a cached
    function's own file only, and this compiles :func:`geometry_kernel.geometry_add` into itself (the digest is a
    closure variable: part of numba's cache key)."""

    @njit(cache=True)
    def _predict(
        states: FloatArray,
        settings: FloatArray,
        index_: _Index,
        base: FloatArray,
        free_xy: FloatArray,
        prototypes: FloatArray,
        outputs: FloatArray,
        geometry: FloatArray,
        seed: IntArray,
        out: FloatArray,
    ) -> None:  # pragma: no cover - compiled
        """The forward model of one feature at ``states (M, 2)`` into ``out (M, 4)``; ``seed (d,)``: the neighbours of
        the last query (-1: none), updated.

        Each state's neighbours are searched exactly, bounded by the previous state's: a search's states
        come close together, so the bound is tight. (Sharing one pool of prototypes among a grid's nine
        states, found once around its centre, measured slower: 1.2 against 0.98 ms for the grids of a
        search, replayed compiled over 200 searches.)
        """
        if len(geometry_digest) == 0:  # the digest only keys the cache
            return
        n_in = prototypes.shape[1]
        d = int(settings[_D])
        model = int(settings[_MODEL])
        f0, f1 = int(settings[_FREE0]), int(settings[_FREE1])
        best = np.empty(d)
        index = np.empty(d, dtype=np.int64)
        z = np.empty(n_in)
        stack, gaps = np.empty(128, dtype=np.int64), np.empty(128)  # the tree searches' scratch
        for i in range(states.shape[0]):
            for j in range(n_in):
                z[j] = settings[_Z0 + j] + states[i, 0] * settings[_DZ + j] + states[i, 1] * settings[_DZ + n_in + j]
            _nearest(z[f0], z[f1], index_, base, free_xy, seed, best, index, stack, gaps)
            seed[:] = index  # the next query's bound
            _local_model(z, best, index, prototypes, outputs, settings[_KERNEL_SCALE], model, settings[_RIDGE], out[i])
            if geometry.shape[0] > 0:
                geometry_add(geometry, states[i, 0], states[i, 1], out[i])

    return _predict


def _compiled_predict_into(geometry_digest: str) -> Callable[..., None]:
    """:func:`predict_into`, compiled with the geometry kernel's code in its cache key (as ``_predict``). It calls the
    module's ``_predict`` as a global, which numba takes as a constant: a closure variable holding a compiled function
    would key the cache with that function's per-process identity, a cache miss and a new entry at every start."""

    @njit(cache=True)
    def predict_into(states: FloatArray, kernel: Kernel, out: FloatArray) -> None:  # pragma: no cover - compiled
        """:meth:`FeaturePredictor.predict` from compiled code: ``states (M, 2)`` degrees into ``out (M, 4)`` px."""
        if len(geometry_digest) == 0:  # the digest only keys the cache
            return
        settings, index_, base, free_xy, prototypes, outputs, geometry, seed = kernel
        _predict(states, settings, index_, base, free_xy, prototypes, outputs, geometry, seed, out)

    return predict_into


def _digest(*modules: ModuleType) -> str:
    return hashlib.sha256(b"".join(Path(str(m.__file__)).read_bytes() for m in modules)).hexdigest()


_predict = _compiled_predict(_digest(geometry_kernel))
predict_into = _compiled_predict_into(_digest(geometry_kernel))
SOURCES_DIGEST = _digest(sys.modules[__name__], geometry_kernel)
"""The digest of this module's and the geometry kernel's code: the cache key of compiled code that compiles
:func:`predict_into` into itself (the centring search)."""


_TIERS = 24  # the prototypes left out of the candidates, by base: [limit 2^t, limit 2^(t+1)), the last one open


@njit(cache=True)
def _prepare(prototypes: FloatArray, z0: FloatArray, f0: int, f1: int, n_candidates: int) -> tuple[FloatArray, FloatArray, _Index]:  # pragma: no cover
    """Per feature: ``base (K,)`` (squared distance over the fixed coordinates), ``free_xy (K, 2)`` and the
    neighbour index: the tree over the ``n_candidates`` prototypes of smallest base (candidates
    ``(fx, fy, base)`` in leaf order, boxes ``(lo fx, lo fy, lo base, hi ...)``, links, their prototype
    indices), and the prototypes left out as ``(base, fx, fy)`` grouped in tiers of base (their indices,
    each tier's start and smallest possible base)."""
    k_all, n_in = prototypes.shape
    base = np.empty(k_all)
    free_xy = np.empty((k_all, 2))
    for k in range(k_all):
        acc = 0.0
        for j in range(n_in):
            if j != f0 and j != f1:
                e = prototypes[k, j] - z0[j]
                acc += e * e
        base[k] = acc
        free_xy[k, 0] = prototypes[k, f0]
        free_xy[k, 1] = prototypes[k, f1]
    limit = np.inf if n_candidates >= k_all else np.partition(base, n_candidates)[n_candidates]  # (n+1)-th smallest
    chosen = np.flatnonzero(base < limit)
    points = np.empty((chosen.shape[0], 3))
    for j in range(chosen.shape[0]):
        k = chosen[j]
        points[j, 0], points[j, 1], points[j, 2] = free_xy[k, 0], free_xy[k, 1], math.sqrt(base[k])
    perm, boxes, links = _build_tree(points)  # split on (fx, fy, sqrt(base)): the metric's own scale
    boxes[:, 2] = boxes[:, 2] ** 2  # bounds on base
    boxes[:, 5] = boxes[:, 5] ** 2
    cand = np.empty((perm.shape[0], 3))
    for j in range(perm.shape[0]):
        k = chosen[perm[j]]
        cand[j, 0], cand[j, 1], cand[j, 2] = free_xy[k, 0], free_xy[k, 1], base[k]  # exactly, as the scans compute
    # the rest, by tiers of base (a counting sort)
    left_out = np.flatnonzero(base >= limit)
    tier_lo = np.empty(_TIERS)
    for t in range(_TIERS):
        tier_lo[t] = limit * 2.0**t if limit > 0 else (0.0 if t == 0 else 2.0 ** (t - _TIERS))
    tier_of = np.empty(left_out.shape[0], dtype=np.int64)
    tier_start = np.zeros(_TIERS + 1, dtype=np.int64)
    for j in range(left_out.shape[0]):
        b = base[left_out[j]]
        t = 0
        while t + 1 < _TIERS and b >= tier_lo[t + 1]:
            t += 1
        tier_of[j] = t
        tier_start[t + 1] += 1
    for t in range(_TIERS):
        tier_start[t + 1] += tier_start[t]
    fill = tier_start[:-1].copy()
    rest = np.empty((left_out.shape[0], 3))
    rest_index = np.empty(left_out.shape[0], dtype=np.int64)
    for j in range(left_out.shape[0]):
        k, t = left_out[j], tier_of[j]
        rest[fill[t], 0], rest[fill[t], 1], rest[fill[t], 2] = base[k], free_xy[k, 0], free_xy[k, 1]
        rest_index[fill[t]] = k
        fill[t] += 1
    return base, free_xy, (cand, boxes, links, chosen[perm].astype(np.int64), rest, rest_index, tier_start, tier_lo)


class FeaturePredictor:
    """``ForwardModel.predict`` for one feature ``(s(t), p_l(t), p_r(t))`` at any candidate states ``s(t+1)``.

    Made by :meth:`saccade_model.forward_model.ForwardModel.feature_predictor`; :meth:`predict` takes
    ``states (M, 2)`` degrees and returns ``(M, 4)`` centred px, equal to ``model.predict`` of the full
    inputs to round-off. ``n_candidates``: how many prototypes, those nearest over the six fixed metric
    coordinates, that go into the per-feature tree; the others are scanned only when the tree's answer
    could miss one [``max(2048, 64 D, K / 4)``: a fixed share of ``K`` keeps the scans as rare as ``K`` grows].
    """

    def __init__(self, model: ForwardModel, state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike, n_candidates: int | None = None) -> None:
        s0 = np.asarray(state, dtype=np.float64).reshape(2)
        pl = np.asarray(p_left, dtype=np.float64).reshape(2)
        pr = np.asarray(p_right, dtype=np.float64).reshape(2)
        prefix = np.concatenate([s0, s0, pl, pr])  # s(t+1) filled in per query
        # the prototypes' metric: z = (M a) / scale; only the columns of s(t+1) change
        transform = model.metric_.T / model.scale_[: model.metric_.shape[0]]  # (8, 8): z = a @ transform
        z0 = prefix @ transform - prefix[2:4] @ transform[2:4]  # z without the s(t+1) part
        dz = transform[2:4]  # (2, n): z = z0 + s(t+1) @ dz
        free = np.flatnonzero(np.any(dz != 0.0, axis=0))
        if free.size != 2:
            raise ValueError(f"the candidate state must move two metric coordinates, it moves {free.size}")
        d = min(int(model.n_neighbours), model.n_prototypes_)
        wanted = max(2048, 64 * d, model.n_prototypes_ // 4) if n_candidates is None else integer("n_candidates", n_candidates, minimum=d)
        prototypes = np.ascontiguousarray(model._scaled_inputs)  # noqa: SLF001
        if prototypes.shape[1] != z0.shape[0]:
            raise ValueError(f"prototypes have {prototypes.shape[1]} metric coordinates, the metric gives {z0.shape[0]}")
        self._base, self._free_xy, self._index = _prepare(prototypes, z0, int(free[0]), int(free[1]), wanted)
        settings = np.zeros(_N_SETTINGS)
        settings[_Z0 : _Z0 + z0.shape[0]] = z0
        settings[_DZ : _DZ + dz.size] = dz.ravel()
        settings[[_KERNEL_SCALE, _RIDGE, _D]] = (float(model.kernel_scale), float(model.ridge), d)
        settings[[_MODEL, _FREE0, _FREE1]] = (_LOCAL_MODELS[model.local_model_], free[0], free[1])
        self._settings = settings
        self._prototypes = prototypes
        self._outputs = np.ascontiguousarray(model.prototype_outputs_)
        geometry = model.geometry_
        self._geometry = np.empty(0) if geometry is None else geometry.feature_arrays(s0, pl, pr)
        if self._geometry.shape not in ((0,), (N_GEOMETRY,)):
            raise ValueError(f"packed geometry must have {N_GEOMETRY} values, got shape {self._geometry.shape}")
        self._seed = np.full(d, -1, dtype=np.int64)
        self.n_candidates = int(self._index[0].shape[0])

    def predict(self, states: npt.ArrayLike) -> FloatArray:
        """``(M, 4)`` predicted ``(p_l(t+1), p_r(t+1))`` centred px for candidate ``states (M, 2)`` degrees."""
        s1 = np.ascontiguousarray(finite_array("states", np.reshape(states, (-1, 2)), 2, what="(pan, tilt) degrees"))

        out = np.empty((s1.shape[0], 4))
        predict_into(s1, self.kernel, out)
        return out

    @property
    def kernel(self) -> Kernel:
        """The arrays :func:`predict_into` evaluates (compiled callers, e.g. the centring search)."""
        return (self._settings, self._index, self._base, self._free_xy, self._prototypes, self._outputs, self._geometry, self._seed)
