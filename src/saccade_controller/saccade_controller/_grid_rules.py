"""The update rules of one iteration of the 3x3-grid minimum search (:mod:`saccade_controller.search`), compiled.

Each rule is written once, in scalar arithmetic that ``numba`` compiles; the search runs them
compiled, and its plain-Python reference (``minimum_search_loop``) runs the very same functions
interpreted (``.py_func``), so the two cannot drift apart. The search's state lives in one float
vector (``progress``, the ``P_*`` offsets) that the rules update in place.

A centring objective on a compiled forward model (``CentringObjective.kernel``) runs the whole
search compiled (:func:`centring_search`): the same loop and rules, and the model called without
leaving compiled code.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, Protocol

import numpy as np
import numpy.typing as npt
from numba import njit

from saccade_model import fast_predict
from saccade_model.fast_predict import Kernel, predict_into

__all__ = ["COMPILED", "INTERPRETED", "N_PROGRESS", "NOT_FINITE", "Rules", "centring_search"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

# progress vector: box centre, grid spacing, best state, its value, counters
P_CENTRE, P_STEP, P_BEST, P_FBEST = 0, 2, 3, 5
P_NIT, P_NFEV, P_FALLBACK, P_GROW, P_STALL, P_REF_STEP = 6, 7, 8, 9, 10, 11
N_PROGRESS = 12

# grid: tilt offset major, pan offset minor; index 4 is the centre
_CENTRE = 4
_DISTINCT = 0.1  # clipped grid values closer than this many steps count as one (degenerate fit)
_REGULAR, _CLIPPED, _DEGENERATE = 2, 1, 0

# actions (SearchStep)
_MOVE, _GROW, _FALLBACK_MOVE, _FALLBACK_SHRINK = 0, 1, 2, 3


def _design() -> FloatArray:
    """Design matrix ``(9, 6)`` of the quadratic on the regular grid ``{-1, 0, 1}^2``."""
    u = np.tile([-1.0, 0.0, 1.0], 3)
    v = np.repeat([-1.0, 0.0, 1.0], 3)
    return np.column_stack([np.ones(9), u, v, u * u, u * v, v * v])


_PINV = np.ascontiguousarray(np.linalg.pinv(_design()))  # (6, 9): the regular grid's least-squares fit


@njit(cache=True)
def _grid(progress: FloatArray, lo: FloatArray, hi: FloatArray, points: FloatArray, uv: FloatArray) -> int:  # pragma: no cover
    """The iteration's grid ``centre + step * {-1, 0, 1}^2``, clipped to the bounds, into ``points (9, 2)``,
    and its offsets in steps into ``uv (6,) = (u0, u1, u2, v0, v1, v2)``. Returns 2 for a regular
    (unclipped) grid, 1 for a clipped one that still has three distinct values per axis, 0 otherwise."""
    c0, c1, h = progress[P_CENTRE], progress[P_CENTRE + 1], progress[P_STEP]
    regular = True
    for i in range(3):
        nominal_pan = c0 - h if i == 0 else (c0 if i == 1 else c0 + h)
        nominal_tilt = c1 - h if i == 0 else (c1 if i == 1 else c1 + h)
        pan = min(max(nominal_pan, lo[0]), hi[0])
        tilt = min(max(nominal_tilt, lo[1]), hi[1])
        regular = regular and pan == nominal_pan and tilt == nominal_tilt
        uv[i] = (pan - c0) / h
        uv[3 + i] = (tilt - c1) / h
        for j in range(3):
            points[3 * i + j, 1] = tilt
            points[3 * j + i, 0] = pan
    spread = min(uv[1] - uv[0], uv[2] - uv[1], uv[4] - uv[3], uv[5] - uv[4])
    if spread < _DISTINCT:
        return _DEGENERATE
    return _REGULAR if regular else _CLIPPED


@njit(cache=True)
def _fit(uv: FloatArray, values: FloatArray, regular: bool, coef: FloatArray) -> None:  # pragma: no cover - compiled
    """Least-squares coefficients ``c0..c5`` of ``c0 + c1 u + c2 v + c3 u² + c4 uv + c5 v²`` into ``coef``:
    the pseudo-inverse on the regular grid, else the normal equations by Gaussian elimination with
    partial pivoting."""
    if regular:
        for r in range(6):
            acc = 0.0
            for k in range(9):
                acc += _PINV[r, k] * values[k]
            coef[r] = acc
        return
    rows = np.empty((9, 6))
    for j in range(3):
        for i in range(3):
            a, b = uv[i], uv[3 + j]
            k = 3 * j + i
            rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3], rows[k, 4], rows[k, 5] = 1.0, a, b, a * a, a * b, b * b
    aug = np.zeros((6, 7))
    for r in range(6):
        for c in range(6):
            acc = 0.0
            for k in range(9):
                acc += rows[k, r] * rows[k, c]
            aug[r, c] = acc
        acc = 0.0
        for k in range(9):
            acc += rows[k, r] * values[k]
        aug[r, 6] = acc
    for col in range(6):
        pivot = col
        for r in range(col + 1, 6):
            if abs(aug[r, col]) > abs(aug[pivot, col]):
                pivot = r
        for c in range(7):
            aug[col, c], aug[pivot, c] = aug[pivot, c], aug[col, c]
        for r in range(col + 1, 6):
            factor = aug[r, col] / aug[col, col]
            for c in range(col, 7):
                aug[r, c] -= factor * aug[col, c]
    for r in range(5, -1, -1):
        acc = aug[r, 6]
        for c in range(r + 1, 6):
            acc -= aug[r, c] * coef[c]
        coef[r] = acc / aug[r, r]


@njit(cache=True)
def _advance(
    progress: FloatArray,
    points: FloatArray,
    values: FloatArray,
    uv: FloatArray,
    kind: int,
    lo: FloatArray,
    hi: FloatArray,
    shrink: float,
    grow: float,
    max_move: float,
) -> int:  # pragma: no cover
    """One iteration after its grid was evaluated: keep the best point, fit, and move, grow or fall back
    (see :mod:`saccade_controller.search`); updates ``progress`` and returns the action (``SearchStep``)."""
    c0, c1, h = progress[P_CENTRE], progress[P_CENTRE + 1], progress[P_STEP]
    progress[P_NIT] += 1
    progress[P_NFEV] += 9
    k = 0
    for i in range(1, 9):
        if values[i] < values[k]:
            k = i
    if values[_CENTRE] <= values[k]:
        k = _CENTRE  # ties go to the centre
    improved = values[k] < progress[P_FBEST]
    if improved:
        progress[P_FBEST] = values[k]
        progress[P_BEST], progress[P_BEST + 1] = points[k, 0], points[k, 1]
    has_vertex = False
    vu = vv = 0.0
    if kind != _DEGENERATE:
        coef = np.empty(6)
        _fit(uv, values, kind == _REGULAR, coef)
        spread = values.max() - values.min()
        a, b, d = 2.0 * coef[3], coef[4], 2.0 * coef[5]
        lam_min = 0.5 * (a + d) - math.hypot(0.5 * (a - d), b)
        if lam_min > 1e-9 * max(spread, 1e-300):  # positive definite: a vertex
            det = a * d - b * b
            vu = -(d * coef[1] - b * coef[2]) / det
            vv = -(a * coef[2] - b * coef[1]) / det
            has_vertex = True
    if not has_vertex:
        progress[P_FALLBACK] += 1
        if k == _CENTRE:
            action = _FALLBACK_SHRINK
            progress[P_STEP] = h * shrink
        else:
            action = _FALLBACK_MOVE
            progress[P_CENTRE], progress[P_CENTRE + 1] = points[k, 0], points[k, 1]
    elif max(abs(vu), abs(vv)) > 2.0 * max_move:
        action = _GROW
        progress[P_STEP] = h * grow
        progress[P_GROW] += 1
    else:
        action = _MOVE
        progress[P_STEP] = h * shrink
        progress[P_CENTRE] = min(max(c0 + h * vu, lo[0]), hi[0])
        progress[P_CENTRE + 1] = min(max(c1 + h * vv, lo[1]), hi[1])
    shrunk = progress[P_STEP] <= shrink * progress[P_REF_STEP] * (1.0 + 1e-12)
    if shrunk:
        progress[P_REF_STEP] = progress[P_STEP]
    progress[P_STALL] = 0.0 if improved or shrunk else progress[P_STALL] + 1.0
    return action


# statuses (SearchStatus) and "go on"
_GO_ON, _RESOLUTION, _ACCURACY, _MAXITER, _MAXFEV, _DIVERGED, _NO_DECREASE, NOT_FINITE = -1, 0, 1, 2, 3, 5, 6, -2


@njit(cache=True)
def _budget(progress: FloatArray, iters: int, fevs: int) -> int:  # pragma: no cover - compiled
    """Before an iteration: MAXITER or MAXFEV when the next one would exceed a budget, else -1."""
    if progress[P_NIT] >= iters:
        return _MAXITER
    if progress[P_NFEV] + 9 > fevs:
        return _MAXFEV
    return _GO_ON


@njit(cache=True)
def _verdict(progress: FloatArray, h_max: float, stall_limit: int, resolution: float, xtol: float) -> int:  # pragma: no cover
    """After an iteration: DIVERGED_GROWTH, NO_DECREASE (``stall_limit`` <= 0: off), CONVERGED_RESOLUTION,
    CONVERGED_ACCURACY, in that order, else -1."""
    step = progress[P_STEP]
    if step > h_max:
        return _DIVERGED
    if stall_limit > 0 and progress[P_STALL] >= stall_limit:
        return _NO_DECREASE
    if step < resolution:
        return _RESOLUTION
    if step < xtol:
        return _ACCURACY
    return _GO_ON


def _centring_search(model_digest: str) -> Callable[..., int]:  # long: its body is the compiled search loop, which calls the rules above
    """:func:`centring_search`, compiled with the forward model's code in its cache key.

    numba's cache checks the cached function's own file only; the search compiles
    :func:`~saccade_model.fast_predict.predict_into` into itself, so without the digest of the model's code
    (``fast_predict.SOURCES_DIGEST``, a closure variable: part of numba's cache key) a changed model would run stale
    cached code."""

    @njit(cache=True)
    def centring_search(
        kernel: Kernel,
        progress: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        settings: FloatArray,
        boxes: FloatArray,
        points: FloatArray,
        values: FloatArray,
        actions: IntArray,
    ) -> int:  # pragma: no cover
        """The whole search on a compiled centring objective: the forward model ``kernel`` of one feature
        (:func:`saccade_model.fast_predict.predict_into`) scored by the centring error ``||p_l + p_r||``.
        The same loop as ``search._search``, the same rules; ``settings`` = (shrink, grow, max_move, iters,
        fevs, h_max, stall_limit, resolution, xtol); each iteration's box (centre, step), points, values and
        action go into the history arrays (``iters`` rows). Returns the status (-2: a value was not finite).

        A point the previous grid or this one already holds (the centre kept by a shrink, a move onto a
        grid point, points clipped onto the same bound) takes the value computed there: the model is
        deterministic, so the values are those a new evaluation would give."""
        if len(model_digest) == 0:  # the digest only keys the cache
            return NOT_FINITE
        shrink, grow, max_move = settings[0], settings[1], settings[2]
        iters, fevs, h_max, stall_limit = int(settings[3]), int(settings[4]), settings[5], int(settings[6])
        resolution, xtol = settings[7], settings[8]
        uv = np.empty(6)
        asked = np.empty((9, 2))
        pixels = np.empty((9, 4))
        source = np.empty(9, dtype=np.int64)  # per point: its row in ``asked``, or -1 - (where its value is: 9 * grid + point)
        while True:
            status = _budget(progress, iters, fevs)
            if status != _GO_ON:
                return status
            n = int(progress[P_NIT])
            boxes[n, 0], boxes[n, 1], boxes[n, 2] = progress[P_CENTRE], progress[P_CENTRE + 1], progress[P_STEP]
            kind = _grid(progress, lo, hi, points[n], uv)
            m = 0
            for i in range(9):
                source[i] = _known(points, n, i)
                if source[i] >= 0:
                    asked[m, 0], asked[m, 1] = points[n, i, 0], points[n, i, 1]
                    source[i] = m
                    m += 1
            predict_into(asked[:m], kernel, pixels[:m])
            for i in range(9):
                if source[i] < 0:
                    at = -1 - source[i]
                    values[n, i] = values[at // 9, at % 9]
                    continue
                row = source[i]
                sx, sy = pixels[row, 0] + pixels[row, 2], pixels[row, 1] + pixels[row, 3]
                values[n, i] = math.sqrt(sx * sx + sy * sy)
                if not math.isfinite(values[n, i]):
                    progress[P_NIT] += 1
                    return NOT_FINITE
            actions[n] = _advance(progress, points[n], values[n], uv, kind, lo, hi, shrink, grow, max_move)
            status = _verdict(progress, h_max, stall_limit, resolution, xtol)
            if status != _GO_ON:
                return status

    return centring_search


@njit(cache=True)
def _known(points: FloatArray, n: int, i: int) -> int:  # pragma: no cover - compiled
    """Where grid ``n``'s point ``i`` was evaluated before, in grid ``n`` (points before ``i``) or ``n - 1``:
    ``-1 - (9 * grid + point)``; ``0`` when it is new."""
    x, y = points[n, i, 0], points[n, i, 1]
    for j in range(i):
        if points[n, j, 0] == x and points[n, j, 1] == y:
            return -1 - (9 * n + j)
    if n > 0:
        for j in range(9):
            if points[n - 1, j, 0] == x and points[n - 1, j, 1] == y:
                return -1 - (9 * (n - 1) + j)
    return 0


centring_search = _centring_search(fast_predict.SOURCES_DIGEST)


class _GridRule(Protocol):
    def __call__(self, progress: FloatArray, lo: FloatArray, hi: FloatArray, points: FloatArray, uv: FloatArray) -> int: ...


class _AdvanceRule(Protocol):
    def __call__(
        self,
        progress: FloatArray,
        points: FloatArray,
        values: FloatArray,
        uv: FloatArray,
        kind: int,
        lo: FloatArray,
        hi: FloatArray,
        shrink: float,
        grow: float,
        max_move: float,
    ) -> int: ...


class _BudgetRule(Protocol):
    def __call__(self, progress: FloatArray, iters: int, fevs: int) -> int: ...


class _VerdictRule(Protocol):
    def __call__(self, progress: FloatArray, h_max: float, stall_limit: int, resolution: float, xtol: float) -> int: ...


class Rules(NamedTuple):
    """The rules of an iteration: ``budget`` (may it run), ``grid`` (the points to evaluate), ``advance`` (what
    to do with the values), ``verdict`` (does the search stop)."""

    budget: _BudgetRule
    grid: _GridRule
    advance: _AdvanceRule
    verdict: _VerdictRule


COMPILED = Rules(_budget, _grid, _advance, _verdict)
# the same code in plain Python (the quadratic fit that advance calls stays compiled)
INTERPRETED = Rules(_budget.py_func, _grid.py_func, _advance.py_func, _verdict.py_func)
