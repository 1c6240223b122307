#!/usr/bin/env python3
"""The consensus' least-median start: its predictions as one batched GEMM against an einsum, in one process.

    python bench/bench_consensus.py [--repeats 20]

``saccade_model.consensus`` starts its robust fit of a saccade from the affine map of the random
minimal sample (three vectors) with the least median residual, which needs every start's prediction
of every vector: ``(S, n, 2)`` from the design ``(n, 3)`` and the starts' coefficients ``(S, 3, 2)``.
The module computes them as one batched GEMM (``design @ coef``); the straightforward reference is
the same sum as an ``einsum``. Both run alternately on the learner's saccades (the rendered pairs of
``bench_learner.py``, the learner's matching options, ``ConsensusOptions().n_starts`` starts), beside
the time of the learner's whole matching of a saccade (:func:`saccade_model.guided.explained_vectors`:
the consensus, the guided look, the consensus again; two least-median starts a saccade).
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_learner import _stereo_pairs

from saccade_model.consensus import ConsensusOptions
from saccade_model.guided import DEFAULT_GUIDED, explained_vectors
from saccade_model.matching import FeatureExtractor, MatchOptions, match_saccade


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=20, help="timings of each kernel per saccade")
    a = p.parse_args(argv)
    pairs, source = _stereo_pairs()
    extractor, options = FeatureExtractor(), MatchOptions(ratio=0.6)
    views = [extractor.stereo(pair) for pair in pairs]
    rng = np.random.default_rng(0)
    n_starts = ConsensusOptions().n_starts
    ours, reference, matching, worst = [], [], [], 0.0
    for before, after in itertools.pairwise(views):
        motion = match_saccade(before, after, options=options)
        t0 = time.perf_counter()
        explained_vectors(before, after, motion, options=options, guided=DEFAULT_GUIDED)
        matching.append(time.perf_counter() - t0)
        points = motion.points
        scale = 0.5 * motion.image_size[0]
        design = np.column_stack([np.ones(len(points)), points[:, 0] / scale, points[:, 1] / scale])
        picks = np.array([rng.choice(len(points), 3, replace=False) for _ in range(n_starts)])
        coef = np.linalg.pinv(design[picks]) @ points[picks, 4:6]  # (S, 3, 2): each start's affine map
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            gemm = design @ coef
            t1 = time.perf_counter()
            summed = np.einsum("nk,skc->snc", design, coef)
            t2 = time.perf_counter()
            ours.append(t1 - t0)
            reference.append(t2 - t1)
        worst = max(worst, float(np.abs(gemm - summed).max()))
    o, r = statistics.median(ours), statistics.median(reference)
    print(f"{source}: {len(views) - 1} saccades, {n_starts} starts, {len(points)} vectors in the last")
    print(f"one camera's predictions of every start: batched GEMM {o * 1e3:.2f} ms, einsum {r * 1e3:.2f} ms ({r / o:.1f}x); max |difference| {worst:.1e} px")
    print(f"the learner's matching of a saccade (two least-median starts, each two cameras): median {statistics.median(matching) * 1e3:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
