"""The compiled centring search gives the same result as the search it replaced, on the same inputs.

"Before": the iteration's rules interpreted in Python and the model evaluated by
``ForwardModel.predict`` (numpy, a k-d tree) once per grid. "Now": the whole search compiled, the
model evaluated by its compiled one-feature path. Same model (a real fit on the synthetic rig),
same centring requests; the results must agree in ``x`` (1e-9°), status, iterations and value.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))

from motion_model import synthetic_samples

from saccade_controller.objective import CentringObjective
from saccade_controller.search import PAPER_RULES, SearchOptions, coarse_to_fine, minimum_search, minimum_search_loop
from saccade_core.head import HeadLimits
from saccade_model.forward_model import ForwardModel

FloatArray = npt.NDArray[np.float64]
LIMITS = HeadLimits(-90.0, 90.0, -47.0, 31.0, 0.0129)


@pytest.fixture(scope="module", params=["auto", "none"])
def model(request: pytest.FixtureRequest) -> ForwardModel:
    inputs, outputs, _, _ = synthetic_samples(150, 60, random_state=5)
    outputs = outputs + np.random.default_rng(5).normal(0.0, 0.3, outputs.shape)
    return ForwardModel(n_prototypes=2000, n_neighbours=30, geometry=request.param, random_state=0).fit(inputs, outputs)


def _requests(n: int) -> list[tuple[FloatArray, FloatArray, FloatArray]]:
    rng = np.random.default_rng(11)
    out = []
    for _ in range(n):
        state = rng.uniform([-40.0, -30.0], [40.0, 20.0])
        p_left = rng.uniform([-280.0, -200.0], [280.0, 200.0])
        out.append((state, p_left, p_left + rng.uniform([-40.0, -3.0], [-5.0, 3.0])))
    return out


def test_compiled_search_equals_the_python_search_on_numpy_predictions(model: ForwardModel) -> None:
    repeats = 0  # points the compiled search answers from the grid before (or its own), not from the model
    for state, p_left, p_right in _requests(12):
        now_objective = CentringObjective(model, state, p_left, p_right)
        assert now_objective.kernel is not None
        now = minimum_search(now_objective, state, LIMITS, replace(PAPER_RULES, xtol=0.01))
        before = minimum_search(CentringObjective(model, state, p_left, p_right, fast=False), state, LIMITS, replace(PAPER_RULES, xtol=0.01), compiled=False)
        np.testing.assert_allclose(now.x, before.x, atol=1e-9, rtol=0)
        assert (now.status, now.nit, now.n_fallback, now.n_grow) == (before.status, before.nit, before.n_fallback, before.n_grow)
        assert now.fun == pytest.approx(before.fun, abs=1e-9)
        np.testing.assert_allclose(now.history.values, before.history.values, atol=1e-7, rtol=0)
        assert now.message == before.message
        points = now.history.points
        repeats += sum(
            any((points[n, i] == q).all() for q in [*points[n, :i], *(points[n - 1] if n else [])]) for n in range(points.shape[0]) for i in range(9)
        )
    assert repeats > 0, "no repeated grid point: the reuse of earlier values went untested"


def test_the_compiled_search_is_cached_with_the_models_code_in_its_key() -> None:
    """numba checks a cached function's own file only; the search compiles the model's code (``fast_predict``, and the
    head geometry's ``geometry_kernel`` that it compiles in turn) into itself, so their digest is part of its cache key,
    and the geometry kernel's is part of the model's: a changed model or geometry recompiles, never runs stale."""
    import hashlib

    from numba.core.registry import cpu_target

    from saccade_controller import _grid_rules
    from saccade_model import fast_predict, geometry_kernel

    def digest(*paths: str | None) -> str:
        return hashlib.sha256(b"".join(Path(str(p)).read_bytes() for p in paths)).hexdigest()

    both = digest(fast_predict.__file__, geometry_kernel.__file__)
    cells = [c.cell_contents for c in _grid_rules.centring_search.py_func.__closure__ or ()]
    assert cells == [both]
    for compiled in (fast_predict.predict_into, fast_predict._predict):
        assert [c.cell_contents for c in compiled.py_func.__closure__ or () if isinstance(c.cell_contents, str)] == [digest(geometry_kernel.__file__)]
    codegen = cpu_target.target_context.codegen()
    sig = (object,)
    keys = {_grid_rules._centring_search(d)._cache._index_key(sig, codegen) for d in (both, "another model")}
    assert len(keys) == 2
    keys = {fast_predict._compiled_predict_into(d)._cache._index_key(sig, codegen) for d in (both, "another geometry")}
    assert len(keys) == 2


KEYS = """
import hashlib
from numba.core.registry import cpu_target
from saccade_controller import _grid_rules
from saccade_model import fast_predict
codegen = cpu_target.target_context.codegen()
for compiled in (fast_predict._predict, fast_predict.predict_into, _grid_rules.centring_search):
    print(hashlib.sha256(repr(compiled._cache._index_key((object,), codegen)).encode()).hexdigest())
"""


def test_the_compiled_codes_cache_keys_are_the_same_in_every_process() -> None:
    """A cache key that holds something of one process only (a compiled function in a closure pickles with its
    per-process id) misses the cache at every start: the controller compiled ``predict_into`` again at each model
    load (2-3 s) and its cache grew by an entry each time. Two processes must key the cache alike."""
    import subprocess

    keys = [subprocess.run([sys.executable, "-c", KEYS], capture_output=True, text=True, check=True, timeout=120).stdout.split() for _ in range(2)]
    assert len(keys[0]) == 3 and keys[0] == keys[1], keys


def test_per_point_reference_and_the_controllers_coarse_to_fine_agree_too(model: ForwardModel) -> None:
    for state, p_left, p_right in _requests(3):
        loop = minimum_search_loop(CentringObjective(model, state, p_left, p_right, fast=False), state, LIMITS, replace(PAPER_RULES, xtol=0.01))
        now = minimum_search(CentringObjective(model, state, p_left, p_right), state, LIMITS, replace(PAPER_RULES, xtol=0.01))
        np.testing.assert_allclose(now.x, loop.x, atol=1e-9, rtol=0)
        assert now.status == loop.status and now.nit == loop.nit
        coarse_now = coarse_to_fine(CentringObjective(model, state, p_left, p_right), state, LIMITS, (40.0, 30.0), SearchOptions())
        coarse_before = coarse_to_fine(CentringObjective(model, state, p_left, p_right, fast=False), state, LIMITS, (40.0, 30.0), SearchOptions())
        np.testing.assert_allclose(coarse_now.x, coarse_before.x, atol=1e-9, rtol=0)
        assert coarse_now.status == coarse_before.status and coarse_now.nfev == coarse_before.nfev


def test_warming_up_the_planner_changes_no_plan(model: ForwardModel) -> None:
    from saccade_controller.planning import ModelPlanner
    from saccade_controller.targets import CentringTarget
    from saccade_core.head import HeadState

    state, left, right = _requests(1)[0]
    zeros = np.zeros(128, dtype=np.float32)
    target = CentringTarget(HeadState(float(state[0]), float(state[1])), left, right, zeros, zeros)
    cold = ModelPlanner(model).plan(target, LIMITS, (640, 480), correction=False)
    warmed = ModelPlanner(model)
    assert warmed.warm_up() >= 0.0
    warm = warmed.plan(target, LIMITS, (640, 480), correction=False)
    np.testing.assert_array_equal(warm.goal, cold.goal)
    assert (warm.accepted, warm.predicted_error) == (cold.accepted, cold.predicted_error)
