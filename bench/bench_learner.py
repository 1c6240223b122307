"""Benchmarks of the learning core (DESIGN.md §7): K-means prototypes, forward-model queries, SIFT + matching.

Prints medians of repeated runs, all measured in this one process:

* K-means, K = 16 000 on ~30 000 12-D samples: the kd-tree Lloyd iterations and scikit-learn's
  ``KMeans(algorithm="lloyd")`` from the same start (target <= 10 s);
* forward-model queries per second at K = 16 000, D = 40, batched (target >= 50 000/s), and the ratio
  to the per-query loop reference of the same maths (measured on a subset);
* SIFT per 640x480 image and SIFT + matching per saccade (target <= 250 ms), on simulator images
  when ``saccade_sim`` is available, else on warped ``skimage.data`` photographs.

Samples for the forward model come from the synthetic rig of ``tests/learner/motion_model.py``
(pinhole + barrel distortion, cameras off the rotation axes, 1.5-6 m points).

Usage: ``python bench/bench_learner.py [--repeats N] [--skip-sklearn]``
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "learner"))

from motion_model import synthetic_samples
from saccade_learner.forward_model import ForwardModel
from saccade_learner.head import HeadState, StereoPair
from saccade_learner.matching import FeatureExtractor, match_saccade
from saccade_learner.prototypes import kmeans_prototypes


def _median_time(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def bench_kmeans(repeats: int, skip_sklearn: bool) -> None:
    inputs, outputs, _, _ = synthetic_samples(300, per_saccade=100, random_state=0)
    joint = np.hstack([inputs, outputs])
    seconds, result = _median_time(lambda: kmeans_prototypes(joint, 16000, random_state=1), repeats)
    print(f"kmeans kdtree   K=16000 N={len(joint)}: median {seconds:.3f} s over {repeats} ({result.message}; inertia {result.inertia:.6g})")
    if skip_sklearn:
        return
    ref_seconds, ref = _median_time(lambda: kmeans_prototypes(joint, 16000, method="sklearn", random_state=1), max(1, repeats // 2))
    same = np.array_equal(ref.labels, result.labels)
    print(f"kmeans sklearn  K=16000 N={len(joint)}: median {ref_seconds:.3f} s ({ref.message}; inertia {ref.inertia:.6g}; "
          f"identical labels: {same}); kdtree is {ref_seconds / seconds:.1f}x faster")  # fmt: skip


def bench_forward_model(repeats: int) -> None:
    inputs, outputs, _, _ = synthetic_samples(300, per_saccade=100, random_state=0)
    queries, truth, _, _ = synthetic_samples(520, per_saccade=100, random_state=1)
    queries, truth = queries[:50000], truth[:50000]
    fit_seconds, model = _median_time(lambda: ForwardModel(n_prototypes=16000, n_neighbours=40, random_state=2).fit(inputs, outputs), 1)
    print(f"forward model fit (K-means + tree) on {len(inputs)} samples: {fit_seconds:.3f} s")
    subset = queries[:2000]  # for the per-query loop reference
    for local_model in ("affine", "linear", "average"):
        model.local_model = local_model
        for n_jobs in (-1, 1):
            model.n_jobs = n_jobs
            seconds, predicted = _median_time(lambda: model.predict(queries), repeats)
            rms = np.sqrt(np.mean((predicted - truth) ** 2, axis=0))
            print(f"predict {local_model:7s} n_jobs={n_jobs:2d}: {len(queries) / seconds:9.0f} queries/s "
                  f"(median of {repeats}, {len(queries)} queries; held-out RMS {np.round(rms, 2)} px)")  # fmt: skip
        model.n_jobs = -1
        loop_seconds, loop = _median_time(lambda: model._predict_reference(subset), 1)
        batched = model.predict(subset)
        batched_rate = len(queries) / _median_time(lambda: model.predict(queries), repeats)[0]
        loop_rate = len(subset) / loop_seconds
        print(f"  per-query loop reference: {loop_rate:9.0f} queries/s; batched/loop speed ratio {batched_rate / loop_rate:.1f}x; "
              f"max |batched - loop| {np.abs(batched - loop).max():.2e} px")  # fmt: skip
    no_motion = np.sqrt(np.mean((queries[:, 4:] - truth) ** 2, axis=0))
    print(f"  'no motion' predictor RMS {np.round(no_motion, 2)} px")
    model.local_model = "affine"
    small = queries[:9]
    seconds, _ = _median_time(lambda: model.predict(small), 200)
    print(f"predict latency for one 3x3 search grid (9 queries): {seconds * 1e6:.0f} us")


def _stereo_pairs() -> tuple[list[StereoPair], str]:
    try:
        from saccade_sim.head import SimulatedHead
    except ImportError:
        SimulatedHead = None  # noqa: N806
    if SimulatedHead is not None:
        head = SimulatedHead("bumblebee_ptu_d46", "lab", seed=0)
        pairs = []
        for target in ((0.0, 0.0), (15.0, -8.0), (-5.0, 6.0), (12.0, 12.0), (-10.0, -4.0), (8.0, -12.0)):
            head.move_to(*target)
            pairs.append(head.capture())
        return pairs, "SimulatedHead 'lab' scene"
    from warped_views import mosaic, view, view_homography

    rng = np.random.default_rng(0)
    scene = mosaic()
    pairs = []
    for t, (dx, dy) in enumerate(((300, 350), (400, 420), (350, 300), (450, 380), (320, 400), (380, 330))):
        left = view(scene, view_homography(dx, dy), 2.0, rng)
        right = view(scene, view_homography(dx + 30, dy + 2, angle_deg=1.5), 2.0, rng)
        pairs.append(StereoPair(left, right, float(t), HeadState(0.1 * dx, 0.1 * dy)))
    return pairs, "warped skimage.data photographs"


def bench_matching(repeats: int) -> None:
    pairs, source = _stereo_pairs()
    extractor = FeatureExtractor()
    image_seconds, features = _median_time(lambda: extractor(pairs[0].left), repeats * 2)
    print(f"SIFT per 640x480 image ({source}): median {image_seconds * 1e3:.1f} ms ({len(features)} keypoints)")
    steady, cold, counts = [], [], []
    for _ in range(repeats):
        before = extractor.stereo(pairs[0])
        before.stereo_matches()
        for previous, pair in itertools.pairwise(pairs):
            start = time.perf_counter()
            after = extractor.stereo(pair)  # two new images; the before pair and its stereo matches are reused
            mv = match_saccade(before, after)
            steady.append(time.perf_counter() - start)
            counts.append(len(mv))
            start = time.perf_counter()
            match_saccade(extractor.stereo(previous), extractor.stereo(pair))  # 4 SIFT + 4 matchings
            cold.append(time.perf_counter() - start)
            before = after
    print(f"SIFT + matching per saccade (2 new images + 3 matchings; the before pair is reused): "
          f"median {statistics.median(steady) * 1e3:.1f} ms; median {statistics.median(counts):.0f} motion vectors")  # fmt: skip
    print(f"SIFT + matching per saccade, nothing reused (4 images + 4 matchings): median {statistics.median(cold) * 1e3:.1f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--skip-sklearn", action="store_true", help="skip the (slow) scikit-learn K-means reference")
    args = parser.parse_args()
    bench_kmeans(args.repeats, args.skip_sklearn)
    bench_forward_model(args.repeats)
    bench_matching(args.repeats)


if __name__ == "__main__":
    main()
