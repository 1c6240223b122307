"""Benchmark of the minimum search (DESIGN.md §7, issue 12): one centring search at K = 16 000, D = 40.

Three versions of the same search on the same centring requests, timed in this process:

* **ours**: :func:`minimum_search` on a :class:`CentringObjective` whose model has a compiled
  one-feature path: the whole search runs compiled (``numba``);
* **batched**: the search as it was before: the iteration's rules in Python, the model evaluated by
  ``ForwardModel.predict`` (numpy, a k-d tree) once per 3x3 grid (``fast=False, compiled=False``);
* **loop**: the straightforward reference: :func:`minimum_search_loop`, one model call per point.

It checks that ours and the batched search give identical results (``x`` to 1e-9°, the same status
and iteration count) on every request, and prints what building the compiled feature costs (once
per request, outside the search), the controller's whole plan (coarse look + search), and search
time at K = 4 000, 16 000 and 64 000 prototypes (life-long learning grows K; the local model fixed
to the one chosen at 16 000).

Samples: motion vectors of the synthetic rig in ``tests/learner`` (1 000 saccades, ~100 000 vectors).

Run: ``. tools/env.sh && python bench/bench_search.py [--trials N] [--reference-trials N] [--no-growth] [--json PATH]``
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "model"))

from motion_model import synthetic_samples  # noqa: E402

from saccade_controller.objective import CentringObjective  # noqa: E402
from saccade_controller.search import PAPER_RULES, MinimumSearchResult, SearchOptions, coarse_to_fine, minimum_search, minimum_search_loop  # noqa: E402
from saccade_core.head import HeadLimits  # noqa: E402
from saccade_model.forward_model import ForwardModel  # noqa: E402

FloatArray = npt.NDArray[np.float64]
LIMITS = HeadLimits(-90.0, 90.0, -47.0, 31.0, 0.0129)
Request = tuple[FloatArray, FloatArray, FloatArray]


def _requests(inputs: FloatArray, n: int, rng: np.random.Generator) -> list[Request]:
    """Centring requests from the samples: a feature seen at ``s(t)`` at ``p_l(t), p_r(t)``."""
    rows = rng.choice(inputs.shape[0], size=n, replace=False)
    return [(inputs[i, 0:2].copy(), inputs[i, 4:6].copy(), inputs[i, 6:8].copy()) for i in rows]


def _timed(search: Callable[[Request], MinimumSearchResult], requests: list[Request]) -> tuple[float, list[MinimumSearchResult]]:
    """Median ms of ``search`` over the requests (objectives built outside the timing), and the results."""
    times, results = [], []
    for request in requests:
        t0 = time.perf_counter()
        results.append(search(request))
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times)), results


def _objectives(model: ForwardModel, requests: list[Request], fast: bool) -> list[CentringObjective]:
    return [CentringObjective(model, s, pl, pr, fast=fast) for s, pl, pr in requests]


def _search_ms(model: ForwardModel, requests: list[Request]) -> float:
    objectives = _objectives(model, requests, True)
    by_request = dict(zip(map(id, requests), objectives, strict=True))
    minimum_search(objectives[0], requests[0][0], LIMITS, PAPER_RULES)  # warm-up (compiled code from the cache)
    ms, _ = _timed(lambda r: minimum_search(by_request[id(r)], r[0], LIMITS, PAPER_RULES), requests)
    return ms


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200, help="centring searches timed with ours")
    parser.add_argument("--reference-trials", type=int, default=40, help="of those, also timed with the batched and loop versions")
    parser.add_argument("--prototypes", type=int, default=16000)
    parser.add_argument("--neighbours", type=int, default=40)
    parser.add_argument("--saccades", type=int, default=1000, help="saccades of samples (about 100 motion vectors each)")
    parser.add_argument("--no-growth", action="store_true", help="skip the K = 4 000 / 64 000 fits")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", type=pathlib.Path, help="write the figures here")
    args = parser.parse_args()

    t0 = time.perf_counter()
    inputs, outputs, _, _ = synthetic_samples(args.saccades, 100, random_state=args.seed)
    print(f"samples: {inputs.shape[0]} motion vectors of {args.saccades} saccades ({time.perf_counter() - t0:.1f} s)")
    t0 = time.perf_counter()
    model = ForwardModel(n_prototypes=args.prototypes, n_neighbours=args.neighbours, random_state=args.seed).fit(inputs, outputs)
    geometry = "with" if model.geometry_ is not None else "without"
    print(
        f"forward model: K={model.n_prototypes_}, D={args.neighbours}, local model {model.local_model_!r} {geometry} head "
        f"geometry (fit {time.perf_counter() - t0:.1f} s)"
    )
    rng = np.random.default_rng(args.seed)
    requests = _requests(inputs, args.trials, rng)

    t0 = time.perf_counter()
    fast_objectives = _objectives(model, requests, True)
    setup_ms = 1e3 * (time.perf_counter() - t0) / len(requests)
    by_request = dict(zip(map(id, requests), fast_objectives, strict=True))
    minimum_search(fast_objectives[0], requests[0][0], LIMITS, PAPER_RULES)  # warm-up
    ours_ms, ours = _timed(lambda r: minimum_search(by_request[id(r)], r[0], LIMITS, PAPER_RULES), requests)

    n_ref = min(args.reference_trials, len(requests))
    subset = requests[:n_ref]
    slow = dict(zip(map(id, subset), _objectives(model, subset, False), strict=True))
    minimum_search(slow[id(subset[0])], subset[0][0], LIMITS, PAPER_RULES, compiled=False)
    ours_sub_ms, ours_sub = _timed(lambda r: minimum_search(by_request[id(r)], r[0], LIMITS, PAPER_RULES), subset)
    batched_ms, batched = _timed(lambda r: minimum_search(slow[id(r)], r[0], LIMITS, PAPER_RULES, compiled=False), subset)
    loop_ms, loop = _timed(lambda r: minimum_search_loop(slow[id(r)], r[0], LIMITS, PAPER_RULES), subset)
    identical = sum(np.allclose(a.x, b.x, atol=1e-9, rtol=0) and a.status == b.status and a.nit == b.nit for a, b in zip(ours_sub, batched, strict=True))
    identical_loop = sum(np.allclose(a.x, b.x, atol=1e-9, rtol=0) and a.status == b.status for a, b in zip(ours_sub, loop, strict=True))

    window = (40.0, 30.0)
    plan_ms, _ = _timed(lambda r: coarse_to_fine(CentringObjective(model, *r), r[0], LIMITS, window, SearchOptions()), requests[:n_ref])

    statuses: dict[str, int] = {}
    for r in ours:
        statuses[r.status.name] = statuses.get(r.status.name, 0) + 1
    nits = np.array([r.nit for r in ours])
    print(f"searches: {len(ours)}; statuses {statuses}; median {np.median(nits):.0f} iterations ({9 * np.median(nits):.0f} evaluations)")
    print(f"ours (compiled search and model):   median {ours_ms:.3f} ms per search  [target <= 1.0 ms, goal 0.5 ms; paper (Matlab) 500 ms]")
    print(
        f"batched (before: Python rules, numpy predict per grid): median {batched_ms:.3f} ms over {n_ref} requests; "
        f"ratio {batched_ms / ours_sub_ms:.1f}x (ours there {ours_sub_ms:.3f} ms)"
    )
    print(f"loop (reference: one predict per point): median {loop_ms:.3f} ms; ratio {loop_ms / ours_sub_ms:.1f}x")
    print(f"identical to the batched search (x to 1e-9 deg, status, iterations): {identical}/{n_ref}; to the loop: {identical_loop}/{n_ref}")
    print(
        f"outside the search, once per request: building the compiled feature {setup_ms:.3f} ms; "
        f"the controller's plan (feature + 13x13 coarse look + search) median {plan_ms:.3f} ms"
    )

    by_k: dict[str, float] = {str(model.n_prototypes_): ours_ms}
    if not args.no_growth:
        for k in (4000, 64000):
            if k > inputs.shape[0]:
                print(f"K={k}: skipped (only {inputs.shape[0]} samples)")
                continue
            t0 = time.perf_counter()
            other = ForwardModel(
                n_prototypes=k,
                n_neighbours=args.neighbours,
                local_model=model.local_model_,
                geometry="fit" if model.geometry_ is not None else "none",
                random_state=args.seed,
            ).fit(inputs, outputs)
            fit_s = time.perf_counter() - t0
            by_k[str(k)] = _search_ms(other, requests)
            print(f"K={k}: median {by_k[str(k)]:.3f} ms per search (fit {fit_s:.1f} s)")
        if "64000" in by_k:
            print(f"growth 16000 -> 64000: {by_k['64000'] / by_k[str(model.n_prototypes_)]:.2f}x  [target <= 1.5x]")
    figures = {
        "search_median_ms": ours_ms,
        "batched_median_ms": batched_ms,
        "loop_median_ms": loop_ms,
        "ratio_batched": batched_ms / ours_sub_ms,
        "ratio_loop": loop_ms / ours_sub_ms,
        "identical": identical,
        "reference_trials": n_ref,
        "setup_median_ms": setup_ms,
        "plan_median_ms": plan_ms,
        "search_ms_by_K": dict(sorted(by_k.items(), key=lambda kv: int(kv[0]))),
        "median_iterations": float(np.median(nits)),
        "statuses": statuses,
        "local_model": model.local_model_,
        "geometry": model.geometry_ is not None,
    }
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"figures written to {args.json}")


if __name__ == "__main__":
    main()
