#!/usr/bin/env python3
"""Reproduce the paper's forward-model experiments (sec. 4, 4.1, 6.1) on the simulated head.

    python experiments/forward_model.py                # full protocol (DS1/DS2 300 saccades, DS3, K=16000)
    python experiments/forward_model.py --quick        # a one-minute smoke profile
    python experiments/forward_model.py --sweep-r --sweep-d   # also the paper's r and D sweeps

Writes ``report.md``, ``metrics.json`` and PNG figures to ``--out`` (default
``reports/forward_model``): Table 1 (RMS and median per coordinate on DS1/DS2/DS3 after training on
DS1) beside the paper's numbers, what was tried to make the model generalise (the paper's model,
our earlier metric, the fitted head geometry with and without prototypes on its residuals), the
error against the model's own confidence (its novelty), RMS vs K (Figs. 7, 8 left), RMS vs number
of saccades (Fig. 8 right), visited states (Fig. 3), the gaze shifts exploration made against
those centring needs (Fig. 4), predicted vs actual motion vectors on a stereo pair (Fig. 6). The
Table 1 model is the default ``ForwardModel`` (every choice made on held-out DS1 saccades, never on
DS2 or DS3), cached with the data sets in ``--data``: ``experiments/centring.py`` evaluates the very
same model file.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import pathlib
import pickle
import sys
import time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from common import (
    COORDINATES,
    DatasetSpec,
    coordinate_rms,
    dataset,
    dataset_truth,
    ground_truth_errors,
    matching_comparison,
    no_motion_prediction,
    trained_model,
    true_vectors,
)
from report import Report, markdown_table, plt
from tqdm import tqdm

from saccade_model.forward_model import ForwardModel
from saccade_model.head_geometry import HeadGeometry
from saccade_model.samples import SampleSet

PAPER_TABLE1 = {
    "DS1": (2.2118, 1.9747, 2.2252, 1.9905),
    "DS2": (5.1275, 4.4339, 5.1701, 4.4349),
    "DS3": (6.6577, 6.3325, 6.6814, 6.3254),
}
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Profile:
    saccades: int  # DS1, DS2, DS3 saccades (paper: 300)
    extended: int  # DS1 extended for the saccade sweep (paper: 600)
    prototypes: int  # K (paper: 16 000)
    k_values: tuple[int, ...]
    saccade_values: tuple[int, ...]
    r_values: tuple[float, ...]
    d_values: tuple[int, ...]


FULL = Profile(
    300,
    600,
    16000,
    (500, 1000, 2000, 4000, 8000, 16000, 32000, 0),
    (50, 75, 100, 150, 200, 300, 400, 500, 600),
    tuple(np.round(np.arange(0.2, 2.01, 0.2), 1)),
    (10, 20, 30, 40, 50, 60),
)
QUICK = Profile(24, 24, 1500, (250, 0), (12, 24), (0.6, 1.6), (20, 40))


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rig", default="bumblebee_ptu_d46", help="rig name (config/rigs) or YAML path")
    p.add_argument("--scene", default="lab", help="scene of DS1/DS2 (name or YAML path)")
    p.add_argument("--near-scene", default="lab_near", help="scene of DS3, with nearer objects")
    p.add_argument(
        "--world",
        default="clean",
        help="what real cameras and rooms add (saccade_sim.world): clean, messy, a "
        "phenomenon, a comma-separated combination or a world file [clean: the paper's protocol]",
    )
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("reports/forward_model"))
    p.add_argument("--data", type=pathlib.Path, default=None, help="data-set cache directory [OUT/../datasets]")
    p.add_argument("--quick", action="store_true", help="small data sets and K: about a minute")
    p.add_argument("--saccades", type=int, default=None, help="saccades per data set [300]")
    p.add_argument("--prototypes", "-K", type=int, default=None, help="K [16000, or all samples if fewer]")
    p.add_argument("--neighbours", "-D", type=int, default=40)
    p.add_argument("--kernel-scale", "-r", type=float, default=1.0)
    p.add_argument(
        "--local-model",
        choices=("auto", "affine", "linear", "average"),
        default="auto",
        help="local model of the prototypes [auto: chosen on held-out DS1 saccades]",
    )
    p.add_argument(
        "--geometry", choices=("auto", "fit", "none"), default="auto", help="fitted head geometry under the prototypes [auto: chosen on held-out DS1 saccades]"
    )
    p.add_argument("--sweep-r", action="store_true", help="also sweep r in 0.2..2.0 (the paper's choice of r)")
    p.add_argument("--sweep-d", action="store_true", help="also sweep D in 10..60")
    p.add_argument("--no-k-sweep", action="store_true")
    p.add_argument("--no-saccade-sweep", action="store_true")
    p.add_argument("--ratio", type=float, default=0.6, help="Lowe's ratio test on top of the paper's mutual checks [0.6]; 0: the paper's checks alone")
    p.add_argument("--no-guided", action="store_true", help="the learner's unique matches alone, without the guided second look at each saccade")
    p.add_argument("--seed", type=int, default=0, help="base seed: DS1/DS2/DS3 use seed+1, +2, +3")
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


class _SharedGeometryModel(ForwardModel):
    """A :class:`ForwardModel` whose head-geometry fits are shared by the report's variants.

    The geometry fit depends only on the samples it is given and its seed (it is deterministic), and
    the variants compared here train on the same DS1: each distinct fit runs once (it is most of the
    report's time), and every variant gets a copy of exactly the geometry it would have fitted.
    """

    _fitted: ClassVar[dict[tuple[str, str], HeadGeometry]] = {}
    requested: ClassVar[int] = 0  # geometry fits the variants asked for (len(_fitted) of them ran)

    def _fit_geometry(self, a: FloatArray, u: FloatArray, start: HeadGeometry | None = None) -> HeadGeometry:
        _SharedGeometryModel.requested += 1
        begun = "" if start is None else hashlib.sha256(pickle.dumps(start)).hexdigest()
        key = (hashlib.sha256(a.tobytes() + u.tobytes()).hexdigest() + begun, repr(self.random_state))
        if key not in self._fitted:
            self._fitted[key] = super()._fit_geometry(a, u, start)
        return copy.deepcopy(self._fitted[key])


def fit(train: SampleSet, k: int, seed: int, **params: Any) -> ForwardModel:
    """A forward model of ``train`` with ``k`` prototypes (capped at the samples; 0: all) and ``params``."""
    k_eff = 0 if k == 0 or k >= train.n_samples else k
    return _SharedGeometryModel(n_prototypes=k_eff, random_state=seed, **params).fit(train.inputs, train.outputs)


def medians(model: ForwardModel, sets: dict[str, SampleSet]) -> dict[str, FloatArray]:
    """Median absolute error per output coordinate [px]."""
    return {name: np.median(np.abs(model.predict(s.inputs) - s.outputs), axis=0) for name, s in sets.items()}


def evaluate(model: ForwardModel, sets: dict[str, SampleSet]) -> dict[str, FloatArray]:
    return {name: coordinate_rms(model.predict(s.inputs), s.outputs) for name, s in sets.items()}


def table1(rms: dict[str, FloatArray], med: dict[str, FloatArray] | None = None) -> str:
    rows = []
    for name, values in rms.items():
        row = [f"{name} (ours)", *values, float(np.mean(values))]
        if med is not None:
            row.append(float(np.mean(med[name])))
        rows.append(row)
        if name in PAPER_TABLE1:
            rows.append([f"{name} (paper)", *PAPER_TABLE1[name], float(np.mean(PAPER_TABLE1[name]))] + (["-"] if med is not None else []))
    return markdown_table(["data set", *[f"RMS {c}" for c in COORDINATES], "mean RMS"] + (["median"] if med is not None else []), rows)


def fig_states(ds1_ext: SampleSet, counts: list[int], half_box: FloatArray, limits: Any) -> Any:
    states = ds1_ext.states
    fig, axes = plt.subplots(1, len(counts), figsize=(4 * len(counts), 2.6), sharey=True)
    for ax, n in zip(np.atleast_1d(axes), counts):
        s = states[: n + 1]
        ax.plot(s[:, 0], s[:, 1], ".", ms=3)
        ax.set_xlim(limits.pan_min, limits.pan_max)
        ax.set_ylim(limits.tilt_min, limits.tilt_max)
        ax.set_title(f"{n} saccades")
        ax.set_xlabel("pan [deg]")
    np.atleast_1d(axes)[0].set_ylabel("tilt [deg]")
    c = states[min(counts[0], len(states) - 1)]
    np.atleast_1d(axes)[0].add_patch(plt.Rectangle((c[0] - half_box[0], c[1] - half_box[1]), 2 * half_box[0], 2 * half_box[1], fill=False, ls="--", color="k"))
    return fig


def needed_shifts(rig: str, scene: str, n: int, seed: int) -> FloatArray:
    """Gaze displacements ``d = s(t) - s(t+1)`` [deg] that truly centre ``n`` random visible features seen from home
    (ground truth: the state minimising the true eq. 2; evaluation only)."""
    from scipy.optimize import minimize  # noqa: PLC0415

    from saccade_controller.objective import centring_error  # noqa: PLC0415
    from saccade_sim.head import SimulatedHead  # noqa: PLC0415

    head = SimulatedHead(rig, scene, seed=seed)
    truth = head.ground_truth
    w, h = head.image_size
    rng = np.random.default_rng(seed)
    pixels = rng.uniform([-w / 2 + 2, -h / 2 + 2], [w / 2 - 2, h / 2 - 2], (n, 2))
    points = truth.backproject(0, pixels, (0.0, 0.0), centred=True)
    out = []
    for point in points[np.all(np.isfinite(points), axis=1)]:

        def error(x: FloatArray, p: FloatArray = point) -> float:
            left, right = truth.project(p, (float(x[0]), float(x[1])), centred=True)
            value = float(centring_error(left, right))
            return value if np.isfinite(value) else 1e9

        best = minimize(error, np.zeros(2), method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-4})
        if best.fun < 1.0:
            out.append(-best.x)
    return np.array(out).reshape(-1, 2)


def fig_displacements(ds1_ext: SampleSet, needed: FloatArray) -> Any:
    d = ds1_ext.start_states - ds1_ext.end_states
    fig, ax = plt.subplots(figsize=(4.8, 4.2))
    ax.plot(d[:, 0], d[:, 1], ".", ms=3, label=f"exploration ({len(d)} saccades)")
    if needed.size:
        ax.plot(needed[:, 0], needed[:, 1], "x", ms=3, color="C3", label="centring a visible feature needs")
    ax.set_xlabel("pan displacement [deg]")
    ax.set_ylabel("tilt displacement [deg]")
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title("gaze displacements d = s(t) - s(t+1)")
    return fig


def coverage(ds1_ext: SampleSet, needed: FloatArray) -> dict[str, Any]:
    """How much of what centring needs the exploration covers: per axis, the explored range (99th percentile of
    |d|) against the needed shifts, and the share of needed shifts within the explored range on both axes."""
    d = np.abs(ds1_ext.start_states - ds1_ext.end_states)
    reach = np.percentile(d, 99, axis=0) if d.size else np.zeros(2)
    need = np.abs(needed)
    inside = np.all(need <= reach, axis=1) if need.size else np.zeros(0, bool)
    return {
        "explored_p99_deg": reach,
        "needed_max_deg": need.max(axis=0) if need.size else np.zeros(2),
        "needed_p99_deg": np.percentile(need, 99, axis=0) if need.size else np.zeros(2),
        "covered_pct": 100.0 * float(inside.mean()) if inside.size else float("nan"),
    }


def fig_k_sweep(k_labels: list[str], per_set: dict[str, list[FloatArray]]) -> Any:
    fig, axes = plt.subplots(1, 5, figsize=(19, 3.4))
    marks = {"DS1": "o-", "DS2": "x-", "DS3": "s-"}
    x = np.arange(len(k_labels))
    for c, ax in enumerate(axes[:4]):
        for name, values in per_set.items():
            ax.plot(x, [v[c] for v in values], marks.get(name, ".-"), label=name)
        ax.set_title(f"RMS {COORDINATES[c]} [px]")
        ax.set_xticks(x, k_labels, rotation=45)
    axes[0].legend()
    mean = np.mean([[np.mean(v) for v in per_set[n]] for n in ("DS2", "DS3") if n in per_set], axis=0)
    axes[4].plot(x, mean, "k.-")
    axes[4].set_title("mean over coordinates, DS2 and DS3 (Fig. 8 left)")
    axes[4].set_xticks(x, k_labels, rotation=45)
    for ax in axes:
        ax.set_xlabel("K (prototypes)")
    return fig


def fig_vectors(sets: dict[str, SampleSet], model: ForwardModel, rig: str, scene: str, seed: int) -> tuple[Any, dict[str, Any]]:
    """Fig. 6: a DS2 saccade near the paper's (pan +14, tilt +24 deg); actual vs predicted vectors."""
    from saccade_sim.head import SimulatedHead  # noqa: PLC0415

    ds = sets["DS2"]
    moves = ds.end_states - ds.start_states
    counts = np.bincount(ds.saccade_index, minlength=ds.n_saccades)
    score = np.hypot(np.abs(moves[:, 0]) - 14, np.abs(moves[:, 1]) - 24) - 0.02 * counts
    t = int(np.argmin(score))
    one = ds.subset([t])
    keep = np.random.default_rng(seed).permutation(one.n_samples)[:150]  # a readable number of vectors
    pred = model.predict(one.inputs[keep])
    one_inputs, one_outputs = one.inputs[keep], one.outputs[keep]
    head = SimulatedHead(rig, scene, seed=seed, initial_state=tuple(map(float, one.start_states[0])))
    pair = head.capture()
    size = pair.image_size
    centre = np.array([(size[0] - 1) / 2, (size[1] - 1) / 2])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    for side, (ax, image) in enumerate(zip(axes, (pair.left, pair.right))):
        ax.imshow(image, cmap="gray", vmin=0, vmax=255)
        p0 = one_inputs[:, 4 + 2 * side : 6 + 2 * side] + centre
        p1 = one_outputs[:, 2 * side : 2 * side + 2] + centre
        q1 = pred[:, 2 * side : 2 * side + 2] + centre
        for a, b, q in zip(p0, p1, q1):
            ax.plot([a[0], b[0]], [a[1], b[1]], "-", color="yellow", lw=1.2)
            ax.plot([a[0], q[0]], [a[1], q[1]], "-", color="blue", lw=0.9)
        ax.plot(p0[:, 0], p0[:, 1], "o", ms=2.5, color="yellow")
        ax.set_title(("left", "right")[side])
        ax.axis("off")
    fig.suptitle(
        f"DS2 saccade {t}: pan {moves[t, 0]:+.1f} deg, tilt {moves[t, 1]:+.1f} deg, {len(pred)} of {one.n_samples} vectors (yellow: actual, blue: predicted)"
    )
    rms = coordinate_rms(model.predict(one.inputs), one.outputs)
    return fig, {"saccade": t, "pan_change": moves[t, 0], "tilt_change": moves[t, 1], "vectors": len(pred), "rms": rms}


def error_by_novelty(model: ForwardModel, sets: dict[str, SampleSet], bins: int = 5) -> dict[str, Any]:
    """Error against the model's own confidence: per novelty quintile (over DS2 and DS3 together), median and RMS [px]."""
    rows: dict[str, Any] = {}
    for name in ("DS2", "DS3"):
        s = sets[name]
        novelty = model.novelty(s.inputs)
        error = np.sqrt(np.sum((model.predict(s.inputs) - s.outputs) ** 2, axis=1) / 4)
        edges = np.percentile(novelty, np.linspace(0, 100, bins + 1))
        which = np.clip(np.searchsorted(edges, novelty, side="right") - 1, 0, bins - 1)
        rows[name] = [
            {
                "novelty": f"{edges[b]:.2f}-{edges[b + 1]:.2f}",
                "median": float(np.median(error[which == b])),
                "rms": float(np.sqrt(np.mean(error[which == b] ** 2))),
            }
            for b in range(bins)
        ]
    return rows


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    prof = QUICK if args.quick else FULL
    n_sacc = args.saccades or prof.saccades
    n_ext = max(prof.extended if args.saccades is None else 2 * n_sacc, n_sacc)
    k_main = args.prototypes if args.prototypes is not None else prof.prototypes
    data_dir = args.data or args.out.parent / "datasets"
    progress = not args.no_progress
    rep = Report(args.out, "Forward model: the paper's sec. 6.1 on the simulated head")
    t_start = time.monotonic()

    ratio = args.ratio if args.ratio > 0 else None
    specs = {
        "DS1": DatasetSpec("DS1", args.rig, args.scene, args.seed + 1, n_ext, (0.0, 0.0), ratio, world=args.world, guided=not args.no_guided),
        "DS2": DatasetSpec("DS2", args.rig, args.scene, args.seed + 2, n_sacc, (20.0, -10.0), ratio, world=args.world, guided=not args.no_guided),
        "DS3": DatasetSpec("DS3", args.rig, args.near_scene, args.seed + 3, n_sacc, (0.0, 0.0), ratio, world=args.world, guided=not args.no_guided),
    }
    t0 = time.monotonic()
    ds1_ext = dataset(specs["DS1"], data_dir, progress=progress)
    sets = {
        "DS1": ds1_ext.subset(slice(0, n_sacc)),
        "DS2": dataset(specs["DS2"], data_dir, progress=progress),
        "DS3": dataset(specs["DS3"], data_dir, progress=progress),
    }
    gen_seconds = time.monotonic() - t0
    truths = {n: dataset_truth(specs[n], data_dir, s) for n, s in sets.items()}
    scored = {n: true_vectors(s, truths[n]) for n, s in sets.items()}  # the vectors the ground truth calls true
    rejected = {n: sum(r.n_rejected for r in s.records) for n, s in sets.items()}
    rows = [
        [
            n,
            s.n_saccades,
            s.n_samples,
            s.n_samples / max(s.n_saccades, 1),
            f"{rejected[n] / max(rejected[n] + s.n_samples, 1):.1%}",
            f"{1 - truths[n].mean():.2%}",
            specs[n].scene,
        ]
        for n, s in sets.items()
    ]
    rep.metrics["world"] = args.world
    rep.metrics["datasets"] = {
        n: {
            "saccades": s.n_saccades,
            "samples": s.n_samples,
            "scene": specs[n].scene,
            "seed": specs[n].seed,
            "rejected": rejected[n],
            "kept_false": int(np.sum(~truths[n])),
        }
        for n, s in sets.items()
    }
    rep.section(
        f"Data sets (world `{args.world}`)",
        markdown_table(
            ["set", "saccades", "motion vectors", "per saccade", "matches not explained (left out)", "kept but false (ground truth)", "scene"], rows, ".1f"
        )
        + "\n\nPaper: DS1 31 715, DS2 29 525, DS3 20 448 motion vectors from 300 saccades each. Exploration box: "
        'the field of view, learned from the motion vectors (`ExplorationPlanner(box_side="auto")`).'
        f"\nGenerated or loaded in {gen_seconds:.0f} s (cache: `{data_dir.name}`).",
    )

    # Matching quality against the simulator's ground truth (evaluation only).
    truth = {n: ground_truth_errors(s, specs[n].rig, specs[n].scene) for n, s in sets.items()}
    compare = matching_comparison(args.rig, args.scene, ratio or 0.8, 6 if args.quick else 12, args.seed + 7)
    rep.metrics["matching"] = {
        "datasets": {n: {"outlier_rate": float(np.nanmean(e > 10)), "median_error_px": float(np.nanmedian(e))} for n, e in truth.items()},
        "comparison": compare,
    }
    rep.section(
        "Motion vectors against the simulator's ground truth",
        markdown_table(
            ["set", "outliers (> 10 px)", "median error [px]"], [[n, f"{100 * np.nanmean(e > 10):.3f} %", float(np.nanmedian(e))] for n, e in truth.items()]
        )
        + "\n\nSame trajectory start, matched two ways:\n\n"
        + markdown_table(
            ["matching", "vectors per saccade", "outliers (> 10 px)", "RMS error [px]"],
            [[k, v["vectors_per_saccade"], f"{100 * v['outlier_rate']:.2f} %", v["rms_px"]] for k, v in compare.items()],
            ".1f",
        )
        + "\n\nThe paper's forward-backward mutual checks alone let features that left the view pair up with "
        "look-alikes that entered it; every such false vector is hundreds of pixels off and dominates an RMS. "
        f"Our data sets add Lowe's ratio test ({ratio if ratio else 'off'}; `--ratio 0` restores the paper's checks). "
        "The false matches left in DS2 and DS3 are in every RMS below; the medians are free of them.",
    )

    # Table 1: the model every user gets (the same file as the centring report's).
    params = {"n_neighbours": args.neighbours, "kernel_scale": args.kernel_scale, "local_model": args.local_model, "geometry": args.geometry}
    defaults = params == {"n_neighbours": 40, "kernel_scale": 1.0, "local_model": "auto", "geometry": "auto"}
    name = f"ds1_{pathlib.Path(args.rig).stem}_{pathlib.Path(args.scene).stem}_{n_sacc}"
    model, fit_seconds = trained_model(sets["DS1"], name, data_dir / "models", n_prototypes=k_main, seed=args.seed, **({} if defaults else params))
    rms, med = evaluate(model, sets), medians(model, sets)
    true_rms, true_med = evaluate(model, scored), medians(model, scored)
    model.save(args.out / "ds1.model")
    rep.metrics["table1"] = {
        "ours": rms,
        "median": med,
        "true_vectors": {"rms": true_rms, "median": true_med},
        "paper": PAPER_TABLE1,
        "K": model.n_prototypes_,
        "D": args.neighbours,
        "r": args.kernel_scale,
        "geometry": model.geometry_ is not None,
        "local_model": model.local_model_,
        "selection_px": model.selection_,
        "fit_seconds": fit_seconds,
    }
    geometry_note = ""
    if model.geometry_ is not None:
        g = model.geometry_.parameters()
        geometry_note = (
            f" The fitted head geometry (no calibration, from the DS1 motion vectors alone): focal lengths "
            f"{g['left_fx']:.1f}/{g['left_fy']:.1f} px (left), {g['right_fx']:.1f}/{g['right_fy']:.1f} px (right), "
            f"radial distortion k1 {g['left_k1']:.3f}/{g['right_k1']:.3f}, left camera "
            f"{np.hypot(g['mount_x'], np.hypot(g['mount_y'], g['mount_z'])):.2f} baselines from the tilt axis."
        )
    rep.section(
        "Table 1: prediction error after training on DS1 [px]",
        table1(rms, med) + f"\n\nK = {model.n_prototypes_}, D = {args.neighbours}, r = {args.kernel_scale}; head "
        f"geometry {'fitted' if model.geometry_ is not None else 'none'}, local model `{model.local_model_}`, chosen "
        "on held-out DS1 saccades (a random fifth, then refitted on all of DS1): "
        + ", ".join(f"{k} {v:.3f} px" for k, v in model.selection_.items())
        + " (trimmed RMS, the 99 % best-predicted "
        f"vectors). Fit {fit_seconds:.1f} s (0: loaded from the cache). DS1 is the training set, as in the paper. "
        "`median` is the median absolute error over the four coordinates."
        + geometry_note
        + "\n\nOn the motion vectors the ground truth calls true (both images move as the static world makes them "
        "move, to 3 px: no false match, nothing that moved on its own; `experiments/world_truth.py`):\n\n" + table1(true_rms, true_med),
    )

    # What was tried: the paper's model, our earlier default, the geometry with and without prototypes on its residuals.
    tried: dict[str, tuple[str, dict[str, Any]]] = {
        "paper: raw inputs, linear C a (eq. 6, 9)": ("none", {"input_space": "paper", "local_model": "linear"}),
        "paper: raw inputs, affine": ("none", {"input_space": "paper", "local_model": "affine"}),
        "motion metric, affine (our earlier default)": ("none", {"local_model": "affine"}),
        "motion metric, linear": ("none", {"local_model": "linear"}),
        "motion metric, linear, disparity weight 0.1": ("none", {"local_model": "linear", "disparity_weight": 0.1}),
        "standardised inputs, affine": ("none", {"local_model": "affine", "standardize": True}),
        "geometry + affine prototypes": ("fit", {"local_model": "affine"}),
        "geometry + weighted-average prototypes": ("fit", {"local_model": "average"}),
    }
    rows, tried_metrics = [], {}
    for label, (geometry, kw) in tqdm(tried.items(), desc="variants", disable=not progress):
        m = fit(sets["DS1"], k_main, args.seed, geometry=geometry, n_neighbours=args.neighbours, kernel_scale=args.kernel_scale, **kw)
        r, md = evaluate(m, sets), medians(m, sets)
        tried_metrics[label] = {"rms": r, "median": md}
        rows.append([label, *[f"{np.mean(r[n]):.2f} / {np.mean(md[n]):.2f}" for n in sets]])
    geo_only = ForwardModel(n_prototypes=1, geometry="fit", local_model="average", random_state=args.seed)
    geo_only.fit(sets["DS1"].inputs, sets["DS1"].outputs)
    geo_only.prototype_outputs_[:] = 0.0  # the geometry alone: a residual of zero everywhere
    r, md = evaluate(geo_only, sets), medians(geo_only, sets)
    tried_metrics["geometry alone"] = {"rms": r, "median": md}
    rows.append(["geometry alone (no prototypes)", *[f"{np.mean(r[n]):.2f} / {np.mean(md[n]):.2f}" for n in sets]])
    rows.insert(0, ["no motion, p(t+1) = p(t)", *[f"{np.mean(coordinate_rms(no_motion_prediction(s.inputs), s.outputs)):.2f}" for s in sets.values()]])
    rep.metrics["tried"] = tried_metrics
    rep.section(
        "What was tried to make the model generalise (mean RMS / mean median over the four coordinates) [px]",
        markdown_table(["model", *sets], rows) + "\n\nThe paper's model interpolates between prototypes; DS3's nearer objects bring disparities, and with them "
        "parallax, that DS1 never showed, so every local model extrapolates there and misses by tens of pixels. "
        "Reweighting the metric (disparity weight), standardising or changing the local model does not fix it. The "
        "physics does: a global model of the head (two pinhole cameras with lens distortion on the tilt platform, "
        "the tilt and pan axes, `saccade_model.head_geometry`) fitted to the motion vectors themselves, with each "
        "feature's depth triangulated from its stereo pair, predicts how near points move from how far ones do. "
        "The prototypes then learn only what the geometry leaves (noise here: the simulator's head is such a "
        "head; a real one departs from it). The default `ForwardModel` picks among these by held-out DS1 saccades.",
    )

    # The model's own confidence.
    by_novelty = error_by_novelty(model, sets)
    paper_model = fit(sets["DS1"], k_main, args.seed, geometry="none", local_model="affine")
    paper_novelty = error_by_novelty(paper_model, sets)
    rep.metrics["error_by_novelty"] = {"model": by_novelty, "without_geometry": paper_novelty}
    rows = []
    for name in ("DS2", "DS3"):
        for i, (a, b) in enumerate(zip(paper_novelty[name], by_novelty[name])):
            rows.append([name, f"{i + 1}", a["novelty"], a["median"], a["rms"], b["novelty"], b["median"], b["rms"]])
    rep.section(
        "Error against the model's confidence (novelty quintiles) [px]",
        markdown_table(["set", "quintile", "novelty (no geometry)", "median", "RMS", "novelty (model)", "median", "RMS"], rows)
        + "\n\n`ForwardModel.novelty`: mean distance of a query to its D/2 nearest prototypes over the 95th percentile "
        "of that for the training samples (above 1: beyond what the model saw). Without the geometry the error grows "
        "with it, so it flags the tail where the prototypes extrapolate; with the geometry the error stays flat: "
        "its physics carries the prediction beyond the data. The controller reports the novelty of each planned "
        "saccade and, for a model without geometry, confines its search to the gaze shifts explored (a partial "
        "saccade, then a correction).",
    )

    # Figs. 3 and 4: the states and displacements exploration produced, against what centring needs.
    from saccade_learner.exploration import ExplorationPlanner  # noqa: PLC0415
    from saccade_sim.rig import load_rig  # noqa: PLC0415

    rig_model = load_rig(args.rig)
    limits = rig_model.ptu.limits
    planner = ExplorationPlanner(limits)
    planner.observe(sets["DS1"].inputs, sets["DS1"].outputs, rig_model.image_size)
    counts = [c for c in (75, 150, 300, 600) if c <= ds1_ext.n_saccades] or [ds1_ext.n_saccades]
    rep.section(
        "Fig. 3: visited states",
        rep.figure(
            fig_states(ds1_ext, counts, planner.half_box, limits),
            "fig3_states",
            f"pan-tilt states after {counts} saccades; dashed: the learned candidate box (±{planner.half_box[0]:.1f}°, ±{planner.half_box[1]:.1f}°)",
        ),
    )
    needed = needed_shifts(args.rig, args.scene, 60 if args.quick else 400, args.seed + 9)
    cov = coverage(ds1_ext, needed)
    rep.metrics["coverage"] = cov
    rep.section(
        "Fig. 4: gaze displacements against what centring needs",
        rep.figure(
            fig_displacements(ds1_ext, needed),
            "fig4_displacements",
            "exploratory displacements of the extended DS1, and those that centre random visible features",
        )
        + f"\n\nExplored |d| (99th percentile): pan {cov['explored_p99_deg'][0]:.1f}°, tilt {cov['explored_p99_deg'][1]:.1f}°. "
        f"Centring a random visible feature from home needs up to pan {cov['needed_max_deg'][0]:.1f}°, tilt "
        f"{cov['needed_max_deg'][1]:.1f}° (99th percentile {cov['needed_p99_deg'][0]:.1f}°, {cov['needed_p99_deg'][1]:.1f}°); "
        f"**{cov['covered_pct']:.1f} %** of the needed shifts lie within the explored range on both axes. The paper's fixed "
        f"50° box reaches 25° per axis, less than the {planner.half_box[0]:.0f}° x {planner.half_box[1]:.0f}° half field of "
        "view of this rig that the learned box spans.",
    )

    # Fig. 6.
    fig, info = fig_vectors(sets, model, args.rig, args.scene, specs["DS2"].seed)
    rep.metrics["fig6"] = info
    rep.section(
        "Fig. 6: predicted and actual motion vectors",
        rep.figure(fig, "fig6_vectors", f"DS2 saccade {info['saccade']}: RMS {np.mean(info['rms']):.2f} px over {info['vectors']} vectors"),
    )

    # The sweeps vary one setting of the model chosen above: its geometry and local model, chosen once on held-out DS1
    # saccades (with "auto"), are kept, so that a sweep point does not choose again.
    chosen_geometry = args.geometry if args.geometry != "auto" else ("fit" if model.geometry_ is not None else "none")
    chosen_local = args.local_model if args.local_model != "auto" else model.local_model_
    common = dict(n_neighbours=args.neighbours, kernel_scale=args.kernel_scale, local_model=chosen_local, geometry=chosen_geometry)
    # Figs. 7 and 8 left: RMS vs K.
    if not args.no_k_sweep:
        per_set: dict[str, list[FloatArray]] = {n: [] for n in sets}
        labels = []
        for k in tqdm(prof.k_values, desc="K sweep", disable=not progress):
            if 0 < k >= sets["DS1"].n_samples:
                continue
            m = fit(sets["DS1"], k, args.seed, **common)
            labels.append("all" if k == 0 else str(k))
            for n, v in evaluate(m, sets).items():
                per_set[n].append(v)
        gen_mean = np.mean([[np.mean(v) for v in per_set[n]] for n in ("DS2", "DS3")], axis=0)
        best = int(np.argmin(gen_mean))
        rep.metrics["k_sweep"] = {"K": labels, "rms": per_set, "ds2_ds3_mean": gen_mean, "best_K": labels[best]}
        rep.section(
            "Figs. 7 and 8 (left): RMS vs number of prototypes",
            rep.figure(fig_k_sweep(labels, per_set), "fig7_8_rms_vs_k", "RMS per coordinate vs K (DS1 o, DS2 x, DS3 s)")
            + "\n\n"
            + markdown_table(
                ["K", *[f"{n} mean" for n in sets], "DS2+DS3 mean"],
                [[lab, *[float(np.mean(per_set[n][i])) for n in sets], gen_mean[i]] for i, lab in enumerate(labels)],
            )
            + f"\n\nLowest on DS2+DS3: K = {labels[best]} ({gen_mean[best]:.2f} px), for information only: the model "
            "keeps K = 16 000 (the paper's), chosen without the test sets. Paper: minimum near K = 16 000.",
        )

    # Fig. 8 right: RMS vs number of saccades.
    if not args.no_saccade_sweep:
        ns = [n for n in prof.saccade_values if n <= ds1_ext.n_saccades]
        curve = []
        for n in tqdm(ns, desc="saccade sweep", disable=not progress):
            m = fit(ds1_ext.subset(slice(0, n)), k_main, args.seed, **common)
            ev = evaluate(m, {"DS2": sets["DS2"], "DS3": sets["DS3"]})
            curve.append((float(np.mean(ev["DS2"])), float(np.mean(ev["DS3"]))))
        arr = np.array(curve)
        mean = arr.mean(axis=1)
        fig, ax = plt.subplots(figsize=(5, 3.4))
        ax.plot(ns, arr[:, 0], "x-", label="DS2")
        ax.plot(ns, arr[:, 1], "s-", label="DS3")
        ax.plot(ns, mean, "k.-", label="mean")
        ax.set_xlabel("exploratory saccades in the training set")
        ax.set_ylabel("RMS [px]")
        ax.legend()
        paper_level = float(np.mean([np.mean(PAPER_TABLE1["DS2"]), np.mean(PAPER_TABLE1["DS3"])]))
        reach = next((n for n, v in zip(ns, mean) if v <= paper_level), None)
        rep.metrics["saccade_sweep"] = {
            "saccades": ns,
            "ds2": arr[:, 0],
            "ds3": arr[:, 1],
            "mean": mean,
            "paper_level_px": paper_level,
            "saccades_to_paper_level": reach,
        }
        rep.section(
            "Fig. 8 (right): RMS vs number of exploratory saccades",
            rep.figure(fig, "fig8_rms_vs_saccades", "mean RMS on DS2 and DS3 vs training saccades")
            + "\n\n"
            + markdown_table(["saccades", "DS2", "DS3", "mean"], [[n, *a, m] for n, a, m in zip(ns, arr, mean)])
            + f"\n\nThe paper's DS2+DS3 level after 300 saccades ({paper_level:.2f} px) is reached after "
            f"**{reach if reach is not None else 'more than ' + str(ns[-1])}** saccades here.",
        )

    # The paper's r and D sweeps.
    for flag, name, values in ((args.sweep_r, "r", prof.r_values), (args.sweep_d, "D", prof.d_values)):
        if not flag:
            continue
        rows, results = [], {}
        for v in tqdm(values, desc=f"{name} sweep", disable=not progress):
            kw = dict(common, **({"kernel_scale": float(v)} if name == "r" else {"n_neighbours": int(v)}))
            m = fit(sets["DS1"], k_main, args.seed, **kw)
            ev = evaluate(m, sets)
            results[str(v)] = ev
            rows.append([v, *[float(np.mean(ev[n])) for n in sets]])
        rep.metrics[f"{name}_sweep"] = results
        rep.section(f"Sweep of {name}", markdown_table([name, *sets], rows))

    rep.metrics["seconds"] = time.monotonic() - t_start
    rep.metrics["geometry_fits"] = {"requested": _SharedGeometryModel.requested, "run": len(_SharedGeometryModel._fitted)}  # noqa: SLF001
    rep.flush()
    print(f"report: {args.out / 'report.md'}  ({rep.metrics['seconds']:.0f} s)")
    for name, values in rms.items():
        print(
            f"{name}: RMS "
            + " ".join(f"{c}={v:.2f}" for c, v in zip(COORDINATES, values))
            + f"  mean={np.mean(values):.2f} px, median {np.mean(med[name]):.3f} px"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
