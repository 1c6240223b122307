#!/usr/bin/env python3
"""Re-detection after a centring saccade, the whole-image rule beside the window rule, against the ground truth.

    python experiments/redetection.py                 # DS1 of 300 saccades, 100 requests per world
    python experiments/redetection.py --quick         # a few minutes: DS1 of 24, 12 requests per world

The forward model is the centring experiment's (DS1 of the ``lab`` scene, the same cache and model
file). For each world (:data:`perturbed_head.WORLDS`: clean, each camera's exposure drifting on its
own, JPEG at quality 70-85, both, a textured occluder over the target after the move, all together)
every request picks a random stereo correspondence of the home view and runs the controller's
closed loop (:func:`saccade_controller.centring.centre_feature`) once with each re-detection rule
(``scope="image"``: SIFT of the whole new pair, the target's nearest descriptor in the whole image;
``scope="window"``: SIFT of a window around each prediction, judged against the target's
distinctiveness before the saccade). Both rules see the same target and, for their first saccade,
the very same images (the perturbations are drawn from one seed per request).

``--worlds sim:<world>`` runs the simulator's own world instead (``SimulatedHead(world=...)``: e.g.
``sim:messy``, ``sim:movers``, ``sim:photometric``; docs/world.md), where things that move on their
own and parts fixed to the head may cover the target.

Counted against the simulator's ground truth (the target's 3-D point, evaluation only):

* **false accept**: a saccade whose re-detection was accepted more than 3 px (either image) from where
  the target truly is, or at all while the occluder covers it or (a simulator's world) while the
  ground truth says it is hidden in either image (``GroundTruth.visible`` at the pair's exposure);
* **lost**: requests whose target was not re-detected; **false centred**: requests answered ``CENTRED``
  whose true final error exceeds the success bound (and 1.2°);
* first saccades, paired: how often the window rule accepted what the image rule refused, and the
  reverse; and how often a feature outside the window came nearer to the target than the bound the
  window rule stands in for it with (:mod:`saccade_controller.distinctiveness`: 1 % asked);
* detection cost per saccade: CPU seconds of the process in SIFT and description (``time.process_time``:
  OpenCV's threads included) and the wall-clock ``detect_s`` the controller reports.

Writes ``report.md`` and ``metrics.json`` to ``--out`` (default ``reports/redetection``).
"""

from __future__ import annotations

import argparse
import math
import pathlib
import statistics
import time
import zlib
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from common import DatasetSpec, dataset, trained_model
from perturbed_head import WORLDS, PerturbedHead
from report import Report, markdown_table
from tqdm import tqdm

from saccade_controller.centring import CentringOptions, CentringResult, centre_feature
from saccade_controller.objective import centring_error
from saccade_controller.planning import ModelPlanner
from saccade_controller.redetection import RedetectionOptions
from saccade_controller.targets import random_target
from saccade_controller.windows import EDGE_PX, window_bounds
from saccade_model.matching import FeatureExtractor, MatchOptions
from saccade_sim.head import SimulatedHead
from saccade_sim.world import WORLD_NAMES

FloatArray = npt.NDArray[np.float64]
HOME = (0.0, 0.0)
RULES = ("image", "window")
FALSE_PX = 3.0  # a re-detection farther than this from the truth is a false accept


class TimedExtractor(FeatureExtractor):
    """A :class:`FeatureExtractor` that adds up the process CPU seconds of its SIFT calls."""

    def __init__(self) -> None:
        super().__init__()
        self.cpu_seconds = 0.0

    def __call__(self, image: Any, name: str = "image", *, stretch: tuple[float, float] | None = None) -> Any:
        t0 = time.process_time()
        try:
            return super().__call__(image, name, stretch=stretch)
        finally:
            self.cpu_seconds += time.process_time() - t0

    def describe(self, image: Any, xy: Any, size: float, angle: float, octave: int = 0) -> Any:
        t0 = time.process_time()
        try:
            return super().describe(image, xy, size, angle, octave)
        finally:
            self.cpu_seconds += time.process_time() - t0


class _MarkedHead(PerturbedHead):
    """Notes the extractor's CPU seconds at every capture (what a saccade's detection cost lies between two marks) and,
    in a messy simulated world, each pair's true exposure time (for the ground truth's visibility)."""

    extractor: TimedExtractor
    marks: list[float]
    times: dict[float, float]

    def capture(self) -> Any:
        pair = super().capture()
        self.marks.append(self.extractor.cpu_seconds)
        if not self.head.world.is_clean:
            self.times[pair.stamp] = self.head.exposure_of(pair).start_s
        return pair

    def visible(self, point: FloatArray, step: Any) -> bool:
        """Whether ``point`` was in view and unoccluded in both images of the pair after ``step`` (clean: always)."""
        if self.head.world.is_clean or step.reached is None:
            return True
        time = self.times.get(step.after_stamp)
        state = (step.reached.pan, step.reached.tilt)
        return bool(np.all(self.head.ground_truth.visible(point, state, time=time)))


@dataclass
class Row:
    """One request under one rule (a JSON row)."""

    world: str
    rule: str
    request: int
    status: str
    saccades: int
    final_truth_deg: float
    false_accepts: int  # saccades accepted off the truth (or while hidden)
    first_found: bool
    windowed: list[bool] = field(default_factory=list)
    detect_cpu_s: list[float] = field(default_factory=list)
    detect_wall_s: list[float] = field(default_factory=list)
    how: list[str] = field(default_factory=list)
    offsets_px: list[float] = field(default_factory=list)  # accepted saccades: farther image's distance from the truth
    outside_over_bound: list[float] = field(default_factory=list)  # image rule, first saccade: per side, below 1: the bound crossed
    nearest_over_bound: list[float] = field(default_factory=list)  # first saccade: the nearest descriptor over the bound, per side


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rig", default="bumblebee_ptu_d46")
    p.add_argument("--scene", default="lab")
    p.add_argument("--quick", action="store_true", help="DS1 of 24 saccades (K = 1500), 12 requests per world")
    p.add_argument("--saccades", type=int, default=None, help="DS1 saccades [300; quick 24]")
    p.add_argument("--prototypes", "-K", type=int, default=None, help="K [16000; quick 1500]")
    p.add_argument("--requests", type=int, default=None, help="requests per world [100; quick 12]")
    p.add_argument(
        "--worlds",
        default=",".join(WORLDS),
        help=f"comma-separated: {', '.join(WORLDS)} (perturbed_head.py), or "
        "sim:<world> for the simulator's own world (e.g. sim:messy, sim:movers; docs/world.md)",
    )
    p.add_argument("--ratio", type=float, default=0.6, help="Lowe's ratio of DS1 and the targets [0.6]")
    p.add_argument("--redetect-ratio", type=float, default=0.8, help="Lowe's ratio of the re-detection [0.8]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("reports/redetection"))
    p.add_argument("--data", type=pathlib.Path, default=None, help="data-set and model cache [OUT/../datasets]")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    unknown = {w for w in args.worlds.split(",") if w not in WORLDS and not (w.startswith("sim:") and w[4:] in WORLD_NAMES)}
    if unknown:
        p.error(f"unknown worlds {sorted(unknown)}; known: {list(WORLDS)} and sim:<the simulator's world> ({', '.join(WORLD_NAMES)})")
    return args


def _truth(head: PerturbedHead, point: FloatArray, state: tuple[float, float]) -> tuple[FloatArray, FloatArray]:
    left, right = head.ground_truth.project(point, state, centred=True)
    return np.asarray(left, dtype=np.float64).reshape(2), np.asarray(right, dtype=np.float64).reshape(2)


def outside_over_bound(result: CentringResult, options: RedetectionOptions) -> list[float]:
    """The bound on unseen features tested on the first saccade of a whole-image run, per side: the nearest descriptor
    to the target's among the new image's features outside the window the window rule would have used, over the
    target's distinctiveness bound (below 1: an unseen feature came nearer than the bound)."""
    target, step = result.target, result.saccades[0] if result.saccades else None
    if step is None or step.windowed or step.after is None or step.predicted_left is None or step.predicted_right is None:
        return []
    if target.distinctiveness is None or target.keypoints is None:
        return []
    out = []
    margins = (target.distinctiveness.left, target.distinctiveness.right)
    for k, (features, expected, query) in enumerate(
        ((step.after.left, step.predicted_left, target.left_descriptor), (step.after.right, step.predicted_right, target.right_descriptor))
    ):
        x0, y0, x1, y1 = window_bounds(expected, options.radius_for(features.image_size), target.keypoints[k][0] * step.plan.scales[k], features.image_size)
        xy = features.xy
        inside = (xy[:, 0] >= x0 + EDGE_PX) & (xy[:, 0] <= x1 - 1 - EDGE_PX) & (xy[:, 1] >= y0 + EDGE_PX) & (xy[:, 1] <= y1 - 1 - EDGE_PX)
        if (~inside).any():
            out.append(float(np.linalg.norm(features.descriptors[~inside] - query, axis=1).min()) / margins[k])
    return out


def _nearest_over_bound(result: CentringResult) -> list[float]:
    first, margins = (result.saccades[0] if result.saccades else None), result.target.distinctiveness
    if first is None or first.found is None or margins is None:
        return []
    return [d / m for d, m in zip(first.found.distances, (margins.left, margins.right), strict=True) if math.isfinite(d)]


def _row(
    world: str,
    rule: str,
    index: int,
    head: _MarkedHead,
    point: FloatArray,
    result: CentringResult,
    hidden: bool,
    cpu: list[float],
    focal: float,
    options: RedetectionOptions,
) -> Row:
    false, offsets = 0, []
    for step in result.saccades:
        if step.found is None or not step.found.found or step.reached is None:
            continue
        tl, tr = _truth(head, point, (step.reached.pan, step.reached.tilt))
        off = max(float(np.hypot(*(step.found.left - tl))), float(np.hypot(*(step.found.right - tr))))  # type: ignore[operator]
        offsets.append(off)
        false += int(hidden or not off <= FALSE_PX or not head.visible(point, step))
    last = result.last
    start = (result.target.state.pan, result.target.state.tilt)
    final = (last.reached.pan, last.reached.tilt) if last is not None and last.reached is not None else start
    tl, tr = _truth(head, point, final)
    first = result.saccades[0] if result.saccades else None
    return Row(
        world,
        rule,
        index,
        result.status.name,
        len(result.saccades),
        math.degrees(float(centring_error(tl, tr)) / focal),
        false,
        bool(first is not None and first.found is not None and first.found.found),
        [s.windowed for s in result.saccades],
        cpu,
        [s.detect_seconds for s in result.saccades],
        [s.found.message if s.found is not None else "" for s in result.saccades],
        offsets,
        outside_over_bound(result, options),
        _nearest_over_bound(result),
    )


def run_world(world: str, model: Any, args: argparse.Namespace, n: int, world_index: int) -> list[Row]:
    """``n`` requests from home in ``world``, each under both rules, the same target and first images for both."""
    perturbation = WORLDS.get(world, WORLDS["clean"])
    sim = SimulatedHead(args.rig, args.scene, seed=args.seed + 100, world=world.removeprefix("sim:") if world.startswith("sim:") else "clean")
    focal = float(np.mean([c.intrinsics.fx for c in sim.rig.cameras] + [c.intrinsics.fy for c in sim.rig.cameras]))
    extractor = TimedExtractor()
    head = _MarkedHead(sim, perturbation, np.random.default_rng([args.seed, world_index]))
    head.extractor, head.marks, head.times = extractor, [], {}
    match = MatchOptions(ratio=args.ratio if args.ratio > 0 else None)
    redetect = MatchOptions(ratio=args.redetect_ratio if args.redetect_ratio > 0 else None)
    planner = ModelPlanner(model)
    options = CentringOptions()
    head.move_to(*HOME)
    home = extractor.stereo(head.capture())
    rng = np.random.default_rng([args.seed, world_index, 1])
    rows: list[Row] = []
    for i in tqdm(range(n), desc=world, unit="request", disable=args.no_progress):
        target = random_target(home, rng, match_options=match)
        point = head.ground_truth.backproject(0, target.left, target.state, centred=True).reshape(3)
        frame, clock = sim.frame_index, sim.clock
        for rule in RULES:
            head.move_to(*HOME)
            sim.frame_index, sim.clock = frame, clock  # the same sensor noise, world and perturbations under both rules
            head.rng = np.random.default_rng([args.seed, world_index, 2, i])
            head.hide(point)
            head.marks = []
            redetection = RedetectionOptions(scope=rule, match_options=redetect)  # type: ignore[arg-type]
            result = centre_feature(head, planner, target, redetection=redetection, extractor=extractor, options=options)
            head.hide(None)
            marks = [*head.marks, extractor.cpu_seconds]
            cpu = [b - a for a, b in zip(marks[:-1], marks[1:], strict=True)]  # each capture to the next (or the end)
            rows.append(_row(world, rule, i, head, point, result, perturbation.occluder_px > 0, cpu, focal, redetection))
    return rows


def summary(rows: list[Row], success_deg: float) -> dict[str, Any]:
    n = len(rows)
    saccades = [s for r in rows for s in range(r.saccades)]
    cpu = [c for r in rows for c in r.detect_cpu_s]
    wall = [w for r in rows for w in r.detect_wall_s]
    found_steps = sum(r.saccades - (r.status == "LOST") for r in rows)
    h = np.array([v for r in rows for v in r.outside_over_bound])
    return {
        "requests": n,
        "centred_pct": 100.0 * sum(r.status == "CENTRED" for r in rows) / max(n, 1),
        "truth_within_060_pct": 100.0 * sum(r.final_truth_deg <= success_deg for r in rows) / max(n, 1),
        "truth_within_020_pct": 100.0 * sum(r.final_truth_deg <= 0.2 for r in rows) / max(n, 1),
        "lost_pct": 100.0 * sum(r.status == "LOST" for r in rows) / max(n, 1),
        "false_accepts": sum(r.false_accepts for r in rows),
        "accepted_saccades": found_steps,
        "false_centred": sum(r.status == "CENTRED" and r.final_truth_deg > success_deg for r in rows),
        "false_centred_above_1_2_deg": sum(r.status == "CENTRED" and r.final_truth_deg > 1.2 for r in rows),
        "saccades": len(saccades),
        "windowed_pct": 100.0 * float(np.mean([w for r in rows for w in r.windowed])) if saccades else math.nan,
        "detect_cpu_ms_median": 1e3 * statistics.median(cpu) if cpu else math.nan,
        "detect_wall_ms_median": 1e3 * statistics.median(wall) if wall else math.nan,
        "outside_over_bound_below_1_pct": 100.0 * float(np.mean(h < 1.0)) if h.size else math.nan,
        "outside_over_bound_p1": float(np.percentile(h, 1)) if h.size else math.nan,
        "outside_over_bound_min": float(h.min()) if h.size else math.nan,
    }


def paired(rows: list[Row]) -> dict[str, int]:
    """First saccades of the same request under both rules (same target, same images)."""
    by = {(r.request, r.rule): r for r in rows}
    out = {"both_found": 0, "both_lost": 0, "window_only": 0, "image_only": 0}
    for i in sorted({r.request for r in rows}):
        a, b = by.get((i, "image")), by.get((i, "window"))
        if a is None or b is None:
            continue
        key = {(True, True): "both_found", (False, False): "both_lost", (False, True): "window_only", (True, False): "image_only"}
        out[key[(a.first_found, b.first_found)]] += 1
    return out


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    n_saccades = args.saccades or (24 if args.quick else 300)
    k = args.prototypes if args.prototypes is not None else (1500 if args.quick else 16000)
    n = args.requests or (12 if args.quick else 100)
    data = args.data or args.out.parent / "datasets"
    ratio = args.ratio if args.ratio > 0 else None
    spec = DatasetSpec("DS1", args.rig, args.scene, args.seed + 1, n_saccades, HOME, ratio)
    train = dataset(spec, data, progress=not args.no_progress)
    model, _ = trained_model(train, f"ds1_{pathlib.Path(args.rig).stem}_{args.scene}_{n_saccades}", data / "models", n_prototypes=k, seed=args.seed)
    rep = Report(args.out, "Re-detection after a centring saccade: the whole image and the window, against the ground truth")
    success = CentringOptions().success_deg
    t0 = time.monotonic()
    table, metrics = [], {}
    for world in args.worlds.split(","):
        rows = run_world(world, model, args, n, list(WORLDS).index(world) if world in WORLDS else zlib.crc32(world.encode()))
        metrics[world] = {rule: summary([r for r in rows if r.rule == rule], success) for rule in RULES}
        metrics[world]["paired_first_saccade"] = paired(rows)
        metrics[world]["rows"] = [asdict(r) for r in rows]
        for rule in RULES:
            s = metrics[world][rule]
            table.append(
                [
                    world,
                    rule,
                    s["requests"],
                    s["truth_within_060_pct"],
                    s["truth_within_020_pct"],
                    s["lost_pct"],
                    f"{s['false_accepts']} / {s['accepted_saccades']}",
                    s["false_centred"],
                    s["detect_cpu_ms_median"],
                    s["detect_wall_ms_median"],
                    s["windowed_pct"],
                    s["outside_over_bound_below_1_pct"],
                ]
            )
        rep.metrics["worlds"] = {k2: {k3: v3 for k3, v3 in v2.items() if k3 != "rows"} for k2, v2 in metrics.items()}
        rep.metrics["rows"] = {k2: v2["rows"] for k2, v2 in metrics.items()}
        print(
            world,
            {
                rule: {k3: metrics[world][rule][k3] for k3 in ("truth_within_060_pct", "lost_pct", "false_accepts", "false_centred", "detect_cpu_ms_median")}
                for rule in RULES
            },
            metrics[world]["paired_first_saccade"],
            flush=True,
        )
    rep.metrics["setup"] = {
        "saccades": n_saccades,
        "K": model.n_prototypes_,
        "requests_per_world": n,
        "seconds": time.monotonic() - t0,
        "redetect_ratio": args.redetect_ratio,
        "false_px": FALSE_PX,
    }
    pairs = "; ".join(f"{w}: {metrics[w]['paired_first_saccade']}" for w in metrics)
    rep.section(
        "Both rules on the same requests",
        (
            markdown_table(
                [
                    "world",
                    "rule",
                    "requests",
                    "truth ≤ 0.60° %",
                    "truth ≤ 0.20° %",
                    "lost %",
                    "false accepts / accepted saccades",
                    "answered centred, truth > 0.60°",
                    "detection CPU ms / saccade",
                    "detection wall ms / saccade",
                    "saccades decided in the window %",
                    "bound crossed outside the window %",
                ],
                table,
                ".1f",
            )
            + f"\n\nDS1 {n_saccades} saccades, K = {model.n_prototypes_}; {n} requests per world from home, each under both rules. "
            f"First saccades paired (same target, same images): {pairs}. A false accept is a re-detection more than {FALSE_PX:g} px "
            "from the truth in either image, or any re-detection while the occluder covers the target. CPU: process time of SIFT "
            "and description (OpenCV's threads included); wall clock on a shared machine."
        ),
    )
    print(f"report: {args.out / 'report.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
