#!/usr/bin/env python3
"""Where a saccade's motion vectors go in each world: detected, possible, matched uniquely, matched guided.

    python experiments/vector_budget.py                                   # clean, messy and each phenomenon
    python experiments/vector_budget.py --worlds clean,messy --saccades 20

For each world the same random saccades (gaze shifts up to ``--max-shift`` degrees) on the simulated
head, every pair's SIFT features, and per saccade, counted against the ground truth:

* **possible**: left features before the saccade whose static 3-D point (what the left camera saw at
  that row's exposure time) has a detected feature within 1.5 px of its projection in the right image
  before and in both images after: the most motion vectors any matcher of these detections could give
  (a point covered by a mover or a part fixed to the head, blurred or washed out in one image has none);
* **unique**: the learner's whole-image matching (mutual, Lowe's ratio), what the consensus explains;
* **guided**: with the guided second look (:mod:`saccade_model.guided`);
* and of each, those the ground truth calls false (:func:`world_truth.static_truth`).

Writes ``report.md`` and ``metrics.json`` to ``--out`` [reports/vector_budget].
"""

from __future__ import annotations

import argparse
import pathlib
from typing import Any

import numpy as np
from report import Report, markdown_table
from scipy.spatial import cKDTree
from tqdm import tqdm
from world_truth import ExposureLog, static_truth

from saccade_model.guided import explained_vectors
from saccade_model.matching import FeatureExtractor, Features, MatchOptions, MotionVectors, StereoFeatures, match_saccade
from saccade_sim.head import SimulatedHead
from saccade_sim.world import PHENOMENA

COLUMNS = ("features", "possible", "unique", "unique_false", "guided", "guided_false")


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--worlds", default=",".join(("clean", "messy", *(w for w in PHENOMENA if w != "scene_change"))), help="comma-separated; a+b combines")
    p.add_argument("--rig", default="bumblebee_ptu_d46")
    p.add_argument("--scene", default="lab")
    p.add_argument("--saccades", type=int, default=12)
    p.add_argument("--max-shift", type=float, default=12.0, help="largest gaze shift per axis [deg]")
    p.add_argument("--ratio", type=float, default=0.6, help="Lowe's ratio of the unique matching [0.6, the learner's]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("reports/vector_budget"))
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


def _has_feature(features: Features, pixels: np.ndarray) -> np.ndarray:
    distance, _ = cKDTree(features.centred).query(np.nan_to_num(pixels, nan=1e9))
    return np.asarray(distance <= 1.5)


def _possible(log: ExposureLog, before: StereoFeatures, after: StereoFeatures) -> int:
    truth = log.truth_at(before.stamp)
    left = before.left.centred
    points = truth.backproject(0, left, before.state, centred=True, time=log.row_times(before.stamp, 0, left[:, 1]))
    right_before = truth.project(points, before.state, centred=True)[1]
    left_after, right_after = truth.project(points, after.state, centred=True)
    found = _has_feature(before.right, right_before) & _has_feature(after.left, left_after) & _has_feature(after.right, right_after)
    return int(np.count_nonzero(found))


def _false(log: ExposureLog, motion: MotionVectors, before: StereoFeatures, after: StereoFeatures) -> int:
    return int(np.count_nonzero(~static_truth(log, motion.to_record(), before.stamp, after.stamp)))


def one_world(world: str, args: argparse.Namespace) -> dict[str, Any]:
    """The per-saccade means of :data:`COLUMNS` in ``world``."""
    log = ExposureLog(SimulatedHead(args.rig, args.scene, seed=args.seed + 3, world=world))
    extractor, options = FeatureExtractor(), MatchOptions(ratio=args.ratio if args.ratio > 0 else None)
    rng = np.random.default_rng(args.seed)
    limits = log.limits
    before = extractor.stereo(log.capture())
    totals = dict.fromkeys(COLUMNS, 0)
    for _ in tqdm(range(args.saccades), desc=world, unit="saccade", disable=args.no_progress):
        start = before.state.as_array()
        target = np.clip(start + rng.uniform(-args.max_shift, args.max_shift, 2), [limits.pan_min, limits.tilt_min], [limits.pan_max, limits.tilt_max])
        log.move_to(*map(float, target))
        after = extractor.stereo(log.capture())
        motion = match_saccade(before, after, options=options)
        unique, _ = explained_vectors(before, after, motion, options=options, guided=None)
        guided, _ = explained_vectors(before, after, motion, options=options)
        counts = (
            len(before.left),
            _possible(log, before, after),
            len(unique),
            _false(log, unique, before, after),
            len(guided),
            _false(log, guided, before, after),
        )
        for name, value in zip(COLUMNS, counts):
            totals[name] += value
        before = after
    return {"world": world, **{k: v / max(args.saccades, 1) for k, v in totals.items()}}


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    results = [one_world(w.replace("+", ","), args) for w in args.worlds.split(",") if w]
    clean = next((r for r in results if r["world"] == "clean"), None)
    rows = []

    def share(r: dict[str, Any], key: str) -> str:
        return f"{100 * r[key] / clean[key]:.0f} %" if clean else "-"

    for r in results:
        rows.append(
            [
                r["world"],
                f"{r['features']:.0f}",
                f"{r['possible']:.0f} ({share(r, 'possible')})",
                f"{r['unique']:.0f} ({share(r, 'unique')})",
                f"{100 * r['unique_false'] / max(r['unique'], 1):.2f} %",
                f"{r['guided']:.0f} ({share(r, 'guided')})",
                f"{100 * r['guided_false'] / max(r['guided'], 1):.2f} %",
                f"{100 * r['guided'] / max(r['possible'], 1):.0f} %",
            ]
        )
    rep = Report(args.out, "Where the motion vectors go: detected, possible, matched")
    rep.metrics["setup"] = {k: (str(v) if isinstance(v, pathlib.Path) else v) for k, v in vars(args).items()}
    rep.metrics["worlds"] = results
    rep.section(
        f"{args.saccades} saccades per world, shifts up to {args.max_shift:g}° per axis "
        f"(rig `{pathlib.Path(args.rig).stem}`, scene `{pathlib.Path(args.scene).stem}`)",
        markdown_table(["world", "left features", "possible (vs clean)", "unique", "unique, false", "guided", "guided, false", "guided / possible"], rows)
        + "\n\nPer saccade. `possible`: left features whose static point has a detected feature at its true position in the other "
        "three images (the most any matcher of these detections could give); `unique`: the whole-image matching the consensus "
        "explains; `guided`: with the guided second look; `false`: called false by the ground truth.",
    )
    rep.flush()
    print(f"report: {rep.directory / 'report.md'}")
    for row in rows:
        print(" | ".join(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
