#!/usr/bin/env python3
"""Exploration's feature detector: SIFT (the paper's, the default) beside the cheaper ones OpenCV ships, on one CPU.

    python bench/bench_detectors.py [--saccades 20] [--json PATH]

An exploration of ``--saccades`` on the simulated head (the ``lab`` scene, the default rig); for every
saccade each detector describes the pairs before and after it and the project's matching
(:func:`saccade_model.matching.match_saccade`: mutual best matches in all four pairings, Lowe's
ratio) makes its motion vectors, scored against the simulator's ground truth (the 3-D point behind
each left pixel before the saccade, projected after it). Binary descriptors (ORB) are unpacked to
bits, so the L2 distance the matching uses is the square root of their Hamming distance (the same
order); their ratio test is given on that distance. Per detector: CPU seconds per image
(``time.process_time``, OpenCV's threads included), motion vectors per saccade, the share more than
2 px from the truth (false matches) and the RMS of the rest (px; the forward model's accuracy rests on
it). AKAZE and BRISK are not in OpenCV 5's main modules (``opencv-python-headless`` 5.1 ships them
in contrib only), so they are not measured; no GPU path is measured here (OpenCV's wheel has no CUDA).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.head import StereoPair
from saccade_learner.exploration import ExplorationPlanner
from saccade_model.matching import FeatureExtractor, Features, MatchOptions, StereoFeatures, match_saccade
from saccade_sim.head import SimulatedHead

Detect = Callable[[npt.NDArray[np.uint8]], Features]


def orb(n_features: int) -> Detect:
    """ORB with ``n_features`` keypoints, its 256-bit descriptors unpacked to 0/1 floats."""
    detector = cv2.ORB_create(nfeatures=n_features)  # type: ignore[attr-defined]

    def detect(image: npt.NDArray[np.uint8]) -> Features:
        keypoints, descriptors = detector.detectAndCompute(image, None)
        n = len(keypoints)
        bits = np.unpackbits(descriptors, axis=1).astype(np.float32) if n else np.empty((0, 256), np.float32)
        return Features(
            xy=np.array([k.pt for k in keypoints], dtype=np.float64).reshape(n, 2),
            descriptors=bits,
            sizes=np.array([k.size for k in keypoints], dtype=np.float64),
            angles=np.array([k.angle for k in keypoints]),
            image_size=(int(image.shape[1]), int(image.shape[0])),
        )

    return detect


def detectors() -> dict[str, tuple[Detect, MatchOptions]]:
    sift = FeatureExtractor()
    return {
        "SIFT (default), ratio 0.6": (sift, MatchOptions(ratio=0.6)),
        "ORB 3000, ratio 0.8": (orb(3000), MatchOptions(ratio=0.8)),
        "ORB 3000, ratio 0.9": (orb(3000), MatchOptions(ratio=0.9)),
        "ORB 6000, ratio 0.8": (orb(6000), MatchOptions(ratio=0.8)),
    }


def pairs(n: int, seed: int) -> tuple[SimulatedHead, list[tuple[StereoPair, StereoPair]]]:
    """``n`` saccades of an exploration (eqs. 4-5) on the simulated head: the pairs before and after each."""
    head = SimulatedHead(scene="lab", seed=seed)
    planner = ExplorationPlanner(head.limits, random_state=seed)
    visited = [head.state().as_array()]
    before = head.capture()
    out = []
    for _ in range(n):
        head.move_to(*planner.next_state(visited[-1], np.array(visited)))
        visited.append(head.state().as_array())
        after = head.capture()
        out.append((before, after))
        before = after
    return head, out


def score(head: SimulatedHead, detect: Detect, options: MatchOptions, saccades: list[tuple[StereoPair, StereoPair]]) -> dict[str, Any]:
    cpu, vectors, errors = [], [], []
    for before, after in saccades:
        features = []
        for pair in (before, after):
            sides = []
            for image in (pair.left, pair.right):
                t0 = time.process_time()
                sides.append(detect(image))
                cpu.append(time.process_time() - t0)
            features.append(StereoFeatures(sides[0], sides[1], pair.state, pair.stamp))
        motion = match_saccade(features[0], features[1], options=options)
        vectors.append(len(motion))
        if len(motion):
            world = head.ground_truth.backproject(0, motion.left_before, before.state, centred=True)
            truth, _ = head.ground_truth.project(world, after.state, centred=True)
            errors.append(np.hypot(*(np.asarray(truth) - motion.left_after).T))
    e = np.concatenate(errors) if errors else np.empty(0)
    e = e[np.isfinite(e)]
    inliers = e[e <= 2.0]
    return {
        "cpu_s_per_image_median": statistics.median(cpu),
        "vectors_per_saccade": float(np.mean(vectors)),
        "false_match_pct": 100.0 * float(np.mean(e > 2.0)) if e.size else float("nan"),
        "inlier_rms_px": float(np.sqrt(np.mean(inliers**2))) if inliers.size else float("nan"),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--saccades", type=int, default=20)
    p.add_argument("--seed", type=int, default=2)
    p.add_argument("--json", type=Path, help="write the figures here")
    a = p.parse_args(argv)
    head, saccades = pairs(a.saccades, a.seed)
    figures = {name: score(head, detect, options, saccades) for name, (detect, options) in detectors().items()}
    reference = figures["SIFT (default), ratio 0.6"]
    print(f"{a.saccades} exploratory saccades of the lab scene, OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads")
    for name, f in figures.items():
        print(
            f"{name:28s} CPU {1e3 * f['cpu_s_per_image_median']:6.1f} ms an image ({f['cpu_s_per_image_median'] / reference['cpu_s_per_image_median']:.2f}x "
            f"SIFT's); {f['vectors_per_saccade']:6.0f} motion vectors a saccade ({f['vectors_per_saccade'] / reference['vectors_per_saccade']:.2f}x); "
            f"false matches {f['false_match_pct']:5.2f} %; RMS of the rest {f['inlier_rms_px']:.3f} px"
        )
    if a.json is not None:
        a.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
