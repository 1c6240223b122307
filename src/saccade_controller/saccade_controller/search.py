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
  local search is always a multiple of 9 (the grid points; no extra evaluation is spent on the final
  centre). The compiled search asks the model only for the points the grid before, or this grid,
  does not already hold (a shrink keeps the centre, clipped points coincide): a deterministic model
  gives those the same value.
* **Stops.** Success: the grid spacing falls below the PTU ``resolution`` or below ``xtol`` (the
  model's accuracy). Failure, with ``x`` still the best in-bounds state: ``maxiter``, ``maxfev``,
  ``OUT_OF_BOUNDS``, the box grown beyond ``max_step`` (``DIVERGED_GROWTH``), ``patience``
  iterations without progress (``NO_DECREASE``), a converged value above ``max_error``.
* **Reach.** A cone-shaped objective such as the centring error (``|A (x - x*)|``) is fitted with a
  vertex inside the box only once ``step`` is about 1.5 times the distance to ``x*``; with the
  default growth bound (90°) minima up to about 60° from the start are found, fewer near the
  bounds, where the clipped grid is lopsided.

:func:`minimum_search` evaluates the 9 points of an iteration in one call of the objective and runs
the iteration's rules (:mod:`saccade_controller._grid_rules`: the grid, the fit by a precomputed
pseudo-inverse, the move) compiled; :func:`minimum_search_loop` is the same algorithm evaluated one
point at a time with the same rules interpreted in plain Python (the paper's Matlab style), for
benchmarks and equivalence tests. Both run the same code for every update rule. :func:`coarse_to_fine` puts a coarse look at the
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

from saccade_controller._grid_rules import (
    COMPILED,
    INTERPRETED,
    N_PROGRESS,
    NOT_FINITE,
    P_BEST,
    P_CENTRE,
    P_FALLBACK,
    P_FBEST,
    P_GROW,
    P_NIT,
    P_REF_STEP,
    P_STALL,
    P_STEP,
    centring_search,
)
from saccade_core.head import HeadLimits
from saccade_core.validation import finite_state, integer, interval, number_in_range

__all__ = [
    "Bounds",
    "RELATIVE_RESOLUTION",
    "GridObjective",
    "MinimumSearchResult",
    "SearchHistory",
    "PAPER_RULES",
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

RELATIVE_RESOLUTION = 1e-4  # of the bounds' smaller side: the stop for plain bounds that carry no unit step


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
    nfev: int  # objective evaluations (grid points), 9 * nit
    success: bool  # status is CONVERGED_RESOLUTION or CONVERGED_ACCURACY
    status: SearchStatus
    message: str
    centre: FloatArray  # (2,) final box centre, degrees
    step: float  # final grid spacing, degrees
    n_fallback: int  # iterations without a positive-definite fit
    n_grow: int  # iterations that grew the box
    history: SearchHistory = field(repr=False)
    n_coarse: int = 0  # evaluations of the coarse look before the local search (included in nfev)


def _default_resolution(bounds: object, lo: FloatArray, hi: FloatArray) -> float:
    """The unit's step of ``HeadLimits``; for plain bounds ``RELATIVE_RESOLUTION`` of their smaller side."""
    if isinstance(bounds, HeadLimits):
        return float(bounds.resolution)
    return RELATIVE_RESOLUTION * float(np.min(hi - lo))


def _bounds_array(bounds: Bounds) -> tuple[FloatArray, FloatArray]:
    if isinstance(bounds, HeadLimits):
        pairs: object = ((bounds.pan_min, bounds.pan_max), (bounds.tilt_min, bounds.tilt_max))
    else:
        pairs = bounds
    rows: tuple[object, ...] = tuple(pairs) if isinstance(pairs, (tuple, list, np.ndarray)) else ()
    if len(rows) != 2:
        raise ValueError(f"bounds must be ((pan_min, pan_max), (tilt_min, tilt_max)) degrees, got {bounds!r}")
    arr = np.array([interval("pan bounds", rows[0], unit="deg"), interval("tilt bounds", rows[1], unit="deg")])

    return arr[:, 0].copy(), arr[:, 1].copy()


def _on_bound(x: tuple[float, float], lo: FloatArray, hi: FloatArray, tol: float) -> str | None:
    names = ("pan", "tilt")
    for axis in range(2):
        if x[axis] - lo[axis] <= tol:
            return f"{names[axis]} lower limit {lo[axis]:g}°"
        if hi[axis] - x[axis] <= tol:
            return f"{names[axis]} upper limit {hi[axis]:g}°"
    return None


def _search(fun: GridObjective, per_point: bool, compiled: bool, x0: npt.ArrayLike, bounds: Bounds, o: SearchOptions) -> MinimumSearchResult:
    """The search of :func:`minimum_search` and :func:`minimum_search_loop` (``o`` validated by :class:`SearchOptions`)."""
    lo, hi = _bounds_array(bounds)
    start = finite_state("x0", x0)
    resolution = _default_resolution(bounds, lo, hi) if o.resolution is None else o.resolution
    h0, xtol, max_error, shrink, grow, max_move = o.initial_step, o.xtol, o.max_error, o.shrink, o.grow, o.max_move
    h_max = 3.0 * h0 if o.max_step is None else o.max_step
    iters = o.maxiter
    fevs = 9 * iters if o.maxfev is None else o.maxfev
    stall = 0 if o.patience is None else o.patience

    first = np.clip(start, lo, hi)
    progress = np.zeros(N_PROGRESS)
    progress[[P_CENTRE, P_CENTRE + 1, P_STEP, P_BEST, P_BEST + 1, P_FBEST, P_REF_STEP]] = (first[0], first[1], h0, first[0], first[1], math.inf, h0)
    rows = min(iters, fevs // 9)  # at most this many iterations run
    boxes, points, values = np.empty((rows, 3)), np.empty((rows, 9, 2)), np.empty((rows, 9))
    actions = np.empty(rows, dtype=np.int64)
    kernel = getattr(fun, "kernel", None) if compiled and not per_point else None
    if kernel is not None:  # the objective's model is compiled too: the whole search runs compiled
        settings = np.array([shrink, grow, max_move, iters, fevs, h_max, stall, resolution, xtol], dtype=np.float64)
        status_code = int(centring_search(kernel, progress, lo, hi, settings, boxes, points, values, actions))
        if status_code == NOT_FINITE:
            n = int(progress[P_NIT])
            _checked(values[n - 1], points[n - 1])  # raises, naming the point
    else:
        rules = COMPILED if compiled else INTERPRETED
        uv = np.empty(6)
        while True:
            status_code = rules.budget(progress, iters, fevs)
            if status_code >= 0:
                break
            n = int(progress[P_NIT])
            boxes[n] = progress[P_CENTRE : P_STEP + 1]
            kind = rules.grid(progress, lo, hi, points[n], uv)
            if per_point:
                values[n] = [_checked(fun(points[n, i : i + 1]), points[n, i : i + 1])[0] for i in range(9)]
            else:
                values[n] = _checked(fun(points[n]), points[n])
            actions[n] = rules.advance(progress, points[n], values[n], uv, kind, lo, hi, shrink, grow, max_move)
            status_code = rules.verdict(progress, h_max, stall, resolution, xtol)
            if status_code >= 0:
                break
    return _result(SearchStatus(status_code), progress, lo, hi, h0, h_max, resolution, xtol, iters, fevs, max_error, (boxes, points, values, actions))


def _why(status: SearchStatus, n: int, step: float, stall: int, h0: float, h_max: float, resolution: float, xtol: float, iters: int, fevs: int) -> str:
    """Why the search stopped, in words."""
    if status == SearchStatus.MAXITER:
        return f"iteration budget maxiter={iters} spent"
    if status == SearchStatus.MAXFEV:
        return f"evaluation budget maxfev={fevs} spent ({9 * n} used)"
    if status == SearchStatus.DIVERGED_GROWTH:
        return f"diverged: box grew to step {step:.4g}° > max_step {h_max:g}°"
    if status == SearchStatus.NO_DECREASE:
        hint = "the objective is not smooth at this scale: set xtol to the model's accuracy" if step < h0 else "the fitted minimum keeps lying outside the box"
        return f"no decrease: {stall} iterations without a lower value or a smaller box (grid step {step:.3g}°); {hint}"
    if status == SearchStatus.CONVERGED_RESOLUTION:
        return f"converged: grid step {step:.3g}° below the resolution {resolution:g}°"
    return f"converged: grid step {step:.3g}° below the accuracy xtol {xtol:g}°"


def _result(
    status: SearchStatus,
    progress: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    h0: float,
    h_max: float,
    resolution: float,
    xtol: float,
    iters: int,
    fevs: int,
    max_error: float,
    log: tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.int64]],
) -> MinimumSearchResult:
    """The result object of a finished search: the status explained, the final checks, the history."""
    n, step, stall = int(progress[P_NIT]), float(progress[P_STEP]), int(progress[P_STALL])
    why = _why(status, n, step, stall, h0, h_max, resolution, xtol, iters, fevs)
    centre = progress[P_CENTRE : P_CENTRE + 2].copy()
    x, f_best = progress[P_BEST : P_BEST + 2].copy(), float(progress[P_FBEST])
    n_fallback, n_grow = int(progress[P_FALLBACK]), int(progress[P_GROW])
    if status in (SearchStatus.CONVERGED_RESOLUTION, SearchStatus.CONVERGED_ACCURACY):
        bound = _on_bound((float(centre[0]), float(centre[1])), lo, hi, resolution)
        if bound is not None:
            status, why = SearchStatus.OUT_OF_BOUNDS, f"minimum at or beyond the {bound}"
        elif f_best > max_error:
            status, why = SearchStatus.ERROR_TOO_LARGE, f"objective {f_best:.4g} above max_error {max_error:g}"
    message = f"{why}; best value {f_best:.4g} at ({x[0]:.4f}, {x[1]:.4f})° after {n} iterations, {9 * n} evaluations, {n_fallback} fallbacks, {n_grow} growths"
    boxes, points, values, actions = log
    history = SearchHistory(
        centres=boxes[:n, :2].copy(),
        steps=boxes[:n, 2].copy(),
        points=points[:n].copy(),
        values=values[:n].copy(),
        actions=actions[:n].copy(),
    )
    for arr in (history.centres, history.steps, history.points, history.values, history.actions, x, centre):
        arr.flags.writeable = False
    return MinimumSearchResult(
        x=x,
        fun=f_best,
        nit=n,
        nfev=9 * n,
        success=status in (SearchStatus.CONVERGED_RESOLUTION, SearchStatus.CONVERGED_ACCURACY),
        status=status,
        message=message,
        centre=centre,
        step=step,
        n_fallback=n_fallback,
        n_grow=n_grow,
        history=history,
    )


def _checked(values: npt.ArrayLike, points: FloatArray) -> FloatArray:
    """Objective values as a finite ``(9,)`` array; errors name the offending point."""
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (points.shape[0],):
        raise ValueError(f"objective must return shape ({points.shape[0]},) for points {points.shape}, got {arr.shape}")
    if np.isfinite(arr).all():
        return arr
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"objective returned {float(arr[i])!r} at (pan, tilt) = ({float(points[i, 0])!r}, {float(points[i, 1])!r})°")
    return arr


def minimum_search(
    fun: GridObjective, x0: npt.ArrayLike, bounds: Bounds, options: SearchOptions | None = None, *, compiled: bool = True
) -> MinimumSearchResult:
    """Minimise ``fun`` over pan-tilt states by the paper's 3x3-grid quadratic search (sec. 5.1).

    Parameters
    ----------
    fun
        ``fun(points (9, 2)) -> (9,)``: the objective on a batch of states (degrees), e.g. a
        :class:`~saccade_controller.objective.CentringObjective` (values in px). Called once per
        iteration with the whole grid; must return finite values. A centring objective on a
        compiled forward model (one with a ``kernel``, see ``CentringObjective.kernel``) is
        evaluated inside the compiled search instead, to the same values.
    x0
        Start and first box centre ``(pan, tilt)``, degrees (usually the current state); clipped
        into ``bounds``.
    bounds
        A :class:`~saccade_core.head.HeadLimits` or ``((pan_min, pan_max), (tilt_min, tilt_max))``
        degrees. States outside are never evaluated nor returned.
    options
        The search's step, stops and budgets (:class:`SearchOptions`; default ``SearchOptions()``, what a
        controller uses; :data:`PAPER_RULES` is the paper's search as sec. 5.1 gives it).
    compiled
        Run the iteration's rules compiled (numba) [True], or interpreted in Python: the same code and
        results, slower (benchmarks, debugging).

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
    return _search(fun, False, compiled, x0, bounds, options if options is not None else SearchOptions())


def minimum_search_loop(fun: GridObjective, x0: npt.ArrayLike, bounds: Bounds, options: SearchOptions | None = None) -> MinimumSearchResult:
    """:func:`minimum_search` evaluated one point at a time (``fun`` on ``(1, 2)`` arrays) with the
    iteration's rules interpreted in plain Python: the straightforward reference for benchmarks and
    equivalence tests. Same options, rules and result."""
    return _search(fun, True, False, x0, bounds, options if options is not None else SearchOptions())


@dataclass(frozen=True)
class SearchOptions:
    """The one declaration of the search's step, stops and budgets, taken by :func:`minimum_search`,
    :func:`minimum_search_loop` and :func:`coarse_to_fine`. The defaults are a controller's.

    ``initial_step`` [30°]: the first grid spacing (offsets ``-h, 0, +h``). ``resolution``: stop when
    the spacing drops below it [None: ``bounds.resolution`` of a ``HeadLimits`` (the unit's step),
    else ``RELATIVE_RESOLUTION`` of the bounds' smaller side]. ``xtol`` [0.01°]: stop earlier, below
    the model's accuracy (the result is the best evaluated grid point, so its spacing bounds the
    answer's precision: 0.01° keeps that well below the centring tolerance of 0.1°; 0: off).
    ``maxiter`` [100] and ``maxfev`` [None: ``9 * maxiter``]: the budgets (``nfev <= maxfev`` always).
    ``max_error`` [5 px]: a converged search whose best value exceeds this reports
    ``ERROR_TOO_LARGE`` (it found no state that centres the target) and is not accepted. ``max_step``
    [None: ``3 * initial_step``, 90°, half the pan range]: a box grown beyond this reports
    ``DIVERGED_GROWTH``. ``patience`` [10; None: off]: iterations in a row that neither find a lower
    value nor shrink the box below its last shrunk size before ``NO_DECREASE`` (boxes that keep
    growing, grow/shrink cycles on objectives that are not smooth at the box's scale: a learned
    model's neighbour switches). ``shrink``, ``grow``, ``max_move``: the paper's box factors (2/3,
    1.1) and largest accepted move as a fraction of the box side (1/2, per coordinate).
    ``accept_stall_below`` [1°]: a search that stalled (``NO_DECREASE``) with its spacing already
    below this and its best value within ``max_error`` has reached the accuracy of the map (the
    paper: "stopped when the accuracy of the map is reached") and is accepted; 0: off.
    ``coarse_points`` [13]: points per axis of :func:`coarse_to_fine`'s coarse look (0: off).
    """

    initial_step: float = 30.0  # degrees
    resolution: float | None = None  # degrees; None: the bounds' resolution
    xtol: float = 0.01  # degrees
    maxiter: int = 100
    maxfev: int | None = None
    max_error: float = 5.0  # px
    max_step: float | None = None  # degrees; None: 3 * initial_step
    patience: int | None = 10
    shrink: float = 2.0 / 3.0
    grow: float = 1.1
    max_move: float = 0.5
    accept_stall_below: float = 1.0  # degrees; 0: off
    coarse_points: int = 13  # per axis; 0: no coarse look

    def __post_init__(self) -> None:
        number_in_range("initial_step", self.initial_step, 0.0, math.inf, low_open=True, high_open=True)
        if self.resolution is not None:
            number_in_range("resolution", self.resolution, 0.0, math.inf, low_open=True, high_open=True)
        number_in_range("xtol", self.xtol, 0.0, math.inf, high_open=True)
        integer("maxiter", self.maxiter, 1)
        if self.maxfev is not None:
            integer("maxfev", self.maxfev, 9)
        number_in_range("max_error", self.max_error, 0.0, math.inf, low_open=True, allow_inf=True)  # inf: every converged value
        if self.max_step is not None and number_in_range("max_step", self.max_step, 0.0, math.inf, allow_inf=True) < self.initial_step:
            raise ValueError(f"max_step must be >= initial_step {self.initial_step!r}, got {self.max_step!r}")
        if self.patience is not None:
            integer("patience", self.patience, 1)
        number_in_range("shrink", self.shrink, 0.0, 1.0, low_open=True, high_open=True)
        number_in_range("grow", self.grow, 1.0, math.inf, low_open=True, high_open=True)
        number_in_range("max_move", self.max_move, 0.0, math.inf, low_open=True, high_open=True)
        number_in_range("accept_stall_below", self.accept_stall_below, 0.0, math.inf, high_open=True)
        if self.coarse_points != 0:
            integer("coarse_points", self.coarse_points, 2)

    def accepts(self, result: MinimumSearchResult) -> bool:
        """Whether ``result`` is good enough to move: converged, or stalled at the map's accuracy (see above)."""
        if result.success:
            return True
        return result.status == SearchStatus.NO_DECREASE and result.step < self.accept_stall_below and result.fun <= self.max_error

    def run(self, fun: GridObjective, x0: npt.ArrayLike, bounds: Bounds, *, initial_step: float | None = None) -> MinimumSearchResult:
        """The local search alone: :func:`minimum_search` from ``x0`` with these options (another first step if given)."""
        return minimum_search(fun, x0, bounds, self if initial_step is None else replace(self, initial_step=initial_step))


PAPER_RULES = SearchOptions(xtol=0.0, max_error=math.inf, accept_stall_below=0.0, coarse_points=0)
"""The paper's search as sec. 5.1 gives it: to the unit's resolution, every converged value accepted, no coarse look."""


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
    step = max(spacing, 4.0 * (opts.resolution or _default_resolution(bounds, lo, hi)))
    local = opts.run(fun, points[best], bounds, initial_step=step)
    if float(values[best]) < local.fun:  # the local search never returns worse than where it started; keep it exact
        local = replace(local, x=points[best].copy(), fun=float(values[best]))
    return replace(
        local,
        nfev=local.nfev + points.shape[0],
        n_coarse=int(points.shape[0]),
        message=f"coarse look {n}x{n} over ±({half[0]:.3g}, {half[1]:.3g})°, then {local.message}",
    )
