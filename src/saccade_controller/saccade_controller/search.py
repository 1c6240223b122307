"""Minimum value search of the paper (Forssén 2007, sec. 5.1) over pan-tilt states.

Each iteration samples the objective on a 3x3 grid ``centre + step * {-1, 0, +1}^2`` (degrees;
initial ``step`` 30°), fits ``f(u, v) = c0 + c1 u + c2 v + c3 u² + c4 uv + c5 v²`` to the 9 values by
least squares (``u, v`` are the grid offsets in units of ``step``) and

* moves the box centre to the fitted minimum and shrinks the box by ``shrink`` (2/3), unless
* the move is larger than ``max_move`` (1/2) of the box side ``2 * step`` in either coordinate
  (the fitted minimum lies outside the sampled box): then the box stays and grows by ``grow`` (1.1).

The paper leaves the rest open; this module decides it as follows (documented, counted):

* **Fallback.** A fit that is not positive definite (saddle, maximum, plane, flat), or a grid that
  clipping to the bounds squeezed so that a coordinate has fewer than three distinct values, gives
  no minimum. Then the search takes a compass step: it moves to the best grid point keeping the box
  size, or, when the centre is the best point (ties go to the centre), shrinks the box in place.
* **Bounds.** Grid points are clipped to the bounds before they are evaluated and the fit uses the
  clipped positions; the box centre is clipped too. A search that converges onto a bound reports
  ``OUT_OF_BOUNDS``: the minimum lies at or beyond the limit.
* **Result.** ``x`` is the evaluated state with the lowest objective value (so ``fun`` is a real
  evaluation, ``x`` lies within the bounds, and it is never worse than the start ``x0``); for a
  smooth objective it lies within the final grid spacing of the final box centre. ``nfev`` of the
  local search is always a multiple of 9: no extra evaluation is spent on the final centre.
* **Stops.** Success: the grid spacing falls below the PTU ``resolution`` or below ``xtol`` (the
  model's accuracy). Failure, with ``x`` still the best in-bounds state: ``maxiter``, ``maxfev``,
  ``OUT_OF_BOUNDS``, the box grown beyond ``max_step`` (``DIVERGED_GROWTH``), ``patience``
  iterations without progress (``NO_DECREASE``), a converged value above ``max_error``.
* **Reach.** A cone-shaped objective such as the centring error (``|A (x - x*)|``) is fitted with a
  vertex inside the box only once ``step`` is about 1.5 times the distance to ``x*``; with the
  default growth bound (90°) minima up to about 60° from the start are found, fewer near the
  bounds, where the clipped grid is lopsided.

:func:`minimum_search` evaluates the 9 points of an iteration in one call of the objective and fits
with a precomputed pseudo-inverse; :func:`minimum_search_loop` is the same algorithm evaluated one
point at a time with the fit in plain Python loops (the paper's Matlab style), for benchmarks and
equivalence tests. Both share every update rule. :func:`coarse_to_fine` puts a coarse look at the
objective in front of the local search (a grid over the states that can centre something in view), so
the local search starts in the right basin; :class:`SearchOptions` holds the budgets a controller uses.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import IntEnum

import numpy as np
import numpy.typing as npt

from saccade_learner.head import HeadLimits

__all__ = [
    "Bounds",
    "DEFAULT_RESOLUTION",
    "GridObjective",
    "MinimumSearchResult",
    "SearchHistory",
    "SearchOptions",
    "SearchStatus",
    "SearchStep",
    "coarse_to_fine",
    "minimum_search",
    "minimum_search_loop",
]

FloatArray = npt.NDArray[np.float64]
GridObjective = Callable[[FloatArray], npt.ArrayLike]
"""Objective ``fun(points (M, 2) degrees) -> (M,)`` values (e.g. predicted centring error, px)."""
Bounds = HeadLimits | Sequence[tuple[float, float]]
"""State bounds: a ``HeadLimits`` or ``((pan_min, pan_max), (tilt_min, tilt_max))`` degrees."""

DEFAULT_RESOLUTION = 0.0129  # degrees: PTU-D46-17.5 position step (the paper's unit)

# Grid order: tilt offset major, pan offset minor; index 4 is the centre.
_OFFSETS = np.array([(i, j) for j in (-1.0, 0.0, 1.0) for i in (-1.0, 0.0, 1.0)])
_CENTRE = 4
_DISTINCT = 0.1  # clipped grid values closer than this many steps count as one (degenerate fit)


def _design(u: FloatArray, v: FloatArray) -> FloatArray:
    """Design matrix ``(9, 6)`` of the quadratic for the tensor grid ``u (3,) x v (3,)``."""
    uu, vv = np.tile(u, 3), np.repeat(v, 3)
    return np.column_stack([np.ones(9), uu, vv, uu * uu, uu * vv, vv * vv])


_PINV = np.linalg.pinv(_design(np.array([-1.0, 0.0, 1.0]), np.array([-1.0, 0.0, 1.0])))


class SearchStatus(IntEnum):
    """Why the search stopped; only the ``CONVERGED_*`` ones are a success."""

    CONVERGED_RESOLUTION = 0  # grid spacing below the PTU resolution
    CONVERGED_ACCURACY = 1  # grid spacing below xtol (the model's local accuracy)
    MAXITER = 2  # iteration budget spent
    MAXFEV = 3  # evaluation budget spent (another iteration would exceed it)
    OUT_OF_BOUNDS = 4  # converged onto a bound: the minimum lies at or beyond the limits
    DIVERGED_GROWTH = 5  # the box grew past max_step
    NO_DECREASE = 6  # `patience` iterations in a row without a lower value or a box shrunk by `shrink`
    ERROR_TOO_LARGE = 7  # converged, but the objective at x is above max_error


class SearchStep(IntEnum):
    """What one iteration did with the box."""

    MOVE = 0  # moved to the fitted minimum, shrank
    GROW = 1  # fitted minimum outside the box: stayed, grew
    FALLBACK_MOVE = 2  # no fitted minimum: moved to the best grid point, same size
    FALLBACK_SHRINK = 3  # no fitted minimum, centre best: shrank in place


@dataclass(frozen=True, eq=False)
class SearchHistory:
    """Per-iteration record (``n = nit``) for plots like the paper's Fig. 5; angles in degrees."""

    centres: FloatArray  # (n, 2) box centre of each evaluated grid
    steps: FloatArray  # (n,) grid spacing (half the box side) of each grid
    points: FloatArray  # (n, 9, 2) evaluated (clipped) grid points
    values: FloatArray  # (n, 9) objective values at the points
    actions: npt.NDArray[np.int64]  # (n,) SearchStep of each iteration


@dataclass(frozen=True, eq=False)
class MinimumSearchResult:
    """Outcome of a minimum search, in the style of ``scipy.optimize.OptimizeResult``."""

    x: FloatArray  # (2,) best evaluated state (pan, tilt), degrees; always finite and within bounds
    fun: float  # objective at x
    nit: int  # iterations (grids evaluated)
    nfev: int  # objective evaluations (points), 9 * nit
    success: bool  # status is CONVERGED_RESOLUTION or CONVERGED_ACCURACY
    status: SearchStatus
    message: str
    centre: FloatArray  # (2,) final box centre, degrees
    step: float  # final grid spacing, degrees
    n_fallback: int  # iterations without a positive-definite fit
    n_grow: int  # iterations that grew the box
    history: SearchHistory = field(repr=False)
    n_coarse: int = 0  # evaluations of the coarse look before the local search (included in nfev)


@dataclass
class _Progress:
    """Mutable search state shared by both evaluation strategies."""

    centre: tuple[float, float]  # degrees
    step: float  # grid spacing, degrees
    x_best: tuple[float, float]
    f_best: float = math.inf
    nit: int = 0
    nfev: int = 0
    n_fallback: int = 0
    n_grow: int = 0
    stall: int = 0  # iterations since the last progress
    ref_step: float = math.inf  # grid spacing at the last shrink progress
    log: list[tuple[tuple[float, float], float, FloatArray, FloatArray, int]] = field(default_factory=list)


def _bounds_array(bounds: Bounds) -> tuple[FloatArray, FloatArray]:
    if isinstance(bounds, HeadLimits):
        pairs: object = ((bounds.pan_min, bounds.pan_max), (bounds.tilt_min, bounds.tilt_max))
    else:
        pairs = bounds
    try:
        arr = np.asarray(pairs, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bounds must be ((pan_min, pan_max), (tilt_min, tilt_max)) degrees, got {bounds!r}") from exc
    if arr.shape != (2, 2) or not np.all(np.isfinite(arr)) or not np.all(arr[:, 0] < arr[:, 1]):
        raise ValueError(f"bounds must be finite ((pan_min, pan_max), (tilt_min, tilt_max)) with min < max, got {bounds!r}")
    return arr[:, 0].copy(), arr[:, 1].copy()


def _positive(name: str, value: float, *, allow_zero: bool = False, allow_inf: bool = False) -> float:
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    number = float(value) if ok else math.nan
    if not ok or math.isnan(number) or (number == math.inf and not allow_inf) or number < 0 or (number == 0 and not allow_zero):
        raise ValueError(f"{name} must be a {'non-negative' if allow_zero else 'positive'} number, got {value!r}")
    return number


def _count(name: str, value: int | None, minimum: int) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _fit_numpy(u: Sequence[float], v: Sequence[float], values: FloatArray, regular: bool) -> Sequence[float]:
    """Least-squares quadratic coefficients ``c0..c5``: pseudo-inverse on the regular grid."""
    if regular:
        return (_PINV @ values).tolist()
    design = _design(np.asarray(u), np.asarray(v))
    return np.linalg.solve(design.T @ design, design.T @ values).tolist()


def _fit_loops(u: Sequence[float], v: Sequence[float], values: FloatArray, regular: bool) -> Sequence[float]:
    """The same fit by normal equations and Gaussian elimination in plain Python loops."""
    rows = []
    for j in range(3):
        for i in range(3):
            a, b = float(u[i]), float(v[j])
            rows.append([1.0, a, b, a * a, a * b, b * b])
    n = 6
    aug = [[0.0] * (n + 1) for _ in range(n)]
    for r in range(n):
        for c in range(n):
            aug[r][c] = sum(rows[k][r] * rows[k][c] for k in range(9))
        aug[r][n] = sum(rows[k][r] * float(values[k]) for k in range(9))
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(aug[r][col]))
        aug[col], aug[pivot] = aug[pivot], aug[col]
        for r in range(col + 1, n):
            factor = aug[r][col] / aug[col][col]
            for c in range(col, n + 1):
                aug[r][c] -= factor * aug[col][c]
    coef = [0.0] * n
    for r in range(n - 1, -1, -1):
        coef[r] = (aug[r][n] - sum(aug[r][c] * coef[c] for c in range(r + 1, n))) / aug[r][r]
    return coef


def _fitted_minimum(coef: Sequence[float], spread: float) -> tuple[float, float] | None:
    """Vertex ``(u, v)`` of a positive-definite quadratic, or ``None`` (saddle, maximum, flat)."""
    _, c1, c2, c3, c4, c5 = coef
    a, b, d = 2.0 * c3, c4, 2.0 * c5
    lam_min = 0.5 * (a + d) - math.hypot(0.5 * (a - d), b)
    if not lam_min > 1e-9 * max(spread, 1e-300):
        return None
    det = a * d - b * b
    return (-(d * c1 - b * c2) / det, -(a * c2 - b * c1) / det)


def _iterate(
    prog: _Progress,
    evaluate: Callable[[FloatArray], FloatArray],
    fit: Callable[[Sequence[float], Sequence[float], FloatArray, bool], Sequence[float]],
    lo: tuple[float, float],
    hi: tuple[float, float],
    shrink: float,
    grow: float,
    max_move: float,
) -> None:
    """One iteration: evaluate the grid, fit, and move, grow or fall back (scalar maths: it is hot)."""
    (c0, c1), h = prog.centre, prog.step
    nominal_pan, nominal_tilt = (c0 - h, c0, c0 + h), (c1 - h, c1, c1 + h)
    pan = tuple(min(max(p, lo[0]), hi[0]) for p in nominal_pan)
    tilt = tuple(min(max(t, lo[1]), hi[1]) for t in nominal_tilt)
    points = np.array([(p, t) for t in tilt for p in pan])
    values = evaluate(points)
    prog.nit += 1
    prog.nfev += 9
    vals = values.tolist()
    k = min(range(9), key=vals.__getitem__)
    if vals[_CENTRE] <= vals[k]:
        k = _CENTRE  # ties go to the centre
    best = (pan[k % 3], tilt[k // 3])
    improved = vals[k] < prog.f_best
    if improved:
        prog.f_best, prog.x_best = vals[k], best
    u = tuple((p - c0) / h for p in pan)
    v = tuple((t - c1) / h for t in tilt)
    vertex = None
    if min(u[1] - u[0], u[2] - u[1], v[1] - v[0], v[2] - v[1]) >= _DISTINCT:
        coef = fit(u, v, values, pan == nominal_pan and tilt == nominal_tilt)
        vertex = _fitted_minimum(coef, max(vals) - min(vals))
    if vertex is None:
        prog.n_fallback += 1
        if k == _CENTRE:
            action, prog.step = SearchStep.FALLBACK_SHRINK, h * shrink
        else:
            action, prog.centre = SearchStep.FALLBACK_MOVE, best
    elif max(abs(vertex[0]), abs(vertex[1])) > 2.0 * max_move:
        action, prog.step = SearchStep.GROW, h * grow
        prog.n_grow += 1
    else:
        action, prog.step = SearchStep.MOVE, h * shrink
        prog.centre = (min(max(c0 + h * vertex[0], lo[0]), hi[0]), min(max(c1 + h * vertex[1], lo[1]), hi[1]))
    shrunk = prog.step <= shrink * prog.ref_step * (1.0 + 1e-12)
    if shrunk:
        prog.ref_step = prog.step
    prog.stall = 0 if improved or shrunk else prog.stall + 1
    prog.log.append(((c0, c1), h, points, values, int(action)))


def _on_bound(x: tuple[float, float], lo: FloatArray, hi: FloatArray, tol: float) -> str | None:
    names = ("pan", "tilt")
    for axis in range(2):
        if x[axis] - lo[axis] <= tol:
            return f"{names[axis]} lower limit {lo[axis]:g}°"
        if hi[axis] - x[axis] <= tol:
            return f"{names[axis]} upper limit {hi[axis]:g}°"
    return None


def _search(
    evaluate: Callable[[FloatArray], FloatArray],
    fit: Callable[[Sequence[float], Sequence[float], FloatArray, bool], Sequence[float]],
    x0: npt.ArrayLike,
    bounds: Bounds,
    initial_step: float,
    resolution: float | None,
    xtol: float,
    maxiter: int,
    maxfev: int | None,
    max_error: float,
    max_step: float | None,
    patience: int | None,
    shrink: float,
    grow: float,
    max_move: float,
) -> MinimumSearchResult:
    lo, hi = _bounds_array(bounds)
    try:
        start = np.asarray(x0, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"x0 must be a finite (pan, tilt) pair in degrees, got {x0!r}") from exc
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        raise ValueError(f"x0 must be a finite (pan, tilt) pair in degrees, got {x0!r}")
    if resolution is None:
        resolution = bounds.resolution if isinstance(bounds, HeadLimits) else DEFAULT_RESOLUTION
    h0 = _positive("initial_step", initial_step)
    resolution = _positive("resolution", resolution)
    xtol = _positive("xtol", xtol, allow_zero=True)
    max_error = _positive("max_error", max_error, allow_inf=True)
    h_max = 3.0 * h0 if max_step is None else _positive("max_step", max_step, allow_inf=True)
    if h_max < h0:
        raise ValueError(f"max_step must be >= initial_step {h0!r}, got {max_step!r}")
    shrink = _positive("shrink", shrink)
    grow = _positive("grow", grow)
    max_move = _positive("max_move", max_move)
    if not (shrink < 1.0 < grow):
        raise ValueError(f"need shrink < 1 < grow, got shrink={shrink!r}, grow={grow!r}")
    iters = _count("maxiter", maxiter, 1)
    fevs = _count("maxfev", maxfev, 9)
    stall_limit = _count("patience", patience, 1)
    assert iters is not None
    fevs = 9 * iters if fevs is None else fevs

    first = np.clip(start, lo, hi)
    box_lo, box_hi = (float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1]))
    prog = _Progress(centre=(float(first[0]), float(first[1])), step=h0, x_best=(float(first[0]), float(first[1])), ref_step=h0)
    status: SearchStatus
    while True:
        if prog.nit >= iters:
            status, why = SearchStatus.MAXITER, f"iteration budget maxiter={iters} spent"
            break
        if prog.nfev + 9 > fevs:
            status, why = SearchStatus.MAXFEV, f"evaluation budget maxfev={fevs} spent ({prog.nfev} used)"
            break
        _iterate(prog, evaluate, fit, box_lo, box_hi, shrink, grow, max_move)
        if prog.step > h_max:
            status, why = SearchStatus.DIVERGED_GROWTH, f"diverged: box grew to step {prog.step:.4g}° > max_step {h_max:g}°"
            break
        if stall_limit is not None and prog.stall >= stall_limit:
            status = SearchStatus.NO_DECREASE
            hint = (
                "the objective is not smooth at this scale: set xtol to the model's accuracy"
                if prog.step < h0
                else "the fitted minimum keeps lying outside the box"
            )
            why = f"no decrease: {prog.stall} iterations without a lower value or a smaller box (grid step {prog.step:.3g}°); {hint}"
            break
        if prog.step < resolution:
            status = SearchStatus.CONVERGED_RESOLUTION
            why = f"converged: grid step {prog.step:.3g}° below the resolution {resolution:g}°"
            break
        if prog.step < xtol:
            status = SearchStatus.CONVERGED_ACCURACY
            why = f"converged: grid step {prog.step:.3g}° below the accuracy xtol {xtol:g}°"
            break
    if status in (SearchStatus.CONVERGED_RESOLUTION, SearchStatus.CONVERGED_ACCURACY):
        bound = _on_bound(prog.centre, lo, hi, resolution)
        if bound is not None:
            status, why = SearchStatus.OUT_OF_BOUNDS, f"minimum at or beyond the {bound}"
        elif prog.f_best > max_error:
            status, why = SearchStatus.ERROR_TOO_LARGE, f"objective {prog.f_best:.4g} above max_error {max_error:g}"
    message = (
        f"{why}; best value {prog.f_best:.4g} at ({prog.x_best[0]:.4f}, {prog.x_best[1]:.4f})° "
        f"after {prog.nit} iterations, {prog.nfev} evaluations, {prog.n_fallback} fallbacks, {prog.n_grow} growths"
    )
    n = len(prog.log)
    history = SearchHistory(
        centres=np.array([e[0] for e in prog.log]).reshape(n, 2),
        steps=np.array([e[1] for e in prog.log], dtype=np.float64),
        points=np.array([e[2] for e in prog.log]).reshape(n, 9, 2),
        values=np.array([e[3] for e in prog.log]).reshape(n, 9),
        actions=np.array([e[4] for e in prog.log], dtype=np.int64),
    )
    x, centre = np.array(prog.x_best), np.array(prog.centre)
    for arr in (history.centres, history.steps, history.points, history.values, history.actions, x, centre):
        arr.flags.writeable = False
    return MinimumSearchResult(
        x=x,
        fun=prog.f_best,
        nit=prog.nit,
        nfev=prog.nfev,
        success=status in (SearchStatus.CONVERGED_RESOLUTION, SearchStatus.CONVERGED_ACCURACY),
        status=status,
        message=message,
        centre=centre,
        step=prog.step,
        n_fallback=prog.n_fallback,
        n_grow=prog.n_grow,
        history=history,
    )


def _checked(values: npt.ArrayLike, points: FloatArray) -> FloatArray:
    """Objective values as a finite ``(9,)`` array; errors name the offending point."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (points.shape[0],):
        raise ValueError(f"objective must return shape ({points.shape[0]},) for points {points.shape}, got {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"objective returned {float(arr[i])!r} at (pan, tilt) = ({float(points[i, 0])!r}, {float(points[i, 1])!r})°")
    return arr


def minimum_search(
    fun: GridObjective,
    x0: npt.ArrayLike,
    bounds: Bounds,
    *,
    initial_step: float = 30.0,
    resolution: float | None = None,
    xtol: float = 0.0,
    maxiter: int = 100,
    maxfev: int | None = None,
    max_error: float = math.inf,
    max_step: float | None = None,
    patience: int | None = 10,
    shrink: float = 2.0 / 3.0,
    grow: float = 1.1,
    max_move: float = 0.5,
) -> MinimumSearchResult:
    """Minimise ``fun`` over pan-tilt states by the paper's 3x3-grid quadratic search (sec. 5.1).

    Parameters
    ----------
    fun
        ``fun(points (9, 2)) -> (9,)``: the objective on a batch of states (degrees), e.g. a
        :class:`~saccade_controller.objective.CentringObjective` (values in px). Called once per
        iteration with the whole grid; must return finite values.
    x0
        Start and first box centre ``(pan, tilt)``, degrees (usually the current state); clipped
        into ``bounds``.
    bounds
        A :class:`~saccade_learner.head.HeadLimits` or ``((pan_min, pan_max), (tilt_min, tilt_max))``
        degrees. States outside are never evaluated nor returned.
    initial_step
        First grid spacing (offsets ``-h, 0, +h``), degrees [30].
    resolution
        Stop when the grid spacing drops below this, degrees [``bounds.resolution`` of a
        ``HeadLimits``, else 0.0129, the PTU-D46 step].
    xtol
        Stop earlier when the spacing drops below the model's local accuracy, degrees [0: off].
    maxiter, maxfev
        Iteration budget [100] and evaluation budget [``9 * maxiter``]; ``nfev <= maxfev`` always.
    max_error
        A converged search whose best value exceeds this reports ``ERROR_TOO_LARGE`` [inf].
    max_step
        A box grown beyond this grid spacing reports ``DIVERGED_GROWTH``, degrees
        [``3 * initial_step``: 90°, half the pan range].
    patience
        Iterations in a row that neither find a lower value nor shrink the box by ``shrink`` below
        its last shrunk size before ``NO_DECREASE`` [10; ``None``: off]. Catches boxes that keep
        growing and grow/shrink limit cycles on objectives that are not smooth at the scale of the
        box (a learned model's neighbour switches).
    shrink, grow, max_move
        The paper's box factors (2/3, 1.1) and largest accepted move as a fraction of the box side
        (1/2, per coordinate).

    Returns
    -------
    MinimumSearchResult
        ``success`` only for the ``CONVERGED_*`` statuses; ``x`` is always finite and within bounds.

    Raises
    ------
    ValueError
        For malformed inputs or budgets (the message quotes the value) and for an objective that
        returns a wrong shape or a non-finite value (the message names the state).
    """
    return _search(
        lambda points: _checked(fun(points), points),
        _fit_numpy, x0, bounds, initial_step, resolution, xtol, maxiter, maxfev,
        max_error, max_step, patience, shrink, grow, max_move,
    )  # fmt: skip


def minimum_search_loop(
    fun: GridObjective,
    x0: npt.ArrayLike,
    bounds: Bounds,
    *,
    initial_step: float = 30.0,
    resolution: float | None = None,
    xtol: float = 0.0,
    maxiter: int = 100,
    maxfev: int | None = None,
    max_error: float = math.inf,
    max_step: float | None = None,
    patience: int | None = 10,
    shrink: float = 2.0 / 3.0,
    grow: float = 1.1,
    max_move: float = 0.5,
) -> MinimumSearchResult:
    """:func:`minimum_search` evaluated one point at a time (``fun`` on ``(1, 2)`` arrays) with the
    quadratic fit in Python loops: the straightforward reference for benchmarks and equivalence
    tests. Same parameters, rules and result."""

    def evaluate(points: FloatArray) -> FloatArray:
        return np.array([_checked(fun(points[i : i + 1]), points[i : i + 1])[0] for i in range(points.shape[0])])

    return _search(
        evaluate, _fit_loops, x0, bounds, initial_step, resolution, xtol, maxiter, maxfev,
        max_error, max_step, patience, shrink, grow, max_move,
    )  # fmt: skip


@dataclass(frozen=True)
class SearchOptions:
    """Budgets and stops of the search a controller runs (:func:`coarse_to_fine`, :func:`minimum_search`).

    ``xtol`` [0.01°]: stop when the grid spacing falls below it (the result is the best evaluated
    grid point, so its spacing bounds the answer's precision: 0.01° keeps that well below the
    centring tolerance of 0.1°). ``max_error`` [5 px]: a converged search whose predicted error is
    larger found no state that centres the target and is not accepted. ``accept_stall_below`` [1°]:
    a search that stalled (``NO_DECREASE``) with its grid spacing already below this, and its best
    predicted error within ``max_error``, has reached the accuracy of the map (a learned objective
    is not smooth below a few tenths of a degree; the paper: "stopped when the accuracy of the map
    is reached") and is accepted; 0 turns this off. ``coarse_points`` [13]: points per axis of the
    coarse look (0: off). ``resolution`` defaults to the head's step. The rest as in
    :func:`minimum_search` (initial step 30° when there is no coarse look, box growth bound 3x the
    initial step, 10 iterations of patience).
    """

    initial_step: float = 30.0  # degrees
    xtol: float = 0.01  # degrees
    max_error: float = 5.0  # px
    maxiter: int = 100
    maxfev: int | None = None
    max_step: float | None = None  # degrees; None: 3 * initial_step
    patience: int | None = 10
    resolution: float | None = None  # degrees; None: the bounds' resolution
    accept_stall_below: float = 1.0  # degrees; 0: off
    coarse_points: int = 13  # per axis; 0: no coarse look

    def __post_init__(self) -> None:
        _positive("initial_step", self.initial_step)
        _positive("xtol", self.xtol, allow_zero=True)
        _positive("max_error", self.max_error, allow_inf=True)
        _positive("accept_stall_below", self.accept_stall_below, allow_zero=True)
        _count("maxiter", self.maxiter, 1)
        _count("maxfev", self.maxfev, 9)
        _count("patience", self.patience, 1)
        if self.coarse_points != 0:
            _count("coarse_points", self.coarse_points, 2)

    def accepts(self, result: MinimumSearchResult) -> bool:
        """Whether ``result`` is good enough to move: converged, or stalled at the map's accuracy (see above)."""
        if result.success:
            return True
        return (result.status == SearchStatus.NO_DECREASE and result.step < self.accept_stall_below
                and result.fun <= self.max_error)  # fmt: skip

    def run(self, fun: GridObjective, x0: npt.ArrayLike, bounds: Bounds, *, initial_step: float | None = None) -> MinimumSearchResult:
        """The local search alone: :func:`minimum_search` from ``x0`` with these budgets."""
        step = self.initial_step if initial_step is None else initial_step
        return minimum_search(
            fun, x0, bounds, initial_step=step, xtol=self.xtol, max_error=self.max_error, maxiter=self.maxiter,
            maxfev=self.maxfev, max_step=self.max_step, patience=self.patience, resolution=self.resolution,
        )  # fmt: skip


def coarse_to_fine(
    fun: GridObjective, x0: npt.ArrayLike, bounds: Bounds, window: tuple[float, float], options: SearchOptions | None = None
) -> MinimumSearchResult:
    """A coarse look at the objective, then the paper's local search from its best point.

    The objective is evaluated in one batch on ``options.coarse_points`` x ``coarse_points`` states
    spread evenly over ``x0 ± window`` (pan, tilt half-widths in degrees, cropped to ``bounds``),
    plus ``x0``; :func:`minimum_search` then starts from the best of them with the initial step
    equal to the coarse spacing. A local search started 30° from a minimum it cannot see (a target
    near the edge of the view, a lopsided box at a limit) diverges; the coarse look finds the basin
    first, for a fixed cost (169 evaluations by default, in one call). The result counts the coarse
    evaluations in ``nfev`` and in ``n_coarse``; ``x`` is never worse than the best coarse point.
    """
    opts = options if options is not None else SearchOptions()
    lo, hi = _bounds_array(bounds)
    start = np.clip(np.asarray(x0, dtype=np.float64).reshape(-1), lo, hi)
    half = np.asarray(window, dtype=np.float64).reshape(-1)
    if half.shape != (2,) or not np.all(np.isfinite(half)) or not np.all(half > 0):
        raise ValueError(f"window must be two positive half-widths (pan, tilt) in degrees, got {window!r}")
    n = int(opts.coarse_points)
    if n == 0:
        return opts.run(fun, start, bounds)
    box_lo, box_hi = np.maximum(start - half, lo), np.minimum(start + half, hi)
    pan, tilt = np.linspace(box_lo[0], box_hi[0], n), np.linspace(box_lo[1], box_hi[1], n)
    points = np.vstack([np.column_stack([np.tile(pan, n), np.repeat(tilt, n)]), start[None, :]])
    values = _checked(fun(points), points)
    best = int(np.argmin(values))
    spacing = float(max((box_hi[0] - box_lo[0]) / (n - 1), (box_hi[1] - box_lo[1]) / (n - 1)))
    step = max(spacing, 4.0 * (opts.resolution or (bounds.resolution if isinstance(bounds, HeadLimits) else DEFAULT_RESOLUTION)))
    local = opts.run(fun, points[best], bounds, initial_step=step)
    if float(values[best]) < local.fun:  # the local search never returns worse than where it started; keep it exact
        local = replace(local, x=points[best].copy(), fun=float(values[best]))
    return replace(local, nfev=local.nfev + points.shape[0], n_coarse=int(points.shape[0]),
                   message=f"coarse look {n}x{n} over ±({half[0]:.3g}, {half[1]:.3g})°, then {local.message}")  # fmt: skip
