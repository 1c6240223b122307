#!/usr/bin/env python3
"""How far the learned camera frames are from the rig's true ones, on the simulated head.

    python experiments/learned_frames.py                        # DS1 of 300 saccades, K = 16 000 (a few minutes)
    python experiments/learned_frames.py --saccades 30 -K 1500  # a quick look

Trains the default forward model on DS1 (the same data set and model file as
``experiments/forward_model.py`` and ``experiments/centring.py``: ``experiments/common.py``, cached in
``--data``), turns its fitted head geometry into the learned optical frames exactly as the
``state_publisher`` node does (:func:`saccade_description.learned_frames.learned_frames_in_tree` on the
URDF generated from the rig, scaled by the rig's baseline), and compares them with the rig's optical
frames in the tilt link: the rotation error of each camera (degrees) and its position error (cm).
Writes ``report.md`` and ``metrics.json`` to ``--out`` [reports/learned_frames].
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np
from common import DatasetSpec, dataset, trained_model
from report import Report, markdown_table

from saccade_description.learned_frames import learned_frames_in_tree, pose_errors
from saccade_description.robot_tree import RobotTree
from saccade_description.urdf import head_urdf
from saccade_sim.rig import load_rig


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rig", default="bumblebee_ptu_d46", help="rig name (config/rigs) or YAML path")
    p.add_argument("--scene", default="lab", help="scene of DS1 (name or YAML path)")
    p.add_argument("--saccades", type=int, default=300, help="DS1 saccades [300]")
    p.add_argument("--prototypes", "-K", type=int, default=16000, help="K [16000, or all samples if fewer]")
    p.add_argument("--ratio", type=float, default=0.6, help="Lowe's ratio test in matching [0.6, as the other reports]; 0: off")
    p.add_argument("--seed", type=int, default=0, help="base seed: DS1 uses seed+1, as the other reports")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("reports/learned_frames"))
    p.add_argument("--data", type=pathlib.Path, default=None, help="data-set and model cache [OUT/../datasets]")
    p.add_argument("--no-progress", action="store_true")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.saccades < 1:
        raise SystemExit(f"--saccades must be at least 1, got {args.saccades}")
    data_dir = args.data or args.out.parent / "datasets"
    rig = load_rig(args.rig)
    t0 = time.monotonic()
    spec = DatasetSpec("DS1", args.rig, args.scene, args.seed + 1, args.saccades, (0.0, 0.0), args.ratio if args.ratio > 0 else None)
    train = dataset(spec, data_dir, progress=not args.no_progress)
    name = f"ds1_{pathlib.Path(args.rig).stem}_{pathlib.Path(args.scene).stem}_{args.saccades}"
    model, fit_seconds = trained_model(train, name, data_dir / "models", n_prototypes=args.prototypes, seed=args.seed)
    if model.geometry_ is None:
        print("the model chose no head geometry (held-out saccades predicted better without): no learned frames", file=sys.stderr)
        return 1
    tree = RobotTree.from_urdf(head_urdf(rig))
    poses, _ = learned_frames_in_tree(tree, model.geometry_, "ptu_pan", "ptu_tilt")
    rows, cameras = [], {}
    for side, pose, camera in zip(("left", "right"), (poses.left, poses.right), rig.cameras):
        rotation_deg, position_m = pose_errors(pose, camera.mount_pose())
        cameras[side] = {
            "rotation_error_deg": rotation_deg,
            "position_error_cm": 100.0 * position_m,
            "learned_position_m": pose.translation,
            "true_position_m": camera.position_m,
        }
        rows.append([side, rotation_deg, 100.0 * position_m, np.round(pose.translation, 4).tolist(), list(camera.position_m)])
    offset_error_cm = 100.0 * abs(poses.tilt_axis_offset_m - rig.tilt_axis_m[0])
    rep = Report(args.out, "Learned camera frames against the rig's true ones")
    rep.metrics = {
        "rig": rig.name,
        "scene": args.scene,
        "saccades": train.n_saccades,
        "motion_vectors": train.n_samples,
        "prototypes": model.n_prototypes_,
        "baseline_m": poses.baseline_m,
        "cameras": cameras,
        "tilt_axis": {
            "learned_offset_m": poses.tilt_axis_offset_m,
            "true_offset_m": rig.tilt_axis_m[0],
            "offset_error_cm": offset_error_cm,
            "learned_angle_deg": poses.tilt_axis_angle_deg,
        },
        "fit_seconds": fit_seconds,
        "seconds": time.monotonic() - t0,
    }
    table = markdown_table(["camera", "rotation error [deg]", "position error [cm]", "learned position [m]", "true position [m]"], rows, ".3f")
    rep.section(
        "Optical frames in the tilt link",
        f"{train.n_saccades} saccades of DS1 ({train.n_samples} motion vectors, K = {model.n_prototypes_}) "
        f"on rig `{rig.name}`, scene `{args.scene}`; scaled by the rig's baseline "
        f"{poses.baseline_m:.4f} m.\n\n{table}\n\nTilt axis: learned {100 * poses.tilt_axis_offset_m:.2f} cm in front of the "
        f"pan axis (true {100 * rig.tilt_axis_m[0]:.2f} cm), {poses.tilt_axis_angle_deg:.3f} deg out of the plane "
        "perpendicular to the pan axis (true 0).",
    )
    print(table)
    print(f"tilt axis offset error {offset_error_cm:.3f} cm, angle {poses.tilt_axis_angle_deg:.3f} deg; report: {args.out / 'report.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
