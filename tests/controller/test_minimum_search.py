"""The paper's minimum value search (sec. 5.1) on analytic objectives: convergence, budgets, divergence."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import numpy.typing as npt
import pytest

from saccade_controller.search import (
    PAPER_RULES,
    RELATIVE_RESOLUTION,
    MinimumSearchResult,
    SearchOptions,
    SearchStatus,
    SearchStep,
    coarse_to_fine,
    minimum_search,
    minimum_search_loop,
)
from saccade_core.head import HeadLimits

FloatArray = npt.NDArray[np.float64]
LIMITS = HeadLimits(pan_min=-90.0, pan_max=90.0, tilt_min=-47.0, tilt_max=31.0, resolution=0.0129)
BOUNDS = ((-90.0, 90.0), (-47.0, 31.0))


def bowl(target: tuple[float, float]) -> callable:
    """Rotated anisotropic quadratic with its minimum 3 at ``target``."""
    t = np.asarray(target)

    def f(points: FloatArray) -> FloatArray:
        d = points - t
        return 3.0 + d[:, 0] ** 2 + 2.5 * d[:, 1] ** 2 + 0.8 * d[:, 0] * d[:, 1]

    return f


def cone(target: tuple[float, float]) -> callable:
    """``|A (x - x*)|``: the shape of a centring error (px per degree), not a quadratic."""
    a = np.array([[9.1, 0.6], [-0.4, 7.8]])
    t = np.asarray(target)
    return lambda points: np.linalg.norm((points - t) @ a.T, axis=1)


def assert_in_bounds(res: MinimumSearchResult) -> None:
    assert np.all(np.isfinite(res.x)) and math.isfinite(res.fun)
    assert LIMITS.contains(float(res.x[0]), float(res.x[1])), res.x
    assert np.all(res.history.points[..., 0] >= -90.0) and np.all(res.history.points[..., 0] <= 90.0)
    assert np.all(res.history.points[..., 1] >= -47.0) and np.all(res.history.points[..., 1] <= 31.0)


@pytest.mark.parametrize("target", [(12.3, -7.1), (-44.0, 22.5), (0.004, 0.0)])
def test_quadratic_bowl_found_to_resolution_in_about_20_iterations(target: tuple[float, float]) -> None:
    res = minimum_search(bowl(target), (0.0, 0.0), LIMITS, PAPER_RULES)
    assert res.success and res.status is SearchStatus.CONVERGED_RESOLUTION, res.message
    assert np.max(np.abs(res.x - target)) < LIMITS.resolution
    assert res.step < LIMITS.resolution
    assert res.fun == pytest.approx(3.0, abs=1e-3)
    assert 15 <= res.nit <= 30 and res.nfev == 9 * res.nit  # paper: about 20 iterations, 180 evaluations


@pytest.mark.parametrize(
    ("target", "x0"), [((33.3, -20.2), (0.0, 0.0)), ((-5.0, 4.0), (10.0, -10.0)), ((70.0, 25.0), (40.0, 0.0)), ((1.0, -40.0), (-30.0, -10.0))]
)
def test_cone_shaped_centring_error_found_to_005_degrees(target: tuple[float, float], x0: tuple[float, float]) -> None:
    res = minimum_search(cone(target), x0, LIMITS, PAPER_RULES)
    assert res.success, res.message
    assert np.max(np.abs(res.x - target)) < 0.05
    assert res.fun < 0.5


def test_first_grid_is_the_papers_and_one_batched_call_per_iteration() -> None:
    calls: list[tuple[int, ...]] = []
    f = bowl((20.0, 5.0))

    def counted(points: FloatArray) -> FloatArray:
        calls.append(points.shape)
        return f(points)

    res = minimum_search(counted, (1.0, -2.0), LIMITS, PAPER_RULES)
    assert calls == [(9, 2)] * res.nit
    first = res.history.points[0]
    assert sorted({p for p in first[:, 0]}) == [-29.0, 1.0, 31.0]
    assert sorted({t for t in first[:, 1]}) == [-32.0, -2.0, 28.0]
    assert res.history.steps[0] == 30.0 and np.array_equal(res.history.centres[0], [1.0, -2.0])
    assert res.history.values.shape == (res.nit, 9) and res.history.actions.shape == (res.nit,)


def test_far_minimum_grows_the_box_first_like_fig5() -> None:
    res = minimum_search(cone((25.0, 20.0)), (-15.0, -10.0), LIMITS, PAPER_RULES)
    assert res.success, res.message
    assert res.history.actions[0] == SearchStep.GROW and res.n_grow >= 1
    grown = np.flatnonzero(res.history.actions == SearchStep.GROW)
    assert np.allclose(res.history.steps[grown + 1], 1.1 * res.history.steps[grown])
    moved = np.flatnonzero(res.history.actions == SearchStep.MOVE)[:-1]
    assert np.allclose(res.history.steps[moved + 1], res.history.steps[moved] * 2.0 / 3.0)


@pytest.mark.parametrize("maxfev", [9, 50, 100, 179])
def test_evaluation_budget_respected_in_multiples_of_9(maxfev: int) -> None:
    res = minimum_search(cone((33.3, -20.2)), (0.0, 0.0), LIMITS, replace(PAPER_RULES, maxfev=maxfev))
    assert res.nfev <= maxfev and res.nfev % 9 == 0 and res.nfev == 9 * (maxfev // 9)
    assert res.status is SearchStatus.MAXFEV and not res.success
    assert f"maxfev={maxfev}" in res.message
    assert_in_bounds(res)


def test_iteration_budget_respected() -> None:
    res = minimum_search(cone((33.3, -20.2)), (0.0, 0.0), LIMITS, replace(PAPER_RULES, maxiter=4))
    assert res.nit == 4 and res.nfev == 36 and res.status is SearchStatus.MAXITER and not res.success


def test_accuracy_stop_before_resolution() -> None:
    fine = minimum_search(bowl((10.0, 10.0)), (0.0, 0.0), LIMITS, PAPER_RULES)
    coarse = minimum_search(bowl((10.0, 10.0)), (0.0, 0.0), LIMITS, replace(PAPER_RULES, xtol=0.5))
    assert coarse.success and coarse.status is SearchStatus.CONVERGED_ACCURACY
    assert coarse.nit < fine.nit and coarse.step < 0.5
    assert np.max(np.abs(coarse.x - 10.0)) < 0.5


def test_resolution_from_head_limits_and_from_parameter() -> None:
    coarse_unit = HeadLimits(-90.0, 90.0, -47.0, 31.0, resolution=0.5)
    a = minimum_search(bowl((10.0, 10.0)), (0.0, 0.0), coarse_unit, PAPER_RULES)
    b = minimum_search(bowl((10.0, 10.0)), (0.0, 0.0), BOUNDS, PAPER_RULES)
    c = minimum_search(bowl((10.0, 10.0)), (0.0, 0.0), BOUNDS, replace(PAPER_RULES, resolution=0.5))
    assert a.step < 0.5 <= a.step * 1.5 and a.nit == c.nit < b.nit
    assert b.step < RELATIVE_RESOLUTION * 78.0  # the tilt side of BOUNDS


def test_minimum_outside_bounds_is_reported_and_x_stays_in_bounds() -> None:
    res = minimum_search(bowl((110.0, 10.0)), (70.0, 0.0), LIMITS, PAPER_RULES)
    assert res.status is SearchStatus.OUT_OF_BOUNDS and not res.success
    assert "pan upper limit 90" in res.message
    assert_in_bounds(res)
    assert res.x[0] == 90.0
    # the best in-bounds state along the limit: argmin over tilt of the bowl at pan = 90
    assert res.x[1] == pytest.approx(10.0 + 0.8 * 20.0 / 5.0, abs=0.05)


@pytest.mark.parametrize(
    ("name", "fun", "x0"),
    [
        ("plane", lambda p: 2.0 * p[:, 0] - 1.0 * p[:, 1], (0.0, 0.0)),
        ("maximum", lambda p: -((p[:, 0] - 3.0) ** 2) - (p[:, 1] + 1.0) ** 2, (3.0, -1.0)),
        ("saddle", lambda p: p[:, 0] ** 2 - 0.5 * p[:, 1] ** 2, (0.0, 0.0)),
    ],
)
def test_functions_without_a_minimum_fail_cleanly(name: str, fun: callable, x0: tuple[float, float]) -> None:
    res = minimum_search(fun, x0, LIMITS, PAPER_RULES)
    assert not res.success, f"{name}: {res.message}"
    assert res.status is SearchStatus.OUT_OF_BOUNDS
    assert res.n_fallback >= 1
    assert_in_bounds(res)
    assert res.fun < float(fun(np.array([x0]))[0])


def test_saddle_triggers_the_best_grid_point_fallback() -> None:
    res = minimum_search(lambda p: (p[:, 0] - 5.0) ** 2 - (p[:, 1] - 2.0) ** 2, (5.0, 2.0), LIMITS, PAPER_RULES)
    assert res.history.actions[0] == SearchStep.FALLBACK_MOVE
    first = res.history.points[0]
    # the two best points of the saddle grid tie at tilt 2 -/+ 30; the first in grid order wins
    assert np.array_equal(res.history.centres[1], first[1]) and first[1, 1] == -28.0
    assert res.history.steps[1] == 30.0  # a fallback move keeps the box size


def test_fallback_shrinks_in_place_when_the_centre_is_best() -> None:
    res = minimum_search(lambda p: np.zeros(p.shape[0]), (10.0, 10.0), LIMITS, PAPER_RULES)  # flat: no curvature
    assert set(res.history.actions.tolist()) == {SearchStep.FALLBACK_SHRINK}
    assert np.array_equal(res.x, [10.0, 10.0]) and res.success


def test_repeated_growth_is_divergence() -> None:
    res = minimum_search(cone((85.0, 28.0)), (-80.0, -40.0), LIMITS, replace(PAPER_RULES, max_step=35.0))
    assert res.status is SearchStatus.DIVERGED_GROWTH and not res.success
    assert "max_step 35" in res.message and res.step > 35.0
    assert_in_bounds(res)


def test_growth_without_decrease_is_reported() -> None:
    """A grid objective whose fit always points outside the box while the centre stays best."""

    def adversarial(points: FloatArray) -> FloatArray:
        c, h = points[4], points[5, 0] - points[4, 0]
        u, v = (points[:, 0] - c[0]) / h, (points[:, 1] - c[1]) / h
        return 10.0 * u + u * u + v * v - 100.0 * (u * u - 2.0 / 3.0) * (v * v - 2.0 / 3.0)

    res = minimum_search(adversarial, (0.0, 0.0), ((-170.0, 170.0), (-170.0, 170.0)), replace(PAPER_RULES, patience=3))
    assert res.status is SearchStatus.NO_DECREASE and not res.success
    assert "3 iterations without a lower value" in res.message and "outside the box" in res.message
    assert res.nit == 4 and list(res.history.actions) == [SearchStep.GROW] * 4
    assert np.array_equal(res.x, [0.0, 0.0])


def test_objective_rough_at_small_scale_stalls_or_stops_at_accuracy() -> None:
    """Like a learned model whose neighbour set switches: a cone plus steps at a 0.05° scale."""
    target = np.array([12.34, -5.67])
    smooth = cone((12.34, -5.67))

    def rough(points: FloatArray) -> FloatArray:
        q = np.round(points / 0.05)
        return smooth(points) + 0.3 * (1.0 + np.sin(1e3 * q[:, 0] + 7e2 * q[:, 1]))

    stalled = minimum_search(rough, (0.0, 0.0), LIMITS, PAPER_RULES)
    assert stalled.status is SearchStatus.NO_DECREASE and not stalled.success
    assert "not smooth at this scale" in stalled.message and stalled.nit < 60
    assert np.max(np.abs(stalled.x - target)) < 0.05
    stopped = minimum_search(rough, (0.0, 0.0), LIMITS, replace(PAPER_RULES, xtol=0.2))
    assert stopped.status is SearchStatus.CONVERGED_ACCURACY and stopped.success
    assert np.max(np.abs(stopped.x - target)) < 0.2 and stopped.nit < stalled.nit


def test_final_error_above_bound_is_a_failure() -> None:
    res = minimum_search(bowl((10.0, 10.0)), (0.0, 0.0), LIMITS, replace(PAPER_RULES, max_error=2.0))
    assert res.status is SearchStatus.ERROR_TOO_LARGE and not res.success
    assert "above max_error 2" in res.message
    assert np.max(np.abs(res.x - 10.0)) < LIMITS.resolution  # the state is still the honest best
    ok = minimum_search(bowl((10.0, 10.0)), (0.0, 0.0), LIMITS, replace(PAPER_RULES, max_error=3.5))
    assert ok.success


def test_start_outside_bounds_is_clipped() -> None:
    res = minimum_search(bowl((10.0, 0.0)), (120.0, -80.0), LIMITS, PAPER_RULES)
    assert np.array_equal(res.history.centres[0], [90.0, -47.0])
    assert res.success and np.max(np.abs(res.x - [10.0, 0.0])) < LIMITS.resolution
    assert_in_bounds(res)


def _grid_fun(points: FloatArray) -> FloatArray:
    return np.zeros(points.shape[0])


@pytest.mark.parametrize(
    ("kwargs", "quoted"),
    [
        ({"x0": (math.nan, 0.0)}, "nan"),
        ({"x0": (0.0, math.inf)}, "inf"),
        ({"x0": (1.0, 2.0, 3.0)}, "(1.0, 2.0, 3.0)"),
        ({"x0": "ab"}, "'ab'"),
        ({"bounds": ((90.0, -90.0), (-47.0, 31.0))}, "(90.0, -90.0)"),
        ({"bounds": ((-90.0, 90.0), (math.nan, 31.0))}, "nan"),
        ({"bounds": ((-90.0, 90.0),)}, "((-90.0, 90.0),)"),
        ({"maxiter": 0}, "maxiter must be an integer >= 1, got 0"),
        ({"maxiter": 2.5}, "got 2.5"),
        ({"maxfev": 8}, "maxfev must be an integer >= 9, got 8"),
        ({"maxfev": -9}, "got -9"),
        ({"initial_step": -30.0}, "initial_step must be in (0, inf), got -30.0"),
        ({"initial_step": math.nan}, "got nan"),
        ({"resolution": 0.0}, "resolution must be in (0, inf), got 0.0"),
        ({"xtol": -1.0}, "xtol must be in [0, inf), got -1.0"),
        ({"max_error": 0.0}, "got 0.0"),
        ({"max_step": 10.0}, "max_step must be >= initial_step 30.0, got 10.0"),
        ({"patience": 0}, "patience must be an integer >= 1, got 0"),
        ({"shrink": 1.5}, "shrink must be in (0, 1), got 1.5"),
        ({"grow": 0.9}, "grow must be in (1, inf), got 0.9"),
    ],
)
def test_bad_inputs_rejected_with_the_value_quoted(kwargs: dict[str, object], quoted: str) -> None:
    args: dict[str, object] = {"x0": (0.0, 0.0), "bounds": BOUNDS}
    args.update(kwargs)
    x0, bounds = args.pop("x0"), args.pop("bounds")
    for search in (minimum_search, minimum_search_loop):
        with pytest.raises(ValueError) as info:  # the options refuse a bad budget as they are made, the search bad states
            search(_grid_fun, x0, bounds, SearchOptions(**args))  # type: ignore[arg-type]
        assert quoted in str(info.value)


@pytest.mark.parametrize(
    ("result", "quoted"),
    [(lambda p: np.full(p.shape[0], np.nan), "nan at (pan, tilt)"), (lambda p: np.zeros(3), "got (3,)"), (lambda p: np.full(p.shape[0], np.inf), "inf")],
)
def test_bad_objective_values_rejected(result: callable, quoted: str) -> None:
    with pytest.raises(ValueError, match=r".*") as info:
        minimum_search(result, (0.0, 0.0), BOUNDS, PAPER_RULES)
    assert quoted in str(info.value)


@pytest.mark.parametrize(
    ("fun", "x0", "kwargs"),
    [
        (bowl((12.3, -7.1)), (0.0, 0.0), {}),
        (cone((33.3, -20.2)), (0.0, 0.0), {}),
        (cone((25.0, 20.0)), (-15.0, -10.0), {}),
        (cone((75.0, 28.0)), (-40.0, -30.0), {}),  # diverges by growth
        (cone((88.0, 30.5)), (80.0, 20.0), {}),  # clipped grids near the corner
        (bowl((110.0, 40.0)), (70.0, 20.0), {}),  # converges onto the limits
        (lambda p: np.sin(p[:, 0] / 7.0) + np.cos(p[:, 1] / 5.0) + 0.001 * p[:, 0] ** 2, (3.0, 4.0), {}),
        (lambda p: p[:, 0] ** 2 - 0.5 * p[:, 1] ** 2, (0.0, 0.0), {"maxiter": 12}),
        (cone((10.0, 10.0)), (0.0, 0.0), {"xtol": 0.3, "max_error": 0.01}),
    ],
)
def test_per_point_loop_reference_gives_the_same_result(fun: callable, x0: tuple[float, float], kwargs: dict[str, float]) -> None:
    calls: list[int] = []

    def counted(points: FloatArray) -> FloatArray:
        calls.append(points.shape[0])
        return fun(points)

    batched = minimum_search(fun, x0, LIMITS, replace(PAPER_RULES, **kwargs))  # type: ignore[arg-type]
    loop = minimum_search_loop(counted, x0, LIMITS, replace(PAPER_RULES, **kwargs))  # type: ignore[arg-type]
    assert set(calls) == {1} and len(calls) == loop.nfev
    assert (loop.status, loop.nit, loop.nfev, loop.n_fallback, loop.n_grow) == (batched.status, batched.nit, batched.nfev, batched.n_fallback, batched.n_grow)
    np.testing.assert_allclose(loop.x, batched.x, rtol=0, atol=1e-9)
    assert loop.fun == pytest.approx(batched.fun, abs=1e-9)
    np.testing.assert_allclose(loop.history.centres, batched.history.centres, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(loop.history.actions, batched.history.actions)


def test_result_is_frozen_and_read_only() -> None:
    res = minimum_search(bowl((1.0, 1.0)), (0.0, 0.0), LIMITS, PAPER_RULES)
    with pytest.raises(AttributeError):
        res.x = np.zeros(2)  # type: ignore[misc]
    with pytest.raises(ValueError):
        res.x[0] = 5.0
    assert "iterations" in res.message and str(res.nfev) in res.message


@pytest.mark.parametrize(("start", "target"), [((0.0, 0.0), (75.0, 0.0)), ((-17.0, -32.0), (-74.0, -2.0)), ((8.0, 26.0), (57.0, -47.0))])
def test_the_coarse_look_finds_minima_the_local_search_cannot_reach(start: tuple[float, float], target: tuple[float, float]) -> None:
    """Minima 60-80 deg away, one on a limit: the paper's search from +-30 deg fails (grows, or stalls), the coarse
    look over the window finds the basin first (one batch of 13 x 13 + 1 evaluations) and the search converges."""
    fun = cone(target)
    plain = minimum_search(fun, start, LIMITS, PAPER_RULES)
    assert not plain.success
    calls: list[int] = []

    def counted(points: FloatArray) -> FloatArray:
        calls.append(points.shape[0])
        return fun(points)

    res = coarse_to_fine(counted, start, LIMITS, (90.0, 80.0), SearchOptions(xtol=0.0))
    assert np.allclose(res.x, target, atol=0.02), res.message
    assert res.success or (res.status is SearchStatus.OUT_OF_BOUNDS and target[1] == LIMITS.tilt_min)
    assert res.n_coarse == 13 * 13 + 1 == calls[0] and res.nfev == sum(calls)
    assert all(c == 9 for c in calls[1:]) and "coarse look 13x13" in res.message
    assert_in_bounds(res)


def test_search_options_validate_and_accept() -> None:
    with pytest.raises(ValueError, match="coarse_points must be an integer >= 2, got 1"):
        SearchOptions(coarse_points=1)
    with pytest.raises(ValueError, match=r"xtol must be in \[0, inf\), got -1"):
        SearchOptions(xtol=-1.0)
    with pytest.raises(ValueError, match="window must be two positive half-widths"):
        coarse_to_fine(cone((0.0, 0.0)), (0.0, 0.0), LIMITS, (0.0, 10.0))
    no_look = coarse_to_fine(cone((5.0, 5.0)), (0.0, 0.0), LIMITS, (10.0, 10.0), SearchOptions(coarse_points=0))
    assert no_look.n_coarse == 0 and no_look.success
    options = SearchOptions()
    assert options.accepts(no_look)
