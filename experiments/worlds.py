#!/usr/bin/env python3
"""Every phenomenon of the messy world alone and all together, beside clean: the learning and the centring in each.

    python experiments/worlds.py                                 # clean, messy, and every phenomenon alone
    python experiments/worlds.py --worlds clean,messy --saccades 300 --requests 300
    python experiments/worlds.py --quick                         # a smoke profile (minutes)

For each world (``saccade_sim.world``: a name, a phenomenon, ``a,b`` or a world file), on the simulated
head: DS1 (``--saccades`` exploratory saccades, the learner's consensus leaving out what the saccades do
not explain) and DS2 (another trajectory, held out) are explored in the world; the default forward model
is trained on DS1 (refused by the learner's held-out check or not); its error is scored on the motion
vectors the ground truth calls true (:mod:`world_truth`); then ``--requests`` centring requests are made in
the world after its scene change (random targets that kept still in a second look, as the controller's
``random_feature`` picks them), every one counted against the ground truth. Writes ``report.md`` and
``metrics.json`` and ``requests.json`` (every request) to ``--out`` [reports/worlds]; data sets and models are cached in ``--data``.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import time
from typing import Any

import numpy as np
from centring import _centring_head, _focal, _write_requests, run_requests, summary
from common import DatasetSpec, coordinate_rms, dataset, dataset_truth, trained_model, true_vectors
from report import Report, markdown_table

from saccade_controller.centring import CentringOptions
from saccade_controller.planning import ModelPlanner
from saccade_controller.redetection import RedetectionOptions
from saccade_controller.search import SearchOptions
from saccade_model.matching import MatchOptions
from saccade_model.training import train_forward_model
from saccade_sim.world import PHENOMENA

ALL = ("clean", "messy", *PHENOMENA)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--worlds", default=",".join(ALL), help="semicolon-free, comma-separated worlds; a combination as a+b")
    p.add_argument("--rig", default="bumblebee_ptu_d46")
    p.add_argument("--scene", default="lab")
    p.add_argument("--saccades", type=int, default=300, help="DS1's exploratory saccades [300]")
    p.add_argument("--heldout-saccades", type=int, default=60, help="DS2's saccades, the held-out trajectory [60]")
    p.add_argument("--requests", type=int, default=200, help="centring requests per world [200]")
    p.add_argument("--prototypes", "-K", type=int, default=16000)
    p.add_argument("--ratio", type=float, default=0.6, help="Lowe's ratio in matching [0.6, as the learner node]")
    p.add_argument("--no-guided", action="store_true", help="the learner's unique matches alone, without the guided second look at each saccade")
    p.add_argument("--relooks", type=int, default=CentringOptions().relooks, help="fresh pairs looked at after a lost re-detection [4]")
    p.add_argument("--relook-after-s", type=float, default=CentringOptions().relook_after_s, help="head-clock time between those looks [0.75 s]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("reports/worlds"))
    p.add_argument("--data", type=pathlib.Path, default=None, help="data-set and model cache [OUT/../datasets]")
    p.add_argument("--quick", action="store_true", help="24 saccades, 12 held out, 10 requests, K = 1500")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if args.quick:
        args.saccades, args.heldout_saccades, args.requests, args.prototypes = 24, 12, 10, 1500
    return args


def one_world(world: str, args: argparse.Namespace, data: pathlib.Path) -> dict[str, Any]:
    """The learning and the centring in ``world`` (module docstring)."""
    ratio = args.ratio if args.ratio > 0 else None
    progress = not args.no_progress
    t0 = time.monotonic()
    specs = {
        "DS1": DatasetSpec("DS1", args.rig, args.scene, args.seed + 1, args.saccades, (0.0, 0.0), ratio, world=world, guided=not args.no_guided),
        "DS2": DatasetSpec("DS2", args.rig, args.scene, args.seed + 2, args.heldout_saccades, (20.0, -10.0), ratio, world=world, guided=not args.no_guided),
    }
    sets = {name: dataset(spec, data, progress=progress) for name, spec in specs.items()}
    scored = {name: true_vectors(s, dataset_truth(specs[name], data, s)) for name, s in sets.items()}
    rejected = sum(r.n_rejected for r in sets["DS1"].records)
    check = train_forward_model(sets["DS1"], n_prototypes=min(args.prototypes, sets["DS1"].n_samples // 2), random_state=args.seed)
    stem = f"ds1_{pathlib.Path(args.rig).stem}_{pathlib.Path(args.scene).stem}_{world.replace(',', '+')}_{args.saccades}"
    model, _ = trained_model(sets["DS1"], stem, data / "models", n_prototypes=args.prototypes, seed=args.seed)
    rms = {name: float(np.mean(coordinate_rms(model.predict(s.inputs), s.outputs))) for name, s in scored.items()}
    head = _centring_head(args.rig, args.scene, args.seed + 100, world)
    options = CentringOptions(relooks=args.relooks, relook_after_s=args.relook_after_s)
    run = run_requests(
        world,
        head,
        {"forward model": ModelPlanner(model, SearchOptions())},
        args.requests,
        options=options,
        redetection=RedetectionOptions(match_options=MatchOptions(ratio=0.8)),
        match=MatchOptions(ratio=ratio),
        focal=_focal(head),
        random_state=args.seed + 200,
        progress=progress,
    )
    stats = summary(run.requests["forward model"], math.degrees(1.0 / _focal(head)), options.success_deg)
    return {
        "world": world,
        "vectors_per_saccade": sets["DS1"].n_samples / max(sets["DS1"].n_saccades, 1),
        "left_out_pct": 100.0 * rejected / max(rejected + sets["DS1"].n_samples, 1),
        "kept_false_pct": 100.0 * (1.0 - scored["DS1"].n_samples / max(sets["DS1"].n_samples, 1)),
        "ds1_rms_px": rms["DS1"],
        "ds2_rms_px": rms["DS2"],
        "plausible": check.plausible,
        "train": check.message,
        "centring": stats,
        "seconds": time.monotonic() - t0,
        "requests": run.requests["forward model"],
    }


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    worlds = [w.replace("+", ",") for w in args.worlds.split(",") if w]
    data = args.data or args.out.parent / "datasets"
    rep = Report(args.out, "The messy world: every phenomenon alone and all together, beside clean")
    results = [one_world(w, args, data) for w in worlds]
    requests = [row for r in results for row in r.pop("requests")]
    clean = next((r for r in results if r["world"] == "clean"), None)
    rows = []
    for r in results:
        c = r["centring"]
        ratio = f"{100 * r['vectors_per_saccade'] / clean['vectors_per_saccade']:.0f} %" if clean else "-"
        rows.append(
            [
                r["world"],
                r["vectors_per_saccade"],
                ratio,
                f"{r['left_out_pct']:.1f} %",
                f"{r['kept_false_pct']:.2f} %",
                r["ds1_rms_px"],
                r["ds2_rms_px"],
                "yes" if r["plausible"] else "REFUSED",
                c["success_pct"],
                c["success_02_pct"],
                c["lost_pct"],
                c["diverged_pct"],
                c["centred_but_off"],
                c["final_truth_median_deg"],
            ]
        )
    rep.metrics["setup"] = {k: (str(v) if isinstance(v, pathlib.Path) else v) for k, v in vars(args).items()}
    rep.metrics["worlds"] = results
    rep.section(
        f"{args.saccades} exploratory saccades, {args.requests} centring requests per world (rig `{pathlib.Path(args.rig).stem}`, "
        f"scene `{pathlib.Path(args.scene).stem}`)",
        markdown_table(
            [
                "world",
                "vectors per saccade",
                "vs clean",
                "left out",
                "kept, false",
                "DS1 RMS [px]",
                "DS2 RMS [px]",
                "train",
                "≤ 0.60° %",
                "≤ 0.20° %",
                "lost %",
                "diverged %",
                "centred but > 1.2°",
                "median [°]",
            ],
            rows,
        )
        + "\n\nVectors per saccade: DS1's, after the consensus left out what its saccades do not explain (`left out`); "
        "`kept, false`: of the kept vectors, those the ground truth calls false (a mover that rested through its saccade "
        "moves as the static world does and is kept rightly). RMS: mean over the four coordinates of the vectors the ground "
        "truth calls true, DS2 a held-out trajectory. `train`: the learner's held-out check. Centring: every request "
        "counted against the ground truth, lost and diverged included; `centred but > 1.2°`: answered centred, truly "
        "more than twice the success bound away.",
    )
    rep.flush()
    _write_requests(args.out / "requests.json", requests)  # every request: its world (condition), status, message, errors
    print(f"report: {rep.directory / 'report.md'}")
    for r in results:
        c = r["centring"]
        print(
            f"{r['world']}: {r['vectors_per_saccade']:.0f} vectors/saccade, RMS {r['ds1_rms_px']:.2f}/{r['ds2_rms_px']:.2f} px, "
            f"within 0.6 {c['success_pct']:.1f} %, 0.2 {c['success_02_pct']:.1f} %, lost {c['lost_pct']:.1f} %, "
            f"centred but off {c['centred_but_off']}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
