"""Drive the simulated head through a few states, save the stereo pairs, run SIFT on them.

``python -m saccade_sim.demo [--rig NAME] [--scene NAME] [--out DIR] [--seed N]`` writes
``pair<i>_left.png`` / ``pair<i>_right.png`` for every state and ``saccade_matches.png`` (the
mutual matches of the first saccade drawn as motion vectors, like the paper's Fig. 2) into the
output directory, and prints states, feature counts, matches and render times.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from .head import SimulatedHead
from .sift_check import SaccadeMatches, match_saccade, sift_features

__all__ = ["DEMO_STATES", "main"]

# The first move is a 20 deg pan saccade (the one whose matches are counted), then a few others.
DEMO_STATES: tuple[tuple[float, float], ...] = ((0.0, 0.0), (20.0, 0.0), (-25.0, 15.0), (45.0, -30.0))


def _draw_matches(left_after: np.ndarray, matches: SaccadeMatches) -> np.ndarray:
    """The left image after the saccade with each match's motion vector (before -> after)."""
    canvas = cv2.cvtColor(left_after, cv2.COLOR_GRAY2BGR)
    for before, after in zip(matches.left_before, matches.left_after, strict=True):
        cv2.line(canvas, tuple(np.rint(before).astype(int)), tuple(np.rint(after).astype(int)), (0, 200, 255), 1, cv2.LINE_AA)
        cv2.circle(canvas, tuple(np.rint(after).astype(int)), 2, (0, 255, 0), -1, cv2.LINE_AA)
    return canvas


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; returns the process exit status."""
    parser = argparse.ArgumentParser(prog="python -m saccade_sim.demo", description=__doc__.splitlines()[0])
    parser.add_argument("--rig", default="bumblebee_ptu_d46", help="rig name in config/rigs or a YAML path")
    parser.add_argument("--scene", default="lab", help="scene name in config/scenes or a YAML path")
    parser.add_argument("--out", default="out/demo", type=Path, help="output directory for the PNG files")
    parser.add_argument("--seed", default=0, type=int, help="sensor-noise seed")
    args = parser.parse_args(argv)

    started = time.perf_counter()
    head = SimulatedHead(args.rig, args.scene, seed=args.seed, speed_limited=True)
    print(f"rig {head.rig.name!r}: baseline {head.rig.baseline_m * 100:.1f} cm, image {head.image_size[0]}x{head.image_size[1]}, "
          f"limits pan [{head.limits.pan_min}, {head.limits.pan_max}] tilt [{head.limits.tilt_min}, {head.limits.tilt_max}] deg, "
          f"step {head.limits.resolution} deg")  # fmt: skip
    print(f"scene {head.scene.name!r}: {len(head.scene.rectangles)} rectangles, {head.renderer.tile_count} tiles; "
          f"set-up {time.perf_counter() - started:.2f} s")  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    detector = cv2.SIFT.create()
    pairs, features = [], []
    for index, (pan, tilt) in enumerate(DEMO_STATES):
        state = head.move_to(pan, tilt)
        pair = head.capture()
        pairs.append(pair)
        cv2.imwrite(str(args.out / f"pair{index}_left.png"), pair.left)
        cv2.imwrite(str(args.out / f"pair{index}_right.png"), pair.right)
        tic = time.perf_counter()
        left, right = sift_features(pair.left, detector), sift_features(pair.right, detector)
        sift_ms = (time.perf_counter() - tic) * 500.0
        features.append((left, right))
        depth = head.ground_truth.depth(0, [[(head.image_size[0] - 1) / 2, (head.image_size[1] - 1) / 2]], state)[0]
        print(f"state {index}: pan {state.pan:+8.4f} tilt {state.tilt:+8.4f} deg (steps {head.steps}), stamp {pair.stamp:6.3f} s, "
              f"SIFT features L {len(left)} R {len(right)} ({sift_ms:.0f} ms/image), centre depth {depth:.2f} m")  # fmt: skip
    tic = time.perf_counter()
    matches = match_saccade(*features[0], *features[1])
    match_ms = (time.perf_counter() - tic) * 1e3
    predicted = head.ground_truth.project(head.ground_truth.backproject(0, matches.left_before, pairs[0].state), pairs[1].state)
    error = np.linalg.norm(predicted[0] - matches.left_after, axis=1)
    good = int(np.sum(error < 2.0))
    print(f"saccade {DEMO_STATES[0]} -> {DEMO_STATES[1]}: {len(matches)} mutual matches (L0-R0, L1-R1, L0-L1, R0-R1) in {match_ms:.0f} ms; "
          f"{good} agree with the ground truth within 2 px (median error {np.median(error) if len(error) else float('nan'):.2f} px)")  # fmt: skip
    cv2.imwrite(str(args.out / "saccade_matches.png"), _draw_matches(pairs[1].left, matches))
    times = []
    for _ in range(9):
        tic = time.perf_counter()
        head.renderer.render_pair(*DEMO_STATES[1], frame=0)
        times.append(time.perf_counter() - tic)
    print(f"render_pair_ms median={np.median(times) * 1e3:.1f} (640x480 stereo pair, {len(times)} runs)")
    print(f"wrote {2 * len(pairs) + 1} PNG files to {args.out}; total {time.perf_counter() - started:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
