#!/usr/bin/env python3
"""Centring requests on the simulated head: the paper's sec. 6.2 and 7, counted per request.

    python experiments/centring.py            # 500 requests, two more conditions, baselines, life-long, saccade sweep
    python experiments/centring.py --quick    # about a minute: a smoke profile

The forward model is trained on DS1 (300 exploratory saccades of the ``lab`` scene: the same cached
data set and the very same model file as ``experiments/forward_model.py``, K = 16 000 or all
samples if fewer, D = 40, r = 1; everything else the model chooses on held-out DS1 saccades). A
**request** starts with the head at home (0, 0), picks a random stereo correspondence of the home
view (the paper's trials) and runs the controller's closed loop
(:func:`saccade_controller.centring.centre_feature`): plan, move, re-detect, correct while the error
is above ``tolerance_deg``, at most ``max_saccades``. Every request is counted (lost and diverged
included) against the simulator's ground truth (the target's 3-D point, back-projected at the
start, projected at the final state; evaluation only). Degrees are eq. 2 in px times the degrees
per pixel at the image centre, ``1/f`` rad with ``f`` the rig's mean nominal focal length (the scale of
the paper's "5.5 pixels ... about 0.60°"). A diverged request is checked against the true centring
state: it must lie beyond the head's limits.

On the same targets, the geometric baseline (pinhole, the rig's nominal focal length) and the
direct inverse learner (one sample per DS1 saccade) run the same closed loop, each re-detecting the
target around the position it expects itself. Conditions: ``main`` (``--rig``, ``--scene``),
``lab_near`` (the main model in the scene with near objects: no new exploration) and the rig
``bumblebee_ptu_d46_17`` (its own DS1). Then life-long learning (sec. 7): the main run's
observations appended to, or replacing, prototypes, each on fresh requests (Fig. 10); and the
final error against the number of exploratory saccades.

Writes ``report.md``, ``metrics.json`` (its ``"summary"`` object: the main condition; ``"conditions"``:
every condition, with the same keys), ``requests.json`` and PNG figures to ``--out``
(default ``reports/centring``).
"""

from __future__ import annotations

import argparse
import copy
import math
import pathlib
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from common import DatasetSpec, dataset, trained_model
from report import Report, markdown_table, plt
from scipy.optimize import minimize
from scipy.stats import gaussian_kde
from tqdm import tqdm
from world_truth import TrackedPoint

from saccade_controller.baselines import GeometricBaseline
from saccade_controller.centring import CentringOptions, CentringResult, centre_feature
from saccade_controller.direct_inverse import DirectInverseLearner
from saccade_controller.lifelong import observations
from saccade_controller.objective import centring_error
from saccade_controller.planning import ModelPlanner, Planner
from saccade_controller.redetection import RedetectionOptions
from saccade_controller.search import SearchOptions
from saccade_controller.targets import random_target
from saccade_controller.windows import kept_still
from saccade_model.forward_model import ForwardModel
from saccade_model.matching import FeatureExtractor, MatchOptions
from saccade_sim.head import SimulatedHead

FloatArray = npt.NDArray[np.float64]

PAPER = {
    "peak_px": 5.5,
    "peak_deg": 0.60,
    "append_peak_px": 4.5,
    "append_peak_deg": 0.49,
    "lost_pct": 100 * 57 / 557,
    "diverged_pct": 100 * 70 / 627,
    "search_s": 0.5,
}
HOME = (0.0, 0.0)
SUMMARY_KEYS = (
    "requests",
    "success_pct",
    "success_02_pct",
    "first_success_pct",
    "final_truth_median_deg",
    "final_sift_median_px",
    "lost_pct",
    "diverged_pct",
    "saccades_mean",
    "saccades_max",
    "search_median_ms",
)
SECOND_RIG = "bumblebee_ptu_d46_17"


@dataclass(frozen=True)
class Profile:
    saccades: int  # DS1 (paper: 300)
    extended: int  # extended DS1 for the sweep (paper: 600)
    prototypes: int  # K
    trials: int  # requests of the main condition (paper: 500 trials)
    condition_trials: int  # requests of each other condition
    lifelong_trials: int  # requests per life-long model
    sweep: tuple[int, ...]  # exploratory saccades of the sweep
    sweep_trials: int


FULL = Profile(300, 600, 16000, 500, 200, 200, (25, 50, 100, 150, 200, 300, 600), 80)
QUICK = Profile(24, 24, 1500, 6, 3, 3, (12, 24), 3)  # DS1 and its model as forward_model.py --quick makes them: shared


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rig", default="bumblebee_ptu_d46", help="rig of the main condition (config/rigs name or YAML path)")
    p.add_argument("--scene", default="lab", help="scene of DS1 and of the main condition")
    p.add_argument("--near-scene", default="lab_near", help="scene of the second condition (the main model, no new exploration)")
    p.add_argument("--second-rig", default=SECOND_RIG, help="rig of the third condition (its own DS1)")
    p.add_argument("--conditions", default="main,near,rig", help="comma-separated subset of main, near, rig")
    p.add_argument(
        "--world",
        default="clean",
        help="what real cameras and rooms add (saccade_sim.world): clean, messy, a "
        "phenomenon, a comma-separated combination or a world file; DS1 is explored in it and the requests are "
        "made in it, after the world's scene change [clean: the paper's protocol]",
    )
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("reports/centring"))
    p.add_argument("--data", type=pathlib.Path, default=None, help="data-set and model cache directory [OUT/../datasets]")
    p.add_argument("--quick", action="store_true", help="tiny profile: about a minute")
    p.add_argument("--trials", type=int, default=None, help="requests of the main condition [500]")
    p.add_argument("--condition-trials", type=int, default=None, help="requests of each other condition [200]")
    p.add_argument("--lifelong-trials", type=int, default=None, help="requests per life-long model [200]")
    p.add_argument("--sweep-trials", type=int, default=None, help="requests per point of the saccade sweep [80]")
    p.add_argument("--no-sweep", action="store_true", help="skip the final error vs number of exploratory saccades")
    p.add_argument("--no-lifelong", action="store_true", help="skip life-long learning")
    p.add_argument("--no-baselines", action="store_true", help="the learned controller only")
    p.add_argument("--prototypes", "-K", type=int, default=None, help="K [16000, or all samples if fewer]")
    p.add_argument("--tolerance-deg", type=float, default=CentringOptions().tolerance_deg)
    p.add_argument("--success-deg", type=float, default=CentringOptions().success_deg)
    p.add_argument("--max-saccades", type=int, default=CentringOptions().max_saccades)
    p.add_argument("--relooks", type=int, default=CentringOptions().relooks, help="fresh pairs looked at after a lost re-detection")
    p.add_argument("--relook-after-s", type=float, default=CentringOptions().relook_after_s, help="head-clock time between those looks, s")
    p.add_argument("--ratio", type=float, default=0.6, help="Lowe's ratio in matching (DS1, targets) [0.6, as the forward-model experiment]")
    p.add_argument("--no-guided", action="store_true", help="the learner's unique matches alone, without the guided second look at each saccade")
    p.add_argument("--redetect-ratio", type=float, default=0.8, help="Lowe's ratio when re-detecting the target [0.8]; 0: off")
    p.add_argument("--seed", type=int, default=0, help="base seed (DS1 uses seed+1, as the forward-model experiment)")
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


# --- one request ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Request:
    """One controller's answer to one request (a JSON row). Angles deg, pixels centred, errors px, times s."""

    condition: str
    controller: str
    request: int
    target_left: tuple[float, float]
    target_right: tuple[float, float]
    status: str
    saccades: int
    predicted_px: float  # the first plan's predicted eq. 2 (NaN for a policy)
    first_truth_px: float  # ground truth eq. 2 after the first saccade (NaN when not moved)
    final_truth_px: float  # ground truth eq. 2 at the final state (the start's error when not moved)
    final_sift_px: float  # eq. 2 on the re-detected target after the last saccade (NaN when lost or not moved)
    first_sift_px: float
    redetection_offset_px: float  # final re-detected left pixel vs the truth (NaN when lost)
    reachable: bool  # the true centring state lies within the head's limits
    true_shift_deg: tuple[float, float]  # true centring state minus the start
    novelty: float  # the first plan's novelty (ForwardModel.novelty; NaN for a policy)
    search_ms: float  # first plan
    search_ms_total: float  # every plan of the request
    seconds: float
    message: str
    target_kind: str = "STATIC"  # what the target pixel showed when it was picked: STATIC, MOVER, HEAD_FIXED (ground truth)


def _now(head: SimulatedHead) -> float | None:
    """The head clock's time of its latest capture (None in a clean world, where nothing moves on its own)."""
    return None if head.world.is_clean else float(head.last_exposure.start_s)


def true_goal(head: SimulatedHead, point: FloatArray, start: FloatArray, guess: FloatArray) -> tuple[FloatArray, float]:
    """The state that truly centres ``point`` (minimum of the ground-truth eq. 2, no limits) and the error there."""

    def error(x: FloatArray) -> float:
        left, right = head.ground_truth.project(point, (float(x[0]), float(x[1])), centred=True)
        value = float(centring_error(left, right))
        return value if math.isfinite(value) else 1e9

    best = min(
        (minimize(error, x0, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-6, "maxiter": 2000}) for x0 in (start, guess)), key=lambda r: r.fun
    )
    return np.asarray(best.x, dtype=np.float64), float(best.fun)


def _truth_at(head: SimulatedHead, point: FloatArray, state: tuple[float, float]) -> float:
    left, right = head.ground_truth.project(point, state, centred=True)
    return float(centring_error(left, right))


def _record(condition: str, name: str, index: int, head: SimulatedHead, tracked: TrackedPoint, result: CentringResult, goal: FloatArray) -> Request:
    """One request's row; the truth of a target on a mover is where that point of the mover is at the final capture."""
    point = tracked.at(_now(head))
    t = result.target
    start = (t.state.pan, t.state.tilt)
    first = result.saccades[0] if result.saccades else None
    last = result.last
    final_state = (last.reached.pan, last.reached.tilt) if last is not None and last.reached is not None else start
    offset = math.nan
    if result.left is not None:
        true_left = head.ground_truth.project(point, final_state, centred=True)[0]
        offset = float(np.hypot(*(result.left - true_left)))
    limits = head.limits
    first_plan = result.first_plan
    return Request(
        condition=condition,
        controller=name,
        request=index,
        target_left=tuple(t.left.tolist()),  # type: ignore[arg-type]
        target_right=tuple(t.right.tolist()),
        status=result.status.name,
        saccades=len(result.saccades),  # type: ignore[arg-type]
        predicted_px=float(result.predicted_error),
        first_truth_px=_truth_at(head, point, (first.reached.pan, first.reached.tilt)) if first and first.reached else math.nan,
        final_truth_px=_truth_at(head, point, final_state),
        final_sift_px=float(result.achieved_error),
        first_sift_px=float(first.achieved_error) if first else math.nan,
        redetection_offset_px=offset,
        reachable=bool(limits.contains(float(goal[0]), float(goal[1]))) and not tracked.head_fixed,
        true_shift_deg=(float(goal[0] - start[0]), float(goal[1] - start[1])),
        novelty=float(first_plan.novelty) if first_plan is not None else math.nan,
        search_ms=1e3 * (result.saccades[0].search_seconds if result.saccades else result.plan_seconds),
        search_ms_total=1e3 * result.search_seconds,
        seconds=result.total_seconds,
        message=result.message,
        target_kind=tracked.kind.name,
    )


@dataclass
class RunOutput:
    requests: dict[str, list[Request]]  # per controller
    inputs: FloatArray  # life-long observations of the first controller's requests
    outputs: FloatArray
    seconds: float


def run_requests(
    condition: str,
    head: SimulatedHead,
    controllers: dict[str, Planner],
    n: int,
    *,
    options: CentringOptions,
    redetection: RedetectionOptions,
    match: MatchOptions,
    focal: float,
    random_state: int,
    progress: bool,
) -> RunOutput:
    """``n`` requests from home; every controller gets the same targets."""
    extractor = FeatureExtractor()
    rng = np.random.default_rng(random_state)
    head.move_to(*HOME)
    home = extractor.stereo(head.capture())
    home_time = _now(head)
    rows: dict[str, list[Request]] = {name: [] for name in controllers}
    obs_in, obs_out = [], []
    t0 = time.monotonic()
    first = next(iter(controllers))
    with tqdm(total=n, desc=condition, unit="request", disable=not progress) as bar:
        for i in range(n):
            if head.world.is_clean:
                target = random_target(home, rng, match_options=match)
            else:  # things move on their own: each request picks from what the head sees now, and as the controller's
                head.move_to(*HOME)  # random_feature does, a correspondence that kept still in a second look
                home = extractor.stereo(head.capture())
                home_time = _now(head)
                again, refused = head.capture(), set()
                target = random_target(home, rng, match_options=match)
                while not kept_still(extractor, target, again) and len(refused) < 10:
                    refused.add(target.index)
                    target = random_target(home, rng, match_options=match, exclude=refused)
            tracked = TrackedPoint(head.ground_truth, target.left, target.state, home_time)
            point = tracked.world
            mean = 0.5 * (target.left + target.right)
            guess = np.array(HOME) + np.degrees(np.arctan2([-mean[0], -mean[1]], focal))  # a pinhole start for the truth
            goal, _ = true_goal(head, point, np.array(HOME), guess)
            for name, planner in controllers.items():
                head.move_to(*HOME)
                result = centre_feature(head, planner, target, redetection=redetection, extractor=extractor, options=options)
                rows[name].append(_record(condition, name, i, head, tracked, result, goal))
                if name == first:
                    a, u = observations(result)
                    obs_in.append(a)
                    obs_out.append(u)
            bar.update(1)
            done = [r.final_truth_px for r in rows[first]]
            bar.set_postfix(median_px=f"{np.nanmedian(done):.2f}")
    return RunOutput(rows, np.vstack(obs_in) if obs_in else np.empty((0, 8)), np.vstack(obs_out) if obs_out else np.empty((0, 4)), time.monotonic() - t0)


# --- statistics -------------------------------------------------------------------------------


def peak(errors: FloatArray) -> float:
    """Most likely value (px): argmax over [0, 95th percentile] of a Gaussian KDE (Scott's bandwidth); the
    paper's measure. Fewer than 5 errors give their median."""
    e = errors[np.isfinite(errors)]
    if e.size < 5 or np.ptp(e) == 0:
        return float(np.median(e)) if e.size else math.nan
    grid = np.linspace(0.0, float(np.percentile(e, 95)), 600)
    return float(grid[int(np.argmax(gaussian_kde(e)(grid)))])


def _pct(flags: list[bool]) -> float:
    return 100.0 * float(np.mean(flags)) if flags else math.nan


def _median(values: list[float]) -> float:
    arr = np.asarray(values, dtype=np.float64)
    arr = arr[np.isfinite(arr)]
    return float(np.median(arr)) if arr.size else math.nan


def summary(rows: list[Request], deg_per_px: float, success_deg: float) -> dict[str, Any]:
    """The figures a user gets, over every request (the keys of ``SUMMARY_KEYS`` first)."""
    n = len(rows)
    truth_deg = [r.final_truth_px * deg_per_px for r in rows]
    moved = [r for r in rows if r.saccades > 0]
    causes = Counter(r.status for r in rows if r.status != "CENTRED")
    diverged = [r for r in rows if r.status == "DIVERGED"]
    out: dict[str, Any] = {
        "requests": n,
        "success_pct": _pct([d <= success_deg for d in truth_deg]),
        "success_02_pct": _pct([d <= 0.2 for d in truth_deg]),
        "first_success_pct": _pct([r.first_truth_px * deg_per_px <= success_deg for r in rows]),
        "final_truth_median_deg": _median(truth_deg),
        "final_sift_median_px": _median([r.final_sift_px for r in rows]),
        "lost_pct": _pct([r.status == "LOST" for r in rows]),
        "diverged_pct": _pct([r.status == "DIVERGED" for r in rows]),
        "saccades_mean": float(np.mean([r.saccades for r in rows])) if rows else math.nan,
        "saccades_max": int(max((r.saccades for r in rows), default=0)),
        "search_median_ms": _median([r.search_ms for r in rows]),
        # beside them
        "answered_success_pct": _pct([r.status == "CENTRED" and d <= success_deg for r, d in zip(rows, truth_deg)]),
        "final_truth_median_px": _median([r.final_truth_px for r in rows]),
        "final_truth_rms_px": float(np.sqrt(np.nanmean(np.square([r.final_truth_px for r in moved])))) if moved else math.nan,
        "final_truth_p90_px": float(np.nanpercentile([r.final_truth_px for r in rows], 90)) if rows else math.nan,
        "first_sift_peak_px": peak(np.array([r.first_sift_px for r in rows])),
        "first_sift_median_px": _median([r.first_sift_px for r in rows]),
        "first_truth_median_px": _median([r.first_truth_px for r in rows]),
        "failures": dict(causes),
        "diverged_reachable": sum(r.reachable for r in diverged),
        "not_reachable": sum(not r.reachable for r in rows),
        "wrong_redetections": sum(1 for r in rows if r.redetection_offset_px > 3.0),
        "centred_but_off": sum(1 for r, d in zip(rows, truth_deg) if r.status == "CENTRED" and not d <= 2.0 * success_deg),
        "targets_on_movers": sum(r.target_kind == "MOVER" for r in rows),
        "targets_head_fixed": sum(r.target_kind == "HEAD_FIXED" for r in rows),
        "search_total_median_ms": _median([r.search_ms_total for r in rows]),
        "seconds_median": _median([r.seconds for r in rows]),
    }
    out["final_sift_median_deg"] = out["final_sift_median_px"] * deg_per_px
    out["first_sift_peak_deg"] = out["first_sift_peak_px"] * deg_per_px
    return out


# --- figures ----------------------------------------------------------------------------------


def fig_errors(rows: list[Request], deg_per_px: float) -> Any:
    """Fig. 9 per request: final and first-saccade errors (px and degrees), and the gaze shifts."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    final = np.array([r.final_truth_px for r in rows if r.saccades])
    first = np.array([r.first_sift_px for r in rows if np.isfinite(r.first_sift_px)])
    top = max(float(np.nanpercentile(np.r_[final, first], 97)) if final.size + first.size else 5.0, 5.0)
    bins = np.linspace(0, top, 40)
    for values, label, style in ((final, "final, ground truth", "-"), (first, "first saccade, re-detected (the paper's)", "--")):
        if values.size:
            a.hist(
                values[np.isfinite(values)], bins=bins, histtype="step", density=True, ls=style, lw=1.5, label=f"{label} (median {np.nanmedian(values):.2f} px)"
            )
    a.axvline(PAPER["peak_px"], color="k", lw=0.8, ls=":", label="paper's peak 5.5 px")
    a.set_xlabel("centring error ||p_l + p_r|| [px]")
    a.set_ylabel("density")
    a.legend(fontsize=8)
    sec = a.secondary_xaxis("top", functions=(lambda x: x * deg_per_px, lambda d: d / deg_per_px))
    sec.set_xlabel("[deg]")
    shift = np.array([r.true_shift_deg for r in rows])
    if shift.size:
        b.plot(-shift[:, 0], -shift[:, 1], ".", ms=3)
    b.set_xlabel("pan displacement [deg]")
    b.set_ylabel("tilt displacement [deg]")
    b.set_aspect("equal")
    b.set_title("gaze displacements d = s(t) - s(t+1) the targets need")
    return fig


def fig_lifelong(before: list[Request], after: dict[str, list[Request]]) -> Any:
    fig, axes = plt.subplots(1, len(after), figsize=(5.2 * len(after), 3.8), squeeze=False)
    base = np.array([r.first_sift_px for r in before])
    for ax, (name, rows) in zip(axes[0], after.items()):
        e = np.array([r.first_sift_px for r in rows])
        both = np.r_[base, e]
        top = max(float(np.nanpercentile(both, 97)) if np.isfinite(both).any() else 5.0, 2.0)
        bins = np.linspace(0, top, 35)
        ax.hist(e[np.isfinite(e)], bins=bins, histtype="step", density=True, lw=1.5, label=f"{name} (median {np.nanmedian(e):.2f} px)")
        ax.hist(base[np.isfinite(base)], bins=bins, histtype="step", density=True, ls="--", color="gray", label=f"before (median {np.nanmedian(base):.2f} px)")
        ax.set_xlabel("first-saccade error (re-detected) [px]")
        ax.legend(fontsize=8)
    return fig


def fig_baselines(per: dict[str, list[Request]]) -> Any:
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, rows in per.items():
        e = np.sort([r.final_truth_px for r in rows])
        ax.plot(np.maximum(e, 1e-2), np.arange(1, e.size + 1) / e.size, label=f"{name} (median {np.median(e):.2f} px)")
    ax.set_xscale("log")
    ax.set_xlabel("final ground-truth centring error [px]")
    ax.set_ylabel("fraction of requests")
    ax.axvline(PAPER["peak_px"], color="k", lw=0.8, ls=":")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def fig_sweep(ns: list[int], stats: list[dict[str, Any]], success_deg: float) -> Any:
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ns, [s["final_truth_median_deg"] for s in stats], "o-", label="final error, ground truth median")
    ax.plot(ns, [s["first_sift_peak_deg"] for s in stats], "x--", label="first saccade, re-detected peak (the paper's)")
    ax.axhline(success_deg, color="k", lw=0.8, ls=":", label=f"{success_deg:g}° (the paper's accuracy after 300 saccades)")
    ax.set_xlabel("exploratory saccades")
    ax.set_ylabel("centring error [deg]")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return fig


# --- the protocol -----------------------------------------------------------------------------


def _centring_head(rig: str, scene: str, seed: int, world: str) -> SimulatedHead:
    """The head the requests are made with: in ``world``, the scene changed since the exploration (``change_scene``)."""
    head = SimulatedHead(rig, scene, seed=seed, world=world)
    head.change_scene()
    return head


def _focal(head: SimulatedHead) -> float:
    cameras = head.rig.cameras
    return float(np.mean([c.intrinsics.fx for c in cameras] + [c.intrinsics.fy for c in cameras]))


def _summary_table(stats: dict[str, dict[str, Any]]) -> str:
    rows = [
        [
            name,
            s["requests"],
            s["success_pct"],
            s["success_02_pct"],
            s["first_success_pct"],
            s["final_truth_median_deg"],
            s["final_truth_median_px"],
            s["final_sift_median_px"],
            s["lost_pct"],
            s["diverged_pct"],
            s["saccades_mean"],
            s["saccades_max"],
            s["search_median_ms"],
        ]
        for name, s in stats.items()
    ]
    return markdown_table(
        [
            "controller",
            "requests",
            "≤ 0.60° %",
            "≤ 0.20° %",
            "first saccade ≤ 0.60° %",
            "final median [deg]",
            "final median [px]",
            "re-detected median [px]",
            "lost %",
            "diverged %",
            "saccades mean",
            "max",
            "search median [ms]",
        ],
        rows,
    )


def _failures(stats: dict[str, Any]) -> str:
    f = stats["failures"]
    parts = [f"{k.lower().replace('_', ' ')} {v}" for k, v in sorted(f.items())] or ["none"]
    return (
        f"failures: {', '.join(parts)}; diverged although reachable (ground truth): {stats['diverged_reachable']}; "
        f"targets out of reach: {stats['not_reachable']}; wrong re-detections (> 3 px from the truth): "
        f"{stats['wrong_redetections']}"
    )


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    prof = QUICK if args.quick else FULL
    n_main = args.trials or prof.trials
    n_cond = args.condition_trials or prof.condition_trials
    n_life = args.lifelong_trials or prof.lifelong_trials
    n_sweep = args.sweep_trials or prof.sweep_trials
    k_main = args.prototypes if args.prototypes is not None else prof.prototypes
    data_dir = args.data or args.out.parent / "datasets"
    progress = not args.no_progress
    ratio = args.ratio if args.ratio > 0 else None
    match = MatchOptions(ratio=ratio)
    options = CentringOptions(
        tolerance_deg=args.tolerance_deg,
        success_deg=args.success_deg,
        max_saccades=args.max_saccades,
        relooks=args.relooks,
        relook_after_s=args.relook_after_s,
    )
    redetection = RedetectionOptions(match_options=MatchOptions(ratio=args.redetect_ratio if args.redetect_ratio > 0 else None))
    search = SearchOptions()
    wanted = set(args.conditions.split(","))
    rep = Report(args.out, "Centring requests: the paper's sec. 6.2 and 7 on the simulated head, counted per request")
    t_start = time.monotonic()

    def model_for(rig: str, n_saccades: int, extended: int | None = None) -> tuple[ForwardModel, Any, float]:
        spec = DatasetSpec(
            "DS1", rig, args.scene, args.seed + 1, max(extended or n_saccades, n_saccades), (0.0, 0.0), ratio, world=args.world, guided=not args.no_guided
        )
        ds1_ext = dataset(spec, data_dir, progress=progress)
        train = ds1_ext.subset(slice(0, n_saccades))
        model, seconds = trained_model(
            train, f"ds1_{pathlib.Path(rig).stem}_{pathlib.Path(args.scene).stem}_{n_saccades}", data_dir / "models", n_prototypes=k_main, seed=args.seed
        )
        return model, ds1_ext, seconds

    def controllers(model: ForwardModel, head: SimulatedHead, ds1: Any) -> dict[str, Planner]:
        out: dict[str, Planner] = {"forward model": ModelPlanner(model, search)}
        if not args.no_baselines:
            out["geometric"] = GeometricBaseline(_focal(head), head.limits).planner()
            out["direct inverse"] = DirectInverseLearner(head.limits).fit(ds1).planner()
        return out

    model, ds1_ext, fit_seconds = model_for(args.rig, prof.saccades, prof.extended)
    ds1 = ds1_ext.subset(slice(0, prof.saccades))
    rep.metrics["model"] = {
        "saccades": ds1.n_saccades,
        "samples": ds1.n_samples,
        "K": model.n_prototypes_,
        "geometry": model.geometry_ is not None,
        "local_model": model.local_model_,
        "selection_px": model.selection_,
        "pixels_per_degree": model.pixels_per_degree,
        "fit_seconds": fit_seconds,
    }
    rep.section(
        "Forward model",
        (
            f"Trained on DS1: {ds1.n_saccades} saccades, {ds1.n_samples} motion vectors (scene `{args.scene}`, rig "
            f"`{pathlib.Path(args.rig).stem}`); K = {model.n_prototypes_}, D = 40, r = 1, head geometry "
            f"{'fitted' if model.geometry_ is not None else 'none'}, local model `{model.local_model_}` (chosen on held-out DS1 "
            "saccades: " + ", ".join(f"{k} {v:.3f} px" for k, v in model.selection_.items()) + "). The same model file as the "
            f"forward-model report's Table 1. Learned image motion at the centre: {model.pixels_per_degree:.3f} px/deg."
        ),
    )
    rep.metrics["setup"] = {
        "options": asdict(options),
        "search": asdict(search),
        "requests": n_main,
        "condition_requests": n_cond,
        "lifelong_requests": n_life,
        "start": HOME,
    }

    conditions: dict[str, dict[str, Any]] = {}
    all_rows: list[Request] = []
    main_run = None
    head = _centring_head(args.rig, args.scene, args.seed + 100, args.world)
    deg_per_px = math.degrees(1.0 / _focal(head))
    if "main" in wanted:
        main_run = run_requests(
            "main",
            head,
            controllers(model, head, ds1),
            n_main,
            options=options,
            redetection=redetection,
            match=match,
            focal=_focal(head),
            random_state=args.seed + 200,
            progress=progress,
        )
        stats = {name: summary(rows, deg_per_px, options.success_deg) for name, rows in main_run.requests.items()}
        conditions["main"] = stats["forward model"]
        rep.metrics["main"] = {"controllers": stats, "seconds": main_run.seconds, "observations": int(main_run.inputs.shape[0])}
        for rows in main_run.requests.values():
            all_rows.extend(rows)
        fm = stats["forward model"]
        rep.section(
            f"Requests from home after {ds1.n_saccades} exploratory saccades (scene `{args.scene}`)",
            (
                _summary_table(stats)
                + "\n\n"
                + "\n\n".join(f"`{name}`: {_failures(s)}." for name, s in stats.items())
                + f"\n\nEvery request counts, lost and diverged included, against the ground truth; degrees: eq. 2 in px x "
                f"{deg_per_px:.4f} (1/f at the image centre, f = {_focal(head):.1f} px). `≤ 0.60° %` is the share of requests whose "
                f"final state truly centres the target within the bound whatever the answer; the share answered `CENTRED` and "
                f"truly within 0.60° is {fm['answered_success_pct']:.1f} %. The paper's single-saccade measures: first-saccade "
                f"re-detected peak {fm['first_sift_peak_px']:.2f} px = {fm['first_sift_peak_deg']:.3f}° (paper 5.5 px = 0.60°), "
                f"median {fm['first_sift_median_px']:.2f} px. Closed loop: tolerance {options.tolerance_deg:g}°, success "
                f"{options.success_deg:g}°, at most {options.max_saccades} saccades. The baselines run the same loop and "
                "re-detect the target where they themselves expect it."
            ),
        )
        rep.section(
            "Fig. 9: centring errors per request",
            rep.figure(
                fig_errors(main_run.requests["forward model"], deg_per_px),
                "fig9_centring",
                "final (ground truth) and first-saccade (re-detected) errors; gaze shifts the targets need",
            ),
        )
        if len(main_run.requests) > 1:
            rep.section(
                "Baselines on the same requests",
                rep.figure(fig_baselines(main_run.requests), "baselines", "final ground-truth error of every controller, same targets, same closed loop"),
            )

    if "near" in wanted:
        near_head = _centring_head(args.rig, args.near_scene, args.seed + 110, args.world)
        run = run_requests(
            "lab_near",
            near_head,
            controllers(model, near_head, ds1),
            n_cond,
            options=options,
            redetection=redetection,
            match=match,
            focal=_focal(near_head),
            random_state=args.seed + 210,
            progress=progress,
        )
        stats = {name: summary(rows, deg_per_px, options.success_deg) for name, rows in run.requests.items()}
        conditions[pathlib.Path(args.near_scene).stem] = stats["forward model"]
        for rows in run.requests.values():
            all_rows.extend(rows)
        rep.metrics["near"] = {"controllers": stats, "seconds": run.seconds}
        rep.section(
            f"Scene `{args.near_scene}`: nearer objects, the main model unchanged",
            _summary_table(stats) + "\n\n" + "\n\n".join(f"`{name}`: {_failures(s)}." for name, s in stats.items()),
        )

    if "rig" in wanted:
        rig_model, rig_ds1_ext, _ = model_for(args.second_rig, prof.saccades)
        rig_head = _centring_head(args.second_rig, args.scene, args.seed + 120, args.world)
        rig_deg = math.degrees(1.0 / _focal(rig_head))
        run = run_requests(
            pathlib.Path(args.second_rig).stem,
            rig_head,
            controllers(rig_model, rig_head, rig_ds1_ext.subset(slice(0, prof.saccades))),
            n_cond,
            options=options,
            redetection=redetection,
            match=match,
            focal=_focal(rig_head),
            random_state=args.seed + 220,
            progress=progress,
        )
        stats = {name: summary(rows, rig_deg, options.success_deg) for name, rows in run.requests.items()}
        conditions[pathlib.Path(args.second_rig).stem] = stats["forward model"]
        for rows in run.requests.values():
            all_rows.extend(rows)
        rep.metrics["rig"] = {"controllers": stats, "seconds": run.seconds, "resolution_deg": rig_head.limits.resolution}
        rep.section(
            f"Rig `{pathlib.Path(args.second_rig).stem}` (its own {prof.saccades}-saccade DS1; PTU step {rig_head.limits.resolution:g}°)",
            _summary_table(stats) + "\n\n" + "\n\n".join(f"`{name}`: {_failures(s)}." for name, s in stats.items()),
        )

    rep.metrics["conditions"] = {name: {k: s[k] for k in SUMMARY_KEYS} for name, s in conditions.items()}
    if "main" in conditions:
        rep.metrics["summary"] = {k: conditions["main"][k] for k in SUMMARY_KEYS}

    # Fig. 10: life-long learning, each model on fresh requests.
    life: dict[str, list[Request]] = {}
    if main_run is not None and not args.no_lifelong:
        life_stats: dict[str, Any] = {}
        for mode in ("append", "replace"):
            m = copy.deepcopy(model)
            if main_run.inputs.shape[0]:
                m.add_prototypes(main_run.inputs, main_run.outputs, mode=mode)  # type: ignore[arg-type]
            run = run_requests(
                mode,
                _centring_head(args.rig, args.scene, args.seed + 300, args.world),
                {mode: ModelPlanner(m, search)},
                n_life,
                options=options,
                redetection=redetection,
                match=match,
                focal=_focal(head),
                random_state=args.seed + 400,
                progress=progress,
            )
            life[mode] = run.requests[mode]
            all_rows.extend(run.requests[mode])
            life_stats[mode] = summary(run.requests[mode], deg_per_px, options.success_deg) | {
                "observations": int(main_run.inputs.shape[0]),
                "prototypes": m.n_prototypes_,
            }
        rep.metrics["lifelong"] = life_stats
        fm = summary(main_run.requests["forward model"], deg_per_px, options.success_deg)
        rows = [
            [
                "before (main run)",
                model.n_prototypes_,
                fm["first_sift_peak_px"],
                fm["first_sift_median_px"],
                fm["final_truth_median_px"],
                fm["success_pct"],
                fm["saccades_mean"],
            ]
        ]
        rows += [
            [name, s["prototypes"], s["first_sift_peak_px"], s["first_sift_median_px"], s["final_truth_median_px"], s["success_pct"], s["saccades_mean"]]
            for name, s in life_stats.items()
        ]
        rep.section(
            "Fig. 10: life-long learning",
            rep.figure(
                fig_lifelong(main_run.requests["forward model"], life),
                "fig10_lifelong",
                f"first-saccade errors after adding the {main_run.inputs.shape[0]} observations of the main run; dashed: before",
            )
            + "\n\n"
            + markdown_table(
                ["model", "prototypes", "first-saccade peak [px]", "first-saccade median [px]", "final truth median [px]", "≤ 0.60° %", "saccades mean"], rows
            )
            + "\n\nObservations: the target's own motion vector of every re-detected saccade of the main run "
            "(corrections included). Paper: peak 4.5 px = 0.49° after appending 500 observations.",
        )

    # Final error vs number of exploratory saccades.
    if not args.no_sweep and "main" in wanted:
        ns = [n for n in prof.sweep if n <= ds1_ext.n_saccades]
        sweep_stats = []
        for n in ns:
            m, _, _ = model_for(args.rig, n, prof.extended)
            run = run_requests(
                f"{n} saccades",
                _centring_head(args.rig, args.scene, args.seed + 500, args.world),
                {"forward model": ModelPlanner(m, search)},
                n_sweep,
                options=options,
                redetection=redetection,
                match=match,
                focal=_focal(head),
                random_state=args.seed + 600,
                progress=progress,
            )
            sweep_stats.append(summary(run.requests["forward model"], deg_per_px, options.success_deg) | {"prototypes": m.n_prototypes_})
        reach = next((n for n, s in zip(ns, sweep_stats) if s["final_truth_median_deg"] <= options.success_deg), None)
        reach_peak = next((n for n, s in zip(ns, sweep_stats) if s["first_sift_peak_px"] <= PAPER["peak_px"]), None)
        rep.metrics["sweep"] = {
            "saccades": ns,
            "stats": sweep_stats,
            "requests": n_sweep,
            "saccades_to_paper_accuracy": reach,
            "saccades_to_paper_peak": reach_peak,
        }
        rows = [
            [n, s["prototypes"], s["success_pct"], s["final_truth_median_deg"], s["first_sift_peak_px"], s["lost_pct"], s["diverged_pct"], s["saccades_mean"]]
            for n, s in zip(ns, sweep_stats)
        ]
        rep.section(
            "Final error vs number of exploratory saccades",
            rep.figure(fig_sweep(ns, sweep_stats, options.success_deg), "sweep", f"{n_sweep} requests per point")
            + "\n\n"
            + markdown_table(
                ["saccades", "K", "≤ 0.60° %", "final truth median [deg]", "first-saccade peak [px]", "lost %", "diverged %", "saccades mean"], rows
            )
            + f"\n\nThe paper's 0.60° is reached by the final median after **{reach if reach is not None else 'more than ' + str(ns[-1])}** "
            f"exploratory saccades (by the first saccade's re-detected peak, the paper's measure: {reach_peak}; the paper: 300).",
        )

    if "main" in conditions:
        fm = conditions["main"]
        app = rep.metrics.get("lifelong", {}).get("append", {})
        rows = [
            ["requests within 0.60° (final, ground truth)", f"{fm['success_pct']:.1f} %", "-"],
            ["requests within 0.20°", f"{fm['success_02_pct']:.1f} %", "-"],
            ["first saccade within 0.60°", f"{fm['first_success_pct']:.1f} %", "-"],
            ["final median error (ground truth)", f"{fm['final_truth_median_px']:.2f} px = {fm['final_truth_median_deg']:.3f}°", "-"],
            ["first-saccade peak (re-detected)", f"{fm['first_sift_peak_px']:.2f} px = {fm['first_sift_peak_deg']:.3f}°", "5.5 px = 0.60°"],
            ["after appending the trials: first-saccade peak", f"{app.get('first_sift_peak_px', math.nan):.2f} px", "4.5 px = 0.49°"],
            ["lost", f"{fm['lost_pct']:.1f} %", "10.2 % (57 of 557)"],
            ["diverged", f"{fm['diverged_pct']:.1f} %", "11.2 % (70 of 627)"],
            ["saccades per request (mean / max)", f"{fm['saccades_mean']:.2f} / {fm['saccades_max']}", "1 (no correction)"],
            ["search time, first plan (median)", f"{fm['search_median_ms']:.1f} ms", "0.5 s (Matlab)"],
            ["exploratory saccades to 0.60° (final median)", str(rep.metrics.get("sweep", {}).get("saccades_to_paper_accuracy", "n/a")), "300"],
        ]
        for name, s in conditions.items():
            if name != "main":
                rows.append([f"`{name}`: within 0.60° / 0.20°", f"{s['success_pct']:.1f} % / {s['success_02_pct']:.1f} %", "-"])
        rep.sections.insert(0, "## Summary: ours beside the paper\n\n" + markdown_table(["figure", "ours (simulator)", "paper (robot)"], rows) + "\n")
    rep.metrics["seconds"] = time.monotonic() - t_start
    rep.flush()
    _write_requests(args.out / "requests.json", all_rows)
    print(f"report: {args.out / 'report.md'}  ({rep.metrics['seconds']:.0f} s)")
    for name, s in conditions.items():
        print(f"{name}: " + ", ".join(f"{k} {s[k]:.3g}" if isinstance(s[k], float) else f"{k} {s[k]}" for k in SUMMARY_KEYS))
    return 0


def _write_requests(path: pathlib.Path, rows: list[Request]) -> None:
    import json  # noqa: PLC0415

    from report import _jsonable  # noqa: PLC0415

    path.write_text(json.dumps(_jsonable([asdict(r) for r in rows])) + "\n", encoding="utf-8")


if __name__ == "__main__":
    sys.exit(main())
