"""Benchmarks of the learning core (DESIGN.md §7): K-means prototypes, forward-model queries, SIFT + matching.

Prints medians of repeated runs, all measured in this one process:

* K-means, K = 16 000 on ~30 000 12-D samples: the kd-tree Lloyd iterations and scikit-learn's
  ``KMeans(algorithm="lloyd")`` from the same start (target <= 10 s);
* forward-model queries per second at K = 16 000, D = 40, batched (target >= 50 000/s), and the ratio
  to the per-query loop reference of the same maths (measured on a subset);
* the head geometry (``saccade_model.head_geometry``): one evaluation of the model on 4 000 motion vectors,
  compiled (``geometry_kernel``) and in the vectorised numpy reference of the same formulas
  (``tests/learner/geometry_reference.py``), their ratio and largest difference, and one whole fit;
* SIFT per 640x480 image and SIFT + matching per saccade (target <= 250 ms), on simulator images
  when ``saccade_sim`` is available, else on warped ``skimage.data`` photographs; and the learner's
  matching of a saccade after SIFT (Lowe's 0.6 and the consensus), without and with the guided look
  (:func:`saccade_model.guided.explained_vectors`), its time and vectors.

Samples for the forward model come from the synthetic rig of ``tests/learner/motion_model.py``
(pinhole + barrel distortion, cameras off the rotation axes, 1.5-6 m points).

``--scale`` instead trains the forward model the way the learner's ``train`` service does
(:func:`saccade_model.training.train_forward_model`, K = 16 000, D = 40) on 300, 3 000 and 10 000
saccades of synthetic samples (about 400 motion vectors each, like a live saccade), each size in its
own process so that its peak resident memory is its own (targets for 10 000 saccades, about 4 M
motion vectors: <= 60 s and <= 4 GB).

Usage: ``python bench/bench_learner.py [--repeats N] [--skip-sklearn]``,
``python bench/bench_learner.py --scale [--sizes 300 3000 10000] [--json PATH]``
"""

from __future__ import annotations

import argparse
import itertools
import json
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "model"))

from geometry_reference import reference_predict
from motion_model import synthetic_samples

from saccade_core.head import HeadState, StereoPair
from saccade_model.forward_model import ForwardModel
from saccade_model.guided import DEFAULT_GUIDED, explained_vectors
from saccade_model.head_geometry import HeadGeometry
from saccade_model.matching import FeatureExtractor, MatchOptions, match_saccade
from saccade_model.prototypes import kmeans_prototypes
from saccade_model.samples import SaccadeRecord, SampleSet
from saccade_model.training import train_forward_model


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
    print(
        f"kmeans sklearn  K=16000 N={len(joint)}: median {ref_seconds:.3f} s ({ref.message}; inertia {ref.inertia:.6g}; "
        f"identical labels: {same}); kdtree is {ref_seconds / seconds:.1f}x faster"
    )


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
            print(
                f"predict {local_model:7s} n_jobs={n_jobs:2d}: {len(queries) / seconds:9.0f} queries/s "
                f"(median of {repeats}, {len(queries)} queries; held-out RMS {np.round(rms, 2)} px)"
            )
        model.n_jobs = -1
        loop_seconds, loop = _median_time(lambda: model._predict_reference(subset), 1)  # noqa: SLF001
        batched = model.predict(subset)
        batched_rate = len(queries) / _median_time(lambda: model.predict(queries), repeats)[0]
        loop_rate = len(subset) / loop_seconds
        print(
            f"  per-query loop reference: {loop_rate:9.0f} queries/s; batched/loop speed ratio {batched_rate / loop_rate:.1f}x; "
            f"max |batched - loop| {np.abs(batched - loop).max():.2e} px"
        )
    no_motion = np.sqrt(np.mean((queries[:, 4:] - truth) ** 2, axis=0))
    print(f"  'no motion' predictor RMS {np.round(no_motion, 2)} px")
    model.local_model = "affine"
    small = queries[:9]
    seconds, _ = _median_time(lambda: model.predict(small), 200)
    print(f"predict latency for one 3x3 search grid (9 queries): {seconds * 1e6:.0f} us")


def bench_geometry(repeats: int) -> None:
    inputs, outputs, _, _ = synthetic_samples(40, per_saccade=100, random_state=3)
    fit_seconds, geometry = _median_time(lambda: HeadGeometry(random_state=0).fit(inputs, outputs), 1)
    result = geometry.fit_result_
    print(
        f"head geometry fit on {len(inputs)} motion vectors: {fit_seconds:.2f} s ({result.nit} least-squares fits, {result.nfev} "
        f"residual evaluations besides the Jacobians; RMS {result.rms_px:.3f} px on {result.n_inliers} inliers)"
    )
    batch = inputs[:4000]
    ours_s, ours = _median_time(lambda: geometry._predict(geometry.params_, batch), 10 * repeats)  # noqa: SLF001
    numpy_s, reference = _median_time(lambda: reference_predict(geometry, geometry.params_, batch), 10 * repeats)
    print(
        f"  one evaluation on {len(batch)} vectors: compiled {ours_s * 1e3:.2f} ms, numpy reference {numpy_s * 1e3:.2f} ms "
        f"({numpy_s / ours_s:.1f}x); max |compiled - numpy| {np.abs(ours - reference).max():.1e} px"
    )


def _stereo_pairs() -> tuple[list[StereoPair], str]:
    try:
        from saccade_sim.head import SimulatedHead  # noqa: PLC0415
    except ImportError:
        SimulatedHead = None  # noqa: N806
    if SimulatedHead is not None:
        head = SimulatedHead("bumblebee_ptu_d46", "lab", seed=0)
        pairs = []
        for target in ((0.0, 0.0), (15.0, -8.0), (-5.0, 6.0), (12.0, 12.0), (-10.0, -4.0), (8.0, -12.0)):
            head.move_to(*target)
            pairs.append(head.capture())
        return pairs, "SimulatedHead 'lab' scene"
    from warped_views import mosaic, view, view_homography  # noqa: PLC0415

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
    print(
        f"SIFT + matching per saccade (2 new images + 3 matchings; the before pair is reused): "
        f"median {statistics.median(steady) * 1e3:.1f} ms; median {statistics.median(counts):.0f} motion vectors"
    )
    print(f"SIFT + matching per saccade, nothing reused (4 images + 4 matchings): median {statistics.median(cold) * 1e3:.1f} ms")
    learner = MatchOptions(ratio=0.6)  # the learner's matching, then its consensus, alone and with the guided look
    views = [extractor.stereo(pair) for pair in pairs]
    for name, guided in (("unique matches + consensus", None), ("+ guided look + consensus again (the learner's default)", DEFAULT_GUIDED)):
        seconds, vectors = [], []
        for _ in range(repeats):
            for before, after in itertools.pairwise(views):
                before.memo.clear()
                after.memo.clear()
                start = time.perf_counter()
                kept, _ = explained_vectors(before, after, match_saccade(before, after, options=learner), options=learner, guided=guided)
                seconds.append(time.perf_counter() - start)
                vectors.append(len(kept))
        print(f"the learner's matching of a saccade, {name}: median {statistics.median(seconds) * 1e3:.1f} ms, {statistics.median(vectors):.0f} vectors")


def synthetic_sample_set(n_saccades: int, per_saccade: int, random_state: int) -> SampleSet:
    """A sample set of ``n_saccades`` random-walk saccades of the synthetic rig, 0.3 px noise on every coordinate."""
    inputs, outputs, index, states = synthetic_samples(n_saccades, per_saccade=per_saccade, random_state=random_state)
    noise = np.random.default_rng(random_state + 1).normal(0.0, 0.3, (inputs.shape[0], 8))  # SIFT-like 0.3 px localisation
    inputs[:, 4:] += noise[:, :4]
    outputs += noise[:, 4:]
    starts = np.searchsorted(index, np.arange(n_saccades + 1))
    records = []
    for k in range(n_saccades):
        rows = slice(starts[k], starts[k + 1])
        records.append(SaccadeRecord(start=states[k], end=states[k + 1], points=np.hstack([inputs[rows, 4:], outputs[rows]]), stamp=float(k)))
    return SampleSet(records)


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kilobytes on Linux


def scale_one(n_saccades: int, per_saccade: int) -> dict[str, float]:
    """Train on ``n_saccades`` synthetic saccades in this process; the figures of one row of the table."""
    start = time.perf_counter()
    samples = synthetic_sample_set(n_saccades, per_saccade, random_state=0)
    made = time.perf_counter() - start
    rss_before = _peak_rss_mb()
    start = time.perf_counter()
    result = train_forward_model(samples, n_prototypes=16000, n_neighbours=40, random_state=1)
    seconds = time.perf_counter() - start
    return {
        "saccades": n_saccades,
        "motion_vectors": samples.n_samples,
        "train_s": seconds,
        "samples_s": made,
        "peak_rss_mb": _peak_rss_mb(),
        "rss_before_train_mb": rss_before,
        "heldout_rms_px": result.heldout_rms,
        "prototypes": result.model.n_prototypes_,
    }


def bench_scale(sizes: list[int], per_saccade: int, json_path: Path | None) -> None:
    rows = []
    for n in sizes:
        out = subprocess.run([sys.executable, __file__, "--scale-one", str(n), "--per-saccade", str(per_saccade)], check=True, capture_output=True, text=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print("training the forward model (train service: K = 16 000, D = 40, 10 % held out), one process per size")
    print(f"{'saccades':>9} {'vectors':>10} {'train s':>8} {'peak RSS MB':>12} {'held-out RMS px':>16}")
    for r in rows:
        print(f"{r['saccades']:9d} {r['motion_vectors']:10d} {r['train_s']:8.1f} {r['peak_rss_mb']:12.0f} {r['heldout_rms_px']:16.3f}")
    last = rows[-1]
    print(f"largest: {last['train_s']:.1f} s [target <= 60 s], {last['peak_rss_mb'] / 1024:.2f} GB peak [target <= 4 GB]")
    if json_path is not None:
        figures = {
            "train_s_by_saccades": {str(r["saccades"]): r["train_s"] for r in rows},
            "peak_rss_mb_by_saccades": {str(r["saccades"]): r["peak_rss_mb"] for r in rows},
            "motion_vectors_by_saccades": {str(r["saccades"]): r["motion_vectors"] for r in rows},
            "heldout_rms_px_by_saccades": {str(r["saccades"]): r["heldout_rms_px"] for r in rows},
        }
        json_path.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"figures written to {json_path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--skip-sklearn", action="store_true", help="skip the (slow) scikit-learn K-means reference")
    parser.add_argument("--scale", action="store_true", help="the training time / peak memory table instead")
    parser.add_argument("--sizes", type=int, nargs="+", default=[300, 3000, 10000], help="saccades per row of --scale")
    parser.add_argument("--per-saccade", type=int, default=400, help="motion vectors per synthetic saccade (--scale)")
    parser.add_argument("--scale-one", type=int, help=argparse.SUPPRESS)  # one row, in a child process
    parser.add_argument("--json", type=Path, help="write the --scale figures here")
    args = parser.parse_args()
    if args.scale_one is not None:
        print(json.dumps(scale_one(args.scale_one, args.per_saccade)))
        return
    if args.scale:
        bench_scale(args.sizes, args.per_saccade, args.json)
        return
    bench_kmeans(args.repeats, args.skip_sklearn)
    bench_forward_model(args.repeats)
    bench_geometry(args.repeats)
    bench_matching(args.repeats)


if __name__ == "__main__":
    main()
