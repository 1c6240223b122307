"""Drive the simulated head through a few states, save the stereo pairs, run SIFT on them.

``python -m saccade_bringup.offline_demo [--rig NAME] [--scene NAME] [--out DIR] [--seed N]`` writes
``pair<i>_left.png`` / ``pair<i>_right.png`` for every state and ``saccade_matches.png`` (the
mutual matches of the first saccade drawn as motion vectors, like the paper's Fig. 2) into the
output directory, and prints states, feature counts, matches, their outlier rates against the
ground truth and render times. Features and matches are the learner's own
(:mod:`saccade_model.matching`): the paper's threshold-free mutual checks (``MatchOptions()``),
and for comparison the same with Lowe's ratio test (``MatchOptions(ratio=0.8)``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.pixels import to_image
from saccade_model.matching import FeatureExtractor, MatchOptions, MotionVectors, match_saccade
from saccade_sim.ground_truth import GroundTruth
from saccade_sim.head import SimulatedHead

__all__ = ["DEMO_STATES", "MATCH_OPTIONS", "OUTLIER_PX", "left_after_errors", "main", "outlier_rate"]

# The first move is a 20 deg pan saccade (the one whose matches are counted), then a few others.
DEMO_STATES: tuple[tuple[float, float], ...] = ((0.0, 0.0), (20.0, 0.0), (-25.0, 15.0), (45.0, -30.0))
OUTLIER_PX = 10.0  # a motion vector whose left-after pixel is farther than this from the truth is an outlier
# The paper's threshold-free mutual checks, and the same with Lowe's ratio test in addition.
MATCH_OPTIONS: tuple[tuple[str, MatchOptions], ...] = (("mutual", MatchOptions()), ("mutual+ratio0.8", MatchOptions(ratio=0.8)))


def left_after_errors(ground_truth: GroundTruth, vectors: MotionVectors) -> npt.NDArray[np.float64]:
    """``(n,)`` distances [px] of each observed left-after pixel from the ground truth's prediction.

    The prediction back-projects the left-before pixel (centred px) onto the scene at
    ``vectors.state_before`` and projects that point into the left camera at ``vectors.state_after``
    (degrees). NaN where no surface is seen at the left-before pixel.
    """
    points = ground_truth.backproject(0, vectors.left_before, vectors.state_before, centred=True)
    predicted, _ = ground_truth.project(points, vectors.state_after, centred=True)
    return np.asarray(np.linalg.norm(predicted - vectors.left_after, axis=-1), dtype=np.float64)


def outlier_rate(ground_truth: GroundTruth, vectors: MotionVectors, threshold_px: float = OUTLIER_PX) -> float:
    """Fraction of the motion vectors whose left-after pixel is more than ``threshold_px`` from the truth.

    A vector whose left-before pixel sees no surface counts as an outlier; NaN when there are no
    vectors.
    """
    if len(vectors) == 0:
        return math.nan
    errors = left_after_errors(ground_truth, vectors)
    return float(np.mean(~(errors <= threshold_px)))


def _draw_matches(left_after: npt.NDArray[np.uint8], vectors: MotionVectors) -> npt.NDArray[np.uint8]:
    """The left image after the saccade with each match's motion vector (before -> after)."""
    canvas = cv2.cvtColor(left_after, cv2.COLOR_GRAY2BGR)
    before_px = np.rint(to_image(vectors.left_before, vectors.image_size)).astype(int)
    after_px = np.rint(to_image(vectors.left_after, vectors.image_size)).astype(int)
    for before, after in zip(before_px, after_px, strict=True):
        cv2.line(canvas, (int(before[0]), int(before[1])), (int(after[0]), int(after[1])), (0, 200, 255), 1, cv2.LINE_AA)
        cv2.circle(canvas, (int(after[0]), int(after[1])), 2, (0, 255, 0), -1, cv2.LINE_AA)
    return np.asarray(canvas, dtype=np.uint8)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; returns the process exit status."""
    parser = argparse.ArgumentParser(prog="python -m saccade_bringup.offline_demo", description=__doc__.splitlines()[0])
    parser.add_argument("--rig", default="bumblebee_ptu_d46", help="rig name in config/rigs or a YAML path")
    parser.add_argument("--scene", default="lab", help="scene name in config/scenes or a YAML path")
    parser.add_argument("--out", default="out/demo", type=Path, help="output directory for the PNG files")
    parser.add_argument("--seed", default=0, type=int, help="sensor-noise seed")
    args = parser.parse_args(argv)

    started = time.perf_counter()
    head = SimulatedHead(args.rig, args.scene, seed=args.seed, speed_limited=True)
    print(
        f"rig {head.rig.name!r}: baseline {head.rig.baseline_m * 100:.1f} cm, image {head.image_size[0]}x{head.image_size[1]}, "
        f"limits pan [{head.limits.pan_min}, {head.limits.pan_max}] tilt [{head.limits.tilt_min}, {head.limits.tilt_max}] deg, "
        f"step {head.limits.resolution} deg"
    )
    print(f"scene {head.scene.name!r}: {len(head.scene.rectangles)} rectangles, {head.renderer.tile_count} tiles; set-up {time.perf_counter() - started:.2f} s")
    args.out.mkdir(parents=True, exist_ok=True)
    extractor = FeatureExtractor()
    pairs, features = [], []
    for index, (pan, tilt) in enumerate(DEMO_STATES):
        state = head.move_to(pan, tilt)
        pair = head.capture()
        pairs.append(pair)
        cv2.imwrite(str(args.out / f"pair{index}_left.png"), pair.left)
        cv2.imwrite(str(args.out / f"pair{index}_right.png"), pair.right)
        tic = time.perf_counter()
        stereo = extractor.stereo(pair)
        sift_ms = (time.perf_counter() - tic) * 500.0
        features.append(stereo)
        depth = head.ground_truth.depth(0, [[0.0, 0.0]], state, centred=True)[0]
        print(
            f"state {index}: pan {state.pan:+8.4f} tilt {state.tilt:+8.4f} deg (steps {head.steps}), stamp {pair.stamp:6.3f} s, "
            f"SIFT features L {len(stereo.left)} R {len(stereo.right)} ({sift_ms:.0f} ms/image), centre depth {depth:.2f} m"
        )
    matched: list[MotionVectors] = []
    for label, options in MATCH_OPTIONS:
        tic = time.perf_counter()
        vectors = match_saccade(features[0], features[1], options=options)
        match_ms = (time.perf_counter() - tic) * 1e3
        errors = left_after_errors(head.ground_truth, vectors)
        median = float(np.nanmedian(errors)) if np.any(np.isfinite(errors)) else math.nan
        print(
            f"saccade {DEMO_STATES[0]} -> {DEMO_STATES[1]} [{label}]: {len(vectors)} mutual matches (L0-R0, L1-R1, L0-L1, R0-R1) "
            f"in {match_ms:.0f} ms; outlier rate {outlier_rate(head.ground_truth, vectors):.2%} (left after > {OUTLIER_PX:g} px "
            f"from the ground truth), median error {median:.2f} px"
        )
        matched.append(vectors)
    cv2.imwrite(str(args.out / "saccade_matches.png"), _draw_matches(pairs[1].left, matched[0]))  # the paper's matches
    times = []
    for _ in range(9):
        tic = time.perf_counter()
        head.renderer.render_pair(*DEMO_STATES[1], frame=0)
        times.append(time.perf_counter() - tic)
    width, height = head.image_size
    print(f"render_pair_ms median={np.median(times) * 1e3:.1f} ({width}x{height} stereo pair, {len(times)} runs)")
    print(f"wrote {2 * len(pairs) + 1} PNG files to {args.out}; total {time.perf_counter() - started:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
