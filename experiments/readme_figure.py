#!/usr/bin/env python3
"""The README's picture: one exploratory saccade of the simulated head in the messy world, its motion vectors drawn.

    python experiments/readme_figure.py [--out docs/img/saccade.jpg] [--world messy]

The left image after a saccade (a person walking, a cable before the lens, auto-exposure, JPEG, ...)
with the motion vectors matched across it: green, the vectors the saccade explains (they train the
forward model); red, those it does not (:mod:`saccade_model.consensus`: things that moved on their
own, parts fixed to the head, false matches), left out. Deterministic for its seed.
"""

from __future__ import annotations

import argparse
import pathlib

import cv2
import numpy as np

from saccade_core.pixels import to_image
from saccade_model.consensus import saccade_consensus
from saccade_model.matching import FeatureExtractor, MatchOptions, match_saccade
from saccade_sim.head import SimulatedHead


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("docs/img/saccade.jpg"))
    p.add_argument("--world", default="messy")
    p.add_argument("--seed", type=int, default=5)
    args = p.parse_args(argv)
    head = SimulatedHead("bumblebee_ptu_d46", "lab", seed=args.seed, world=args.world)
    extractor = FeatureExtractor()
    head.move_to(8.0, 4.0)
    before = extractor.stereo(head.capture())
    head.move_to(22.0, -4.0)
    pair = head.capture()
    after = extractor.stereo(pair)
    motion = match_saccade(before, after, options=MatchOptions(ratio=0.6))
    shift = float(np.hypot(*(motion.state_after.as_array() - motion.state_before.as_array())))
    explained = saccade_consensus(motion.points, motion.image_size[0], shift).inliers
    picture = cv2.cvtColor(pair.left, cv2.COLOR_GRAY2BGR)
    size = pair.image_size
    drawn = explained & (np.arange(len(motion)) % 2 == 0) | ~explained  # every other explained vector: the picture stays legible
    for start, end, ok, show in zip(to_image(motion.left_before, size), to_image(motion.left_after, size), explained, drawn):
        if not show:
            continue
        colour, width = ((60, 200, 60), 1) if ok else ((40, 40, 240), 2)
        cv2.line(picture, tuple(int(v) for v in start), tuple(int(v) for v in end), colour, width, cv2.LINE_AA)
        cv2.circle(picture, tuple(int(v) for v in end), 2 + (not ok), colour, -1, cv2.LINE_AA)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.out), picture, [cv2.IMWRITE_JPEG_QUALITY, 85])
    print(f"{args.out}: {len(motion)} motion vectors, {int(explained.sum())} explained by the saccade, {int((~explained).sum())} left out")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
