"""Benchmark of the minimum search (DESIGN.md §7): one centring search at K = 16 000, D = 40.

Prints the median time of one search with the 9 grid points of an iteration evaluated as one batch
(:func:`minimum_search`, target <= 2 ms; the paper's Matlab search took 500 ms), the median of the
straightforward per-point loop of the same algorithm (:func:`minimum_search_loop`), and their
ratio, all measured in this process on the same centring trials.

The forward model is ``saccade_learner.forward_model.ForwardModel`` when that module can be built
here; otherwise a stand-in of the same cost (kd-tree over K prototypes, D neighbours, eq. 8 kernel
scale, local affine weighted least squares centred at the query) and the output says so.
Samples: ~30 000 motion vectors of 300 saccades of the synthetic rig in ``tests/learner``.

Run: ``. tools/env.sh && python bench/bench_search.py [--trials N] [--loop-trials N]``
"""

from __future__ import annotations

import argparse
import importlib
import pathlib
import sys
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "learner"))

from motion_model import synthetic_samples  # noqa: E402

from saccade_controller.objective import CentringObjective, ForwardPredictor  # noqa: E402
from saccade_controller.search import MinimumSearchResult, minimum_search, minimum_search_loop  # noqa: E402
from saccade_learner.head import HeadLimits  # noqa: E402

FloatArray = npt.NDArray[np.float64]
LIMITS = HeadLimits(-90.0, 90.0, -47.0, 31.0, 0.0129)


class StandInForwardModel:
    """Locally weighted affine regression (paper eqs. 6-9) over ``prototypes``: same cost as the real one."""

    def __init__(self, inputs: FloatArray, outputs: FloatArray, neighbours: int = 40, r: float = 1.0) -> None:
        self._tree = cKDTree(inputs)
        self._inputs, self._outputs = inputs, outputs
        self._d, self._r = neighbours, r

    def predict(self, inputs: FloatArray) -> FloatArray:
        dist, idx = self._tree.query(inputs, k=self._d)
        sigma = self._r * dist[:, : self._d // 2].mean(axis=1, keepdims=True)
        w = np.exp(-0.5 * (dist / np.maximum(sigma, 1e-12)) ** 2)
        x = np.concatenate([np.ones(idx.shape + (1,)), self._inputs[idx] - inputs[:, None, :]], axis=2)
        xw = x * w[..., None]
        gram = np.einsum("mdi,mdj->mij", xw, x) + 1e-9 * np.eye(x.shape[2])
        rhs = np.einsum("mdi,mdo->mio", xw, self._outputs[idx])
        return np.linalg.solve(gram, rhs)[:, 0, :]


def _real_model(inputs: FloatArray, outputs: FloatArray, k: int, d: int, seed: int) -> tuple[ForwardPredictor | None, str]:
    """The project's ForwardModel fitted on the samples, or ``None`` and why not."""
    try:
        module = importlib.import_module("saccade_learner.forward_model")
    except ImportError as exc:
        return None, f"saccade_learner.forward_model not importable ({exc})"
    cls = getattr(module, "ForwardModel", None)
    if cls is None:
        return None, "saccade_learner.forward_model has no ForwardModel"
    try:
        model = cls(n_prototypes=k, n_neighbours=d, random_state=seed).fit(inputs, outputs)
    except (TypeError, ValueError) as exc:  # an interface this bench does not know, or a fit that fails
        return None, f"ForwardModel present but not built by this bench: {exc}"
    if not callable(getattr(model, "predict", None)):
        return None, "ForwardModel.fit did not return a model with predict"
    return model, "saccade_learner.forward_model.ForwardModel"


def _median_ms(search: Callable[..., MinimumSearchResult], objectives: list[CentringObjective], starts: FloatArray) -> tuple[float, list[MinimumSearchResult]]:
    times, results = [], []
    for obj, x0 in zip(objectives, starts, strict=True):
        t0 = time.perf_counter()
        results.append(search(obj, x0, LIMITS))
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times)), results


def _median_seconds(call: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200, help="centring searches timed (batched)")
    parser.add_argument("--loop-trials", type=int, default=40, help="of those, also timed with the per-point loop")
    parser.add_argument("--prototypes", type=int, default=16000)
    parser.add_argument("--neighbours", type=int, default=40)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    t0 = time.perf_counter()
    inputs, outputs, _, _ = synthetic_samples(300, 100, random_state=args.seed)
    print(f"samples: {inputs.shape[0]} motion vectors of 300 saccades ({time.perf_counter() - t0:.1f} s)")
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    model, source = _real_model(inputs, outputs, args.prototypes, args.neighbours, args.seed)
    fit_s = time.perf_counter() - t0
    if model is None:
        print(f"forward model: STAND-IN of the same cost (K={args.prototypes} random samples, D={args.neighbours}); reason: {source}")
        keep = rng.choice(inputs.shape[0], size=min(args.prototypes, inputs.shape[0]), replace=False)
        model = StandInForwardModel(inputs[keep], outputs[keep], args.neighbours)
    else:
        print(f"forward model: {source}, K={args.prototypes}, D={args.neighbours} (fit {fit_s:.1f} s)")

    trials = rng.choice(inputs.shape[0], size=args.trials, replace=False)
    objectives = [CentringObjective(model, inputs[i, 0:2], inputs[i, 4:6], inputs[i, 6:8]) for i in trials]
    starts = inputs[trials, 0:2]
    minimum_search(objectives[0], starts[0], LIMITS)  # warm-up (tree caches, BLAS threads)

    batched_ms, batched = _median_ms(minimum_search, objectives, starts)
    n_loop = min(args.loop_trials, args.trials)
    sub_batched_ms, sub_batched = _median_ms(minimum_search, objectives[:n_loop], starts[:n_loop])
    loop_ms, loop = _median_ms(minimum_search_loop, objectives[:n_loop], starts[:n_loop])
    same = sum(np.allclose(a.x, b.x, atol=1e-9, rtol=0) and a.status == b.status for a, b in zip(sub_batched, loop, strict=True))

    grid = np.column_stack([np.tile([-30.0, 0.0, 30.0], 3), np.repeat([-30.0, 0.0, 30.0], 3)]) + starts[0]
    predict_us = 1e6 * _median_seconds(lambda: objectives[0](grid), 500)
    bowl_target = starts[0] + 5.0
    overhead_us = 1e6 * _median_seconds(lambda: minimum_search(lambda p: np.sum((p - bowl_target) ** 2, axis=1), starts[0], LIMITS), 200)

    ok = [r for r in batched if r.success]
    nits = np.array([r.nit for r in batched])
    statuses: dict[str, int] = {}
    for r in batched:
        statuses[r.status.name] = statuses.get(r.status.name, 0) + 1
    print(f"searches: {len(batched)}; statuses {statuses}; median {np.median(nits):.0f} iterations, {9 * np.median(nits):.0f} evaluations")
    if ok:
        print(f"median predicted centring error at the found state: {np.median([r.fun for r in ok]):.3f} px")
    print(f"batched search (9 points per predict call): median {batched_ms:.3f} ms per search  [target <= 2 ms; paper (Matlab): 500 ms]")
    print(f"per-point loop search (1 point per call, loop fit): median {loop_ms:.3f} ms per search over {n_loop} trials")
    print(f"ratio loop / batched on the same {n_loop} trials: {loop_ms / sub_batched_ms:.1f}x (batched median there {sub_batched_ms:.3f} ms)")
    print(
        f"split: one objective call on 9 points (model.predict) median {predict_us:.0f} us, x {np.median(nits):.0f} iterations = "
        f"{predict_us * np.median(nits) / 1e3:.2f} ms; search bookkeeping alone (analytic bowl, 20 iterations) {overhead_us:.0f} us"
    )
    print(f"loop and batched results identical (x to 1e-9, same status): {same}/{n_loop}")


if __name__ == "__main__":
    main()
