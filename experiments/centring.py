#!/usr/bin/env python3
"""Reproduce the paper's evaluation of centring saccades (sec. 6.2, 7) on the simulated head.

    python experiments/centring.py            # full protocol: 500 trials, life-long 2 x 500, saccade sweep
    python experiments/centring.py --quick    # about a minute: a smoke profile

The forward model is trained on DS1 (300 exploratory saccades of the ``lab`` scene, the same cached
data set as ``experiments/forward_model.py``; K = 16 000 or all samples if fewer, D = 40, r = 1).
A **trial** picks a random stereo correspondence in the current view, plans a saccade on the model
(minimum search), moves, captures, re-detects the feature and measures eq. 2; a search that does
not converge counts as diverged, the head stays, and another correspondence is chosen (as in the
paper). The head stays where each trial left it, like the robot, so the trials walk over the
whole state space; when a view holds no usable correspondence the head jumps to a random state.
On the same targets (same start state), the geometric baseline (pinhole, the rig's nominal focal
length) and the direct inverse learner (one sample per DS1 saccade) move the head too, measured
the same way. Errors are measured twice: on the re-detected SIFT feature (as the paper) and against
the simulator's ground truth (the target's 3-D point, back-projected at the start, projected at the
reached state; evaluation only). Then the 500 trial observations are appended to, or replace,
prototypes, and each model is evaluated on a fresh run of trials (Fig. 10); finally the centring
error is measured against the number of exploratory saccades (50..600 of the extended DS1).

Writes ``report.md``, ``metrics.json``, ``trials.json`` and PNG figures to ``--out``
(default ``reports/centring``).
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from common import DatasetSpec, dataset
from forward_model import fit
from forward_model import parse_args as forward_model_args
from report import Report, markdown_table, plt
from saccade_controller.baselines import GeometricBaseline, pinhole_target
from saccade_controller.centring import (
    CentringResult,
    CentringStatus,
    CentringTarget,
    RedetectionOptions,
    SearchOptions,
    centre_feature,
    random_target,
    saccade_to,
)
from saccade_controller.direct_inverse import DirectInverseLearner
from saccade_controller.lifelong import observations
from saccade_controller.objective import centring_error
from saccade_learner.forward_model import ForwardModel
from saccade_learner.head import Head, HeadLimits
from saccade_learner.matching import FeatureExtractor, MatchOptions, StereoFeatures
from saccade_learner.samples import SampleSet
from saccade_sim.head import SimulatedHead
from scipy.stats import gaussian_kde
from tqdm import tqdm

FloatArray = npt.NDArray[np.float64]
Controller = Callable[[Head, CentringTarget], CentringResult]

PAPER = {"peak_px": 5.5, "peak_deg": 0.60, "append_peak_px": 4.5, "append_peak_deg": 0.49, "lost_pct": 100 * 57 / 557,
         "diverged_pct": 100 * 70 / 627, "search_s": 0.5}  # fmt: skip
MIN_CORRESPONDENCES = 5  # fewer in view: jump to a random state
EXPLORATION_REACH_DEG = 25.0  # half the side of the exploration box: the largest saccade in the training data
MARGIN_DEG = 20.0  # the walk stays this far inside the limits (else it jumps to a random interior state)


@dataclass(frozen=True)
class Profile:
    saccades: int  # DS1 (paper: 300)
    extended: int  # extended DS1 (paper: 600)
    prototypes: int  # K
    trials: int  # executed trials of the main evaluation (paper: 500)
    lifelong_trials: int  # trials per life-long condition (paper: 500)
    sweep: tuple[int, ...]  # saccade counts of the sweep
    sweep_trials: int


FULL = Profile(300, 600, 16000, 500, 500, (50, 100, 150, 200, 300, 400, 600), 80)
QUICK = Profile(20, 24, 2000, 6, 4, (12, 24), 3)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    fm = forward_model_args([])
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rig", default=fm.rig, help="rig name (config/rigs) or YAML path")
    p.add_argument("--scene", default=fm.scene, help="scene of DS1 and of the trials")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("reports/centring"))
    p.add_argument("--data", type=pathlib.Path, default=None, help="data-set cache directory [OUT/../datasets]")
    p.add_argument("--quick", action="store_true", help="tiny profile: about a minute")
    p.add_argument("--trials", type=int, default=None, help="executed trials of the main evaluation [500]")
    p.add_argument("--lifelong-trials", type=int, default=None, help="trials per life-long condition [500]")
    p.add_argument("--sweep-trials", type=int, default=None, help="trials per point of the saccade sweep [100]")
    p.add_argument("--no-sweep", action="store_true", help="skip the centring error vs number of saccades")
    p.add_argument("--no-all-vectors", action="store_true", help="skip the life-long variant that appends every matched vector")
    p.add_argument("--prototypes", "-K", type=int, default=None, help="K [16000, or all samples if fewer]")
    p.add_argument("--neighbours", "-D", type=int, default=fm.neighbours)
    p.add_argument("--kernel-scale", "-r", type=float, default=fm.kernel_scale)
    p.add_argument("--local-model", choices=("affine", "linear", "average"), default=fm.local_model)
    p.add_argument("--standardize", choices=("auto", "on", "off"), default="auto",
                   help="standardised model inputs; auto: whichever predicts near-centred features of the held-out "
                        "DS1 saccades 301-600 better")  # fmt: skip
    p.add_argument("--ratio", type=float, default=fm.ratio,
                   help=f"Lowe's ratio test in matching and re-detection [{fm.ratio}, as the forward-model experiment]; "
                        "0: the paper's checks alone")  # fmt: skip
    p.add_argument("--redetect-ratio", type=float, default=0.8,
                   help="Lowe's ratio test when re-detecting the target and in its stereo check [0.8]; 0: off")
    p.add_argument("--radius", type=float, default=RedetectionOptions().radius, help="re-detection radius around the prediction [px]")
    p.add_argument("--seed", type=int, default=fm.seed, help="base seed (DS1 uses seed+1, as the forward-model experiment)")
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


# --- one run of trials --------------------------------------------------------------------------


@dataclass(frozen=True)
class Trial:
    """One controller's attempt on one target (JSON row). Angles deg, pixels centred, errors px, times s."""

    condition: str
    controller: str
    trial: int
    start: tuple[float, float]
    target_left: tuple[float, float]
    target_right: tuple[float, float]
    target_consistency_px: float  # target's right pixel vs the ground-truth projection of its left pixel's 3-D point
    status: str
    search_status: str
    predicted_error: float
    achieved_error: float  # re-detected SIFT feature, eq. 2 (NaN when lost)
    truth_error: float  # ground truth, eq. 2 (NaN when not moved or the point is behind a camera)
    redetection_offset_px: float  # re-detected left pixel vs the ground-truth projection (NaN when lost)
    eccentricity_px: float  # ||p_l(t)||: how far from the centre the target started
    pinhole_shift_deg: float  # largest of |pan|, |tilt| change the nominal pinhole head needs (evaluation only)
    truth_keypoints: bool  # the pair after the move has SIFT keypoints within 3 px of the true positions in both images
    displacement: tuple[float, float]  # s(t) - s(t+1), NaN when not moved
    search_seconds: float
    nit: int
    nfev: int


def _truth_error(head: SimulatedHead, point: FloatArray, result: CentringResult) -> tuple[float, float, bool]:
    """Ground-truth eq. 2 at the reached state, the re-detection's left offset from the truth (px), and
    whether SIFT found keypoints within 3 px of the true positions in both images after the move."""
    if result.reached is None or not np.all(np.isfinite(point)):
        return math.nan, math.nan, False
    left, right = head.ground_truth.project(point, result.reached, centred=True)
    error = float(centring_error(left, right))
    offset = math.nan if result.left is None else float(np.hypot(*(result.left - left)))
    after = result.after
    present = after is not None and all(
        len(f) > 0 and bool(np.min(np.hypot(*(f.centred - p).T)) <= 3.0) for f, p in ((after.left, left), (after.right, right))
    )
    return error, offset, present


def _record(condition: str, name: str, index: int, head: SimulatedHead, point: FloatArray, consistency: float,
            focal: float, result: CentringResult) -> Trial:  # fmt: skip
    truth, offset, present = _truth_error(head, point, result)
    d = result.displacement
    s = result.search
    return Trial(
        condition=condition, controller=name, trial=index, start=(result.target.state.pan, result.target.state.tilt),
        target_left=tuple(result.target.left.tolist()), target_right=tuple(result.target.right.tolist()),  # type: ignore[arg-type]
        target_consistency_px=consistency, status=result.status.name,
        search_status="" if s is None else s.status.name, predicted_error=result.predicted_error,
        achieved_error=result.achieved_error, truth_error=truth, redetection_offset_px=offset,
        eccentricity_px=float(np.hypot(*result.target.left)), truth_keypoints=present,
        pinhole_shift_deg=float(np.max(np.abs(np.subtract(pinhole_target(result.target.state.as_array(), result.target.left,
                                                                         result.target.right, focal),
                                                          result.target.state.as_array())))),
        displacement=(math.nan, math.nan) if d is None else (float(d[0]), float(d[1])),
        search_seconds=result.search_seconds, nit=0 if s is None else s.nit, nfev=0 if s is None else s.nfev,
    )  # fmt: skip


@dataclass
class RunOutput:
    trials: dict[str, list[Trial]]  # per controller
    n_attempts: int  # targets given to the primary controller
    n_jumps: int  # random jumps for lack of correspondences
    lifelong_inputs: FloatArray  # target vectors of the primary's centred trials
    lifelong_outputs: FloatArray
    all_inputs: FloatArray  # every matched vector of those saccades (when collected)
    all_outputs: FloatArray
    seconds: float


def run_trials(
    condition: str,
    head: SimulatedHead,
    controllers: dict[str, Controller],
    n_trials: int,
    *,
    extractor: FeatureExtractor,
    match_options: MatchOptions,
    random_state: int,
    focal: float,
    collect_all_vectors: bool = False,
    progress: bool = True,
) -> RunOutput:
    """``n_trials`` executed trials of the first (primary) controller; the others get the same targets.

    The head walks: after each executed trial it stays at the primary's reached state, whose pair
    gives the next target, unless that state lies within ``MARGIN_DEG`` of a limit (or the view has
    fewer than ``MIN_CORRESPONDENCES``): then it jumps to a uniformly random state at least
    ``MARGIN_DEG`` inside the limits. A diverged primary search leaves the head where it is and excludes that
    correspondence; the other controllers only run on targets the primary executed.
    """
    rng = np.random.default_rng(random_state)
    names = list(controllers)
    trials: dict[str, list[Trial]] = {n: [] for n in names}
    obs_in, obs_out, all_in, all_out = [], [], [], []
    before: StereoFeatures = extractor.stereo(head.capture())
    exclude: set[int] = set()
    attempts = jumps = done = 0
    t0 = time.monotonic()
    limits = head.limits
    inner = HeadLimits(limits.pan_min + MARGIN_DEG, limits.pan_max - MARGIN_DEG, limits.tilt_min + MARGIN_DEG,
                       limits.tilt_max - MARGIN_DEG, limits.resolution)  # fmt: skip
    with tqdm(total=n_trials, desc=condition, unit="trial", disable=not progress) as bar:
        while done < n_trials:
            n_matches = len(before.stereo_matches(match_options))
            if n_matches - len(exclude) < 1 or n_matches < MIN_CORRESPONDENCES or not inner.contains(before.state.pan, before.state.tilt):
                head.move_to(*map(float, rng.uniform([inner.pan_min, inner.tilt_min], [inner.pan_max, inner.tilt_max])))
                before, exclude, jumps = extractor.stereo(head.capture()), set(), jumps + 1
                continue
            target = random_target(before, rng, match_options=match_options, exclude=exclude)
            point = head.ground_truth.backproject(0, target.left, target.state, centred=True)
            right_truth = head.ground_truth.project(point, target.state, centred=True)[1]
            consistency = float(np.hypot(*(right_truth - target.right))) if np.all(np.isfinite(right_truth)) else math.nan
            attempts += 1
            primary = controllers[names[0]](head, target)
            trials[names[0]].append(_record(condition, names[0], done, head, point, consistency, focal, primary))
            if primary.reached is None:  # diverged: the head did not move
                exclude.add(target.index)
                continue
            for name in names[1:]:
                head.move_to(target.state.pan, target.state.tilt)
                trials[name].append(_record(condition, name, done, head, point, consistency, focal, controllers[name](head, target)))
            if primary.status == CentringStatus.CENTRED:
                a, u = observations(primary)
                obs_in.append(a)
                obs_out.append(u)
                if collect_all_vectors:
                    a, u = observations(primary, before, use_all_vectors=True, match_options=match_options)
                    all_in.append(a)
                    all_out.append(u)
            assert primary.reached is not None and primary.after is not None
            head.move_to(primary.reached.pan, primary.reached.tilt)
            before, exclude = primary.after, set()
            done += 1
            bar.update(1)
            ok = [t.achieved_error for t in trials[names[0]] if t.status == "CENTRED"]
            bar.set_postfix(median_px=f"{np.median(ok):.2f}" if ok else "-", attempts=attempts)

    def stack(parts: list[FloatArray], width: int) -> FloatArray:
        return np.vstack(parts) if parts else np.empty((0, width))

    return RunOutput(trials, attempts, jumps, stack(obs_in, 8), stack(obs_out, 4), stack(all_in, 8), stack(all_out, 4),
                     time.monotonic() - t0)  # fmt: skip


# --- statistics ---------------------------------------------------------------------------------


def peak(errors: FloatArray) -> float:
    """Most likely value (px) of the errors: argmax over [0, 95th percentile] of a Gaussian KDE (Scott's bandwidth).

    Fewer than 5 errors give their median.
    """
    e = errors[np.isfinite(errors)]
    if e.size < 5 or np.ptp(e) == 0:
        return float(np.median(e)) if e.size else math.nan
    kde = gaussian_kde(e)
    grid = np.linspace(0.0, float(np.percentile(e, 95)), 600)
    return float(grid[int(np.argmax(kde(grid)))])


def _lost_pct(trials: list[Trial]) -> float:
    executed = [t for t in trials if t.status != "DIVERGED"]
    return 100.0 * sum(t.status == "LOST" for t in executed) / len(executed) if executed else math.nan


def _diverged_pct(trials: list[Trial]) -> float:
    return 100.0 * sum(t.status == "DIVERGED" for t in trials) / len(trials) if trials else math.nan


def summary(trials: list[Trial], deg_per_px: float) -> dict[str, Any]:
    """Counts and error statistics of one controller's trials."""
    status = np.array([t.status for t in trials])
    executed = status != "DIVERGED"
    sift = np.array([t.achieved_error for t in trials if t.status == "CENTRED"])
    truth_all = np.array([t.truth_error for t in trials if t.status != "DIVERGED"])
    truth_centred = np.array([t.truth_error for t in trials if t.status == "CENTRED"])
    offsets = np.array([t.redetection_offset_px for t in trials if t.status == "CENTRED"])
    search = np.array([t.search_seconds for t in trials if t.search_status])
    n_exec = int(executed.sum())
    out = {
        "attempts": len(trials), "executed": n_exec, "centred": int(np.sum(status == "CENTRED")),
        "lost": int(np.sum(status == "LOST")), "diverged": int(np.sum(status == "DIVERGED")),
        "lost_pct": 100.0 * float(np.sum(status == "LOST")) / max(n_exec, 1),
        "diverged_pct": 100.0 * float(np.sum(status == "DIVERGED")) / max(len(trials), 1),
        "sift_median_px": float(np.median(sift)) if sift.size else math.nan, "sift_peak_px": peak(sift),
        "truth_median_px": float(np.nanmedian(truth_all)) if truth_all.size else math.nan,
        "truth_peak_px": peak(truth_all),
        "truth_median_centred_px": float(np.nanmedian(truth_centred)) if truth_centred.size else math.nan,
        "truth_p90_px": float(np.nanpercentile(truth_all, 90)) if truth_all.size else math.nan,
        "wrong_redetections": int(np.sum(offsets > 3.0)),
        "lost_without_keypoint": int(sum(1 for t in trials if t.status == "LOST" and not t.truth_keypoints)),
        "lost_pct_inner": _lost_pct([t for t in trials if t.eccentricity_px <= 160.0]),
        "lost_pct_outer": _lost_pct([t for t in trials if t.eccentricity_px > 160.0]),
        "diverged_pct_within_reach": _diverged_pct([t for t in trials if t.pinhole_shift_deg <= EXPLORATION_REACH_DEG]),
        "diverged_pct_beyond_reach": _diverged_pct([t for t in trials if t.pinhole_shift_deg > EXPLORATION_REACH_DEG]),
        "beyond_reach_pct": 100.0 * float(np.mean([t.pinhole_shift_deg > EXPLORATION_REACH_DEG for t in trials])) if trials else math.nan,
        "search_median_s": float(np.median(search)) if search.size else math.nan,
        "nit_median": float(np.median([t.nit for t in trials if t.search_status])) if search.size else math.nan,
        "nfev_median": float(np.median([t.nfev for t in trials if t.search_status])) if search.size else math.nan,
        "diverged_by": {str(s): int(n) for s, n in zip(*np.unique([t.search_status for t in trials if t.status == "DIVERGED"], return_counts=True))},
    }  # fmt: skip
    for key in ("sift_median_px", "sift_peak_px", "truth_median_px", "truth_peak_px"):
        out[key.replace("_px", "_deg")] = out[key] * deg_per_px
    return out


def errors_of(trials: list[Trial], measure: str) -> FloatArray:
    if measure == "sift":
        return np.array([t.achieved_error for t in trials if t.status == "CENTRED"])
    return np.array([t.truth_error for t in trials if t.status != "DIVERGED" and np.isfinite(t.truth_error)])


# --- figures ------------------------------------------------------------------------------------


def _hist(ax: Any, errors: FloatArray, label: str, bins: FloatArray, **kw: Any) -> None:
    ax.hist(errors[np.isfinite(errors)], bins=bins, histtype="step", density=True, label=label, lw=1.5, **kw)


def fig_errors(trials: list[Trial], deg_per_px: float) -> Any:
    """Fig. 9: centring errors (px, with degrees) and gaze displacements."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    sift, truth = errors_of(trials, "sift"), errors_of(trials, "truth")
    top = max(float(np.nanpercentile(np.r_[sift, truth], 97)) if sift.size + truth.size else 10.0, 5.0)
    bins = np.linspace(0, top, 40)
    _hist(a, sift, f"re-detected SIFT (median {np.median(sift):.2f} px)" if sift.size else "re-detected SIFT", bins)
    _hist(a, truth, f"ground truth (median {np.median(truth):.2f} px)" if truth.size else "ground truth", bins, ls="--")
    a.axvline(PAPER["peak_px"], color="k", lw=0.8, ls=":", label="paper's peak 5.5 px")
    a.set_xlabel("centring error ||p_l + p_r|| [px]")
    a.set_ylabel("density")
    a.legend(fontsize=8)
    sec = a.secondary_xaxis("top", functions=(lambda x: x * deg_per_px, lambda d: d / deg_per_px))
    sec.set_xlabel("[deg]")
    d = np.array([t.displacement for t in trials if t.status != "DIVERGED"])
    if d.size:
        b.plot(d[:, 0], d[:, 1], ".", ms=3)
    b.set_xlabel("pan displacement [deg]")
    b.set_ylabel("tilt displacement [deg]")
    b.set_aspect("equal")
    b.set_title("gaze displacements d = s(t) - s(t+1)")
    return fig


def fig_lifelong(before: list[Trial], after: dict[str, list[Trial]]) -> Any:
    """Fig. 10: error distributions after life-long learning, the initial one dashed."""
    fig, axes = plt.subplots(1, len(after), figsize=(5.2 * len(after), 3.8), squeeze=False)
    base = errors_of(before, "sift")
    for ax, (name, trials) in zip(axes[0], after.items()):
        e = errors_of(trials, "sift")
        top = max(float(np.nanpercentile(np.r_[base, e], 97)) if base.size + e.size else 10.0, 5.0)
        bins = np.linspace(0, top, 35)
        _hist(ax, e, f"{name} (median {np.median(e):.2f} px)" if e.size else name, bins)
        _hist(ax, base, f"before (median {np.median(base):.2f} px)" if base.size else "before", bins, ls="--", color="gray")
        ax.set_xlabel("centring error (re-detected SIFT) [px]")
        ax.legend(fontsize=8)
    return fig


def fig_baselines(per: dict[str, list[Trial]]) -> Any:
    """Ground-truth error CDFs of every controller on the same targets."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, trials in per.items():
        e = np.sort(errors_of(trials, "truth"))
        if e.size:
            ax.plot(np.maximum(e, 1e-2), np.arange(1, e.size + 1) / e.size, label=f"{name} (median {np.median(e):.2f} px)")
    ax.set_xscale("log")
    ax.set_xlabel("ground-truth centring error [px]")
    ax.set_ylabel("fraction of trials")
    ax.axvline(PAPER["peak_px"], color="k", lw=0.8, ls=":")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def fig_sweep(ns: list[int], fm: list[dict[str, Any]], di: list[dict[str, Any]]) -> Any:
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ns, [s["sift_peak_px"] for s in fm], "o-", label="forward model: peak (re-detected)")
    ax.plot(ns, [s["sift_median_px"] for s in fm], "o--", label="forward model: median (re-detected)")
    ax.plot(ns, [s["truth_median_px"] for s in fm], "x:", label="forward model: median (ground truth)")
    ax.plot(ns, [s["truth_median_px"] for s in di], "s-", label="direct inverse: median (ground truth)")
    ax.axhline(PAPER["peak_px"], color="k", lw=0.8, ls=":", label="paper's 5.5 px = 0.60° (300 saccades)")
    ax.set_xlabel("exploratory saccades")
    ax.set_ylabel("centring error [px]")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return fig


# --- the protocol -------------------------------------------------------------------------------


def near_centre_error(model: ForwardModel, held_out: SampleSet) -> float:
    """Median predicted eq. 2 error ``||e_l + e_r||`` (px) on held-out vectors that end near-centred (``||p_l + p_r|| < 60``)."""
    out = held_out.outputs
    near = np.hypot(out[:, 0] + out[:, 2], out[:, 1] + out[:, 3]) < 60.0
    if not near.any():
        return math.nan
    e = model.predict(held_out.inputs[near]) - out[near]
    return float(np.median(np.hypot(e[:, 0] + e[:, 2], e[:, 1] + e[:, 3])))


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    prof = QUICK if args.quick else FULL
    n_trials = args.trials or prof.trials
    n_life = args.lifelong_trials or prof.lifelong_trials
    n_sweep = args.sweep_trials or prof.sweep_trials
    k_main = args.prototypes if args.prototypes is not None else prof.prototypes
    data_dir = args.data or args.out.parent / "datasets"
    progress = not args.no_progress
    ratio = args.ratio if args.ratio > 0 else None
    match = MatchOptions(ratio=ratio)
    rep = Report(args.out, "Centring saccades: the paper's sec. 6.2 and 7 on the simulated head")
    t_start = time.monotonic()

    # Data and model.
    spec = DatasetSpec("DS1", args.rig, args.scene, args.seed + 1, prof.extended, (0.0, 0.0), ratio)
    ds1_ext = dataset(spec, data_dir, progress=progress)
    ds1 = ds1_ext.subset(slice(0, prof.saccades))
    held_out = ds1_ext.subset(slice(prof.saccades, ds1_ext.n_saccades))
    common = {"d": args.neighbours, "r": args.kernel_scale, "local_model": args.local_model, "seed": args.seed}
    choice = {}
    for flag in (False, True):
        if args.standardize != "auto" and flag != (args.standardize == "on"):
            continue
        t0 = time.monotonic()
        m = fit(ds1, k_main, standardize=flag, **common)  # type: ignore[arg-type]
        choice[flag] = (m, near_centre_error(m, held_out), time.monotonic() - t0)
    standardize = min(choice, key=lambda f: (choice[f][1] if np.isfinite(choice[f][1]) else math.inf, f))
    model, _, fit_seconds = choice[standardize]
    model_path = model.save(args.out / "ds1.model")
    rep.metrics["model"] = {"saccades": ds1.n_saccades, "samples": ds1.n_samples, "K": model.n_prototypes_, "D": args.neighbours,
                            "r": args.kernel_scale, "local_model": args.local_model, "standardize": standardize,
                            "near_centre_error_px": {("on" if f else "off"): v[1] for f, v in choice.items()},
                            "fit_seconds": fit_seconds, "ratio": ratio, "path": str(model_path)}  # fmt: skip
    rep.section("Forward model", (
        f"Trained on DS1: {ds1.n_saccades} saccades, {ds1.n_samples} motion vectors (scene `{args.scene}`, seed "
        f"{spec.seed}, matching with ratio test {ratio}); K = {model.n_prototypes_}, D = {args.neighbours}, "
        f"r = {args.kernel_scale}, local model `{args.local_model}`, inputs "
        f"{'standardised' if standardize else 'raw (deg, px)'} ({args.standardize}: median predicted eq. 2 error on "
        "held-out vectors of DS1 saccades 301-600 that end within 60 px of centred: "
        + ", ".join(f"{'standardised' if f else 'raw'} {v[1]:.2f} px" for f, v in choice.items())
        + f"). Fit {fit_seconds:.1f} s."))  # fmt: skip

    head = SimulatedHead(args.rig, args.scene, seed=args.seed + 100)
    rig = head.rig
    width = head.image_size[0]
    focal = 0.5 * (rig.cameras[0].intrinsics.fx + rig.cameras[1].intrinsics.fx)
    deg_per_px = math.degrees(math.atan((width / 2) / focal)) / (width / 2)
    extractor = FeatureExtractor()
    search = SearchOptions()
    redetect_ratio = args.redetect_ratio if args.redetect_ratio > 0 else None
    redetection = RedetectionOptions(radius=args.radius, match_options=MatchOptions(ratio=redetect_ratio))
    geometric = GeometricBaseline(focal, head.limits)
    direct = DirectInverseLearner(head.limits).fit(ds1)

    def learned(m: ForwardModel) -> Controller:
        return lambda h, t: centre_feature(h, m, t, search=search, redetection=redetection, extractor=extractor)

    def baseline(policy: Callable[[FloatArray, FloatArray, FloatArray], tuple[float, float]], perception: ForwardModel,
                 verify: bool = True) -> Controller:  # fmt: skip
        return lambda h, t: saccade_to(h, t, policy(t.state.as_array(), t.left, t.right), model=perception,
                                       redetection=redetection, extractor=extractor, verify=verify)  # fmt: skip

    rep.metrics["setup"] = {"focal_px": focal, "deg_per_px": deg_per_px, "search": asdict(search),
                            "redetection": {"radius": redetection.radius, "require_stereo": redetection.require_stereo,
                                            "ratio": redetect_ratio}, "trials": n_trials, "lifelong_trials": n_life}  # fmt: skip

    # Fig. 9 and the baselines on the same targets.
    main_run = run_trials("main", head, {"forward model": learned(model), "geometric": baseline(geometric.target, model),
                                         "direct inverse": baseline(direct.target, model)},
                          n_trials, extractor=extractor, match_options=match, random_state=args.seed + 200, focal=focal,
                          collect_all_vectors=not args.no_all_vectors, progress=progress)  # fmt: skip
    stats = {name: summary(t, deg_per_px) for name, t in main_run.trials.items()}
    rep.metrics["main"] = {"controllers": stats, "attempts": main_run.n_attempts, "jumps": main_run.n_jumps,
                           "seconds": main_run.seconds, "observations": int(main_run.lifelong_inputs.shape[0]),
                           "all_vectors": int(main_run.all_inputs.shape[0])}  # fmt: skip
    fm = stats["forward model"]
    consistency = np.array([t.target_consistency_px for t in main_run.trials["forward model"]])
    rep.section(f"Fig. 9: centring saccades after {ds1.n_saccades} exploratory saccades", rep.figure(
        fig_errors(main_run.trials["forward model"], deg_per_px), "fig9_centring",
        f"left: centring errors over {fm['centred']} re-detected trials; right: gaze displacements of {fm['executed']} executed trials")
        + f"\n\nPeak {fm['sift_peak_px']:.2f} px = {fm['sift_peak_deg']:.3f}° (paper 5.5 px = 0.60°), median "
        f"{fm['sift_median_px']:.2f} px = {fm['sift_median_deg']:.3f}° (re-detected SIFT); ground truth median "
        f"{fm['truth_median_px']:.2f} px over all executed trials. Lost {fm['lost']} of {fm['executed']} "
        f"({fm['lost_pct']:.1f} %; paper 57 of 557, 10.2 %), diverged {fm['diverged']} of {fm['attempts']} attempts "
        f"({fm['diverged_pct']:.1f} %; paper 70 of 627, 11.2 %): {fm['diverged_by']}; {fm['diverged_pct_within_reach']:.1f} % "
        f"of the targets a saccade of at most {EXPLORATION_REACH_DEG:g}° per axis centres (nominal pinhole estimate; the "
        f"largest exploratory saccade), {fm['diverged_pct_beyond_reach']:.1f} % of the {fm['beyond_reach_pct']:.0f} % that "
        "need more (the model never saw such motions). Of the lost, "
        f"{fm['lost_without_keypoint']} had no SIFT keypoint within 3 px of the true position in one of the images after "
        f"the saccade (SIFT did not detect the feature again); lost rate {fm['lost_pct_inner']:.1f} % for targets "
        f"starting within 160 px of the centre, {fm['lost_pct_outer']:.1f} % beyond. Wrong re-detections (> 3 px from "
        f"the truth): {fm['wrong_redetections']}. Targets whose stereo match is off the truth by > 3 px: "
        f"{int(np.sum(consistency > 3))} of {consistency.size}. Search: median {1e3 * fm['search_median_s']:.1f} ms, "
        f"{fm['nit_median']:.0f} iterations, {fm['nfev_median']:.0f} model evaluations (paper: 0.5 s, about 20 "
        f"iterations / 180 evaluations). Degrees: px x {deg_per_px:.4f} (atan((w/2)/f)/(w/2), f = {focal:.1f} px).")  # fmt: skip
    rows = [[name, s["truth_median_px"], s["truth_median_px"] * deg_per_px, s["truth_p90_px"], s["sift_median_px"],
             s["lost_pct"], s["diverged_pct"]] for name, s in stats.items()]  # fmt: skip
    rep.section("Baselines on the same targets", rep.figure(fig_baselines(main_run.trials), "baselines",
                "ground-truth centring error, same targets for every controller")
                + "\n\n" + markdown_table(["controller", "truth median [px]", "[deg]", "truth p90 [px]", "re-detected median [px]",
                                           "lost %", "diverged %"], rows)
                + f"\n\nGeometric baseline: ideal pinhole head, f = {focal:.1f} px (mean nominal fx of the rig), rotation "
                "about the optical centre, no calibration. Direct inverse learner: one sample per DS1 saccade "
                f"({direct.n_samples_} samples; median residual of the best-centred vector {np.median(direct.residual_):.1f} px), "
                "locally weighted linear regression. Baselines are re-detected near the forward model's prediction for "
                "the state they reached (the same perception for every controller), and run only on targets whose "
                "forward-model search converged.")  # fmt: skip

    # Fig. 10: life-long learning, each model on a fresh run of trials.
    conditions: dict[str, tuple[str, FloatArray, FloatArray]] = {
        "append": ("append", main_run.lifelong_inputs, main_run.lifelong_outputs),
        "replace": ("replace", main_run.lifelong_inputs, main_run.lifelong_outputs),
    }
    if not args.no_all_vectors and main_run.all_inputs.shape[0]:
        conditions["append all vectors"] = ("append", main_run.all_inputs, main_run.all_outputs)
    life: dict[str, list[Trial]] = {}
    life_stats: dict[str, Any] = {}
    for i, (name, (mode, a, u)) in enumerate(conditions.items()):
        m = ForwardModel.load(model_path)
        if a.shape[0]:
            m.add_prototypes(a, u, mode=mode)  # type: ignore[arg-type]
        run = run_trials(name, SimulatedHead(args.rig, args.scene, seed=args.seed + 300), {name: learned(m)}, n_life,
                         extractor=extractor, match_options=match, random_state=args.seed + 400, focal=focal, progress=progress)  # fmt: skip
        life[name] = run.trials[name]
        life_stats[name] = summary(run.trials[name], deg_per_px) | {"observations": int(a.shape[0]), "prototypes": m.n_prototypes_}
    rep.metrics["lifelong"] = life_stats
    rows = [["before (main run)", model.n_prototypes_, fm["sift_peak_px"], fm["sift_peak_deg"], fm["sift_median_px"],
             fm["truth_median_px"], fm["lost_pct"], fm["diverged_pct"]]]  # fmt: skip
    rows += [[name, s["prototypes"], s["sift_peak_px"], s["sift_peak_deg"], s["sift_median_px"], s["truth_median_px"],
              s["lost_pct"], s["diverged_pct"]] for name, s in life_stats.items()]  # fmt: skip
    rep.section("Fig. 10: life-long learning", rep.figure(fig_lifelong(main_run.trials["forward model"], life), "fig10_lifelong",
                f"centring errors after adding the {main_run.lifelong_inputs.shape[0]} observations of the main run; dashed: before")
                + "\n\n" + markdown_table(["model", "prototypes", "peak [px]", "peak [deg]", "median [px]", "truth median [px]",
                                           "lost %", "diverged %"], rows)
                + "\n\nEach life-long model is evaluated on its own fresh run of trials (new start, new targets). "
                "`append`/`replace`: the target's own motion vector of every re-detected trial of the main run (the "
                "paper's sec. 7); `append all vectors`: every motion vector matched across those centring saccades. "
                "Paper: peak 4.5 px = 0.49° after appending 500 observations.")  # fmt: skip

    # Centring error vs number of exploratory saccades.
    sweep: dict[str, Any] = {}
    if not args.no_sweep:
        ns = [n for n in prof.sweep if n <= ds1_ext.n_saccades]
        fm_stats, di_stats = [], []
        for n in ns:
            subset = ds1_ext.subset(slice(0, n))
            m = fit(subset, k_main, standardize=standardize, **common)  # type: ignore[arg-type]
            di = DirectInverseLearner(head.limits).fit(subset)
            run = run_trials(f"{n} saccades", SimulatedHead(args.rig, args.scene, seed=args.seed + 500),
                             {"forward model": learned(m), "direct inverse": baseline(di.target, m, verify=False)}, n_sweep,
                             extractor=extractor, match_options=match, random_state=args.seed + 600, focal=focal, progress=progress)  # fmt: skip
            fm_stats.append(summary(run.trials["forward model"], deg_per_px) | {"prototypes": m.n_prototypes_})
            di_stats.append(summary(run.trials["direct inverse"], deg_per_px))
        reach = next((n for n, s in zip(ns, fm_stats) if s["sift_peak_px"] <= PAPER["peak_px"]), None)
        reach_median = next((n for n, s in zip(ns, fm_stats) if s["sift_median_px"] <= PAPER["peak_px"]), None)
        sweep = {"saccades": ns, "forward_model": fm_stats, "direct_inverse": di_stats, "trials": n_sweep,
                 "saccades_to_paper_peak": reach, "saccades_to_paper_peak_by_median": reach_median}  # fmt: skip
        rep.metrics["sweep"] = sweep
        rows = [[n, f["prototypes"], f["sift_peak_px"], f["sift_median_px"], f["truth_median_px"], f["lost_pct"], f["diverged_pct"],
                 d["truth_median_px"]] for n, f, d in zip(ns, fm_stats, di_stats)]  # fmt: skip
        rep.section("Centring error vs number of exploratory saccades", rep.figure(fig_sweep(ns, fm_stats, di_stats), "sweep",
                    f"{n_sweep} trials per point; the direct inverse learner trained on one sample per saccade of the same "
                    "saccades (measured against the ground truth only, without re-detection)")
                    + "\n\n" + markdown_table(["saccades", "K", "peak [px]", "median [px]", "truth median [px]", "lost %",
                                               "diverged %", "direct inverse truth median [px]"], rows)
                    + f"\n\nThe paper's 0.60° (5.5 px peak after 300 saccades) is reached here after "
                    f"**{reach if reach is not None else 'more than ' + str(ns[-1] if ns else 0)}** saccades (peak; by median: "
                    f"{reach_median if reach_median is not None else 'not reached'}).")  # fmt: skip

    # Side by side with the paper.
    app = life_stats.get("append", {})
    rows = [
        [f"peak error after {ds1.n_saccades} saccades", f"{fm['sift_peak_px']:.2f} px = {fm['sift_peak_deg']:.3f}°", "5.5 px = 0.60°"],
        [f"median error after {ds1.n_saccades} saccades (re-detected / truth)", f"{fm['sift_median_px']:.2f} / {fm['truth_median_px']:.2f} px", "-"],
        ["peak after appending the trials", f"{app.get('sift_peak_px', math.nan):.2f} px = {app.get('sift_peak_deg', math.nan):.3f}°", "4.5 px = 0.49°"],
        ["median after appending / replacing", (f"{app.get('sift_median_px', math.nan):.2f} / "
                                                f"{life_stats.get('replace', {}).get('sift_median_px', math.nan):.2f} px"), "-"],
        ["lost features", f"{fm['lost_pct']:.1f} %", "10.2 % (57 of 557)"],
        ["diverged searches", f"{fm['diverged_pct']:.1f} %", "11.2 % (70 of 627)"],
        ["search time per trial (median)", f"{1e3 * fm['search_median_s']:.1f} ms", "0.5 s (Matlab)"],
        ["saccades to reach 0.60°", str(sweep.get("saccades_to_paper_peak", "n/a")), "300"],
        ["geometric baseline, truth median", f"{stats['geometric']['truth_median_px']:.2f} px", "-"],
        ["direct inverse learner, truth median", f"{stats['direct inverse']['truth_median_px']:.2f} px", "40 000-70 000 trials needed"],
    ]  # fmt: skip
    rep.sections.insert(0, "## Summary: ours beside the paper\n\n" + markdown_table(["figure", "ours (simulator)", "paper (robot)"], rows) + "\n")
    rep.metrics["seconds"] = time.monotonic() - t_start
    rep.flush()
    _write_trials(args.out / "trials.json", main_run.trials, life)
    print(f"report: {args.out / 'report.md'}  ({rep.metrics['seconds']:.0f} s)")
    for name, s in stats.items():
        print(f"{name}: truth median {s['truth_median_px']:.2f} px, re-detected median {s['sift_median_px']:.2f} px, "
              f"peak {s['sift_peak_px']:.2f} px, lost {s['lost_pct']:.1f} %, diverged {s['diverged_pct']:.1f} %")  # fmt: skip
    return 0


def _write_trials(path: pathlib.Path, *runs: dict[str, list[Trial]]) -> None:
    import json  # noqa: PLC0415

    from report import _jsonable  # noqa: PLC0415

    rows = [asdict(t) for run in runs for trials in run.values() for t in trials]
    path.write_text(json.dumps(_jsonable(rows)) + "\n", encoding="utf-8")


if __name__ == "__main__":
    sys.exit(main())
