"""The learned camera frames: the forward model's head geometry turned into poses in the tilt link, scaled by the baseline.

With the rig's true geometry written in the model's parameters (``truth_vectors.rig_parameters``, which
reproduce the simulator's ground truth to round-off: tests/learner/test_head_geometry.py) the poses are
the rig's exactly, on two rigs; fitted from exact motion vectors they are within a fraction of a degree
and a few millimetres, whichever way the pan axis counts.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))
from truth_vectors import rig_parameters, truth_vectors

from saccade_description.frames import LEARNED_OPTICAL_FRAMES
from saccade_description.learned_frames import learned_camera_poses, learned_frames_in_tree, model_baseline, pose_errors
from saccade_description.robot_tree import RobotTree
from saccade_description.urdf import head_urdf
from saccade_model.head_geometry import HeadGeometry
from saccade_sim.rig import load_rig

WIDE = str(Path(__file__).resolve().parents[1] / "data" / "rigs" / "wide_baseline_752.yaml")


@pytest.mark.parametrize("rig_name", ["bumblebee_ptu_d46", WIDE])
def test_the_true_geometry_gives_the_rigs_camera_frames(rig_name: str) -> None:
    rig = load_rig(rig_name)
    geometry = HeadGeometry.from_params(rig_parameters(rig), pan_sign=-1.0, tilt_sign=1.0, r2_max=[4.0, 4.0])
    tree = RobotTree.from_urdf(head_urdf(rig, prefix="left_head/"))
    assert model_baseline(tree) == pytest.approx(rig.baseline_m, abs=1e-9)
    poses, transforms = learned_frames_in_tree(tree, geometry, "ptu_pan", "ptu_tilt")
    for pose, camera in zip((poses.left, poses.right), rig.cameras):
        rotation_deg, position_m = pose_errors(pose, camera.mount_pose())
        assert rotation_deg < 1e-6 and position_m < 1e-9
    assert poses.tilt_axis_offset_m == pytest.approx(rig.tilt_axis_m[0], abs=1e-12) and poses.tilt_axis_angle_deg == 0.0
    assert [(t.parent, t.child) for t in transforms] == [("left_head/tilt_link", f"left_head/{f}") for f in LEARNED_OPTICAL_FRAMES]
    # the published transform is the optical frame's pose: its z axis is the camera's optical axis in the tilt link
    quaternion_z = _z_axis(transforms[1].quaternion)
    assert np.allclose(quaternion_z, rig.cameras[1].mount_pose().rotation[:, 2], atol=1e-9)
    assert np.allclose(transforms[1].translation, rig.cameras[1].position_m, atol=1e-12)


def _z_axis(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def test_the_scale_is_the_known_length_and_the_origin_the_tilt_axis_point_nearest_the_pan_axis() -> None:
    rig = load_rig(WIDE)
    geometry = HeadGeometry.from_params(rig_parameters(rig), pan_sign=-1.0, tilt_sign=1.0, r2_max=[4.0, 4.0])
    unit = learned_camera_poses(geometry, 1.0)
    double = learned_camera_poses(geometry, 2.0 * rig.baseline_m, tilt_origin_m=(0.0, 0.5, 0.0))
    assert np.allclose(double.left.translation - [0.0, 0.5, 0.0], unit.left.translation * 2.0 * rig.baseline_m)
    assert np.allclose(double.right.rotation, unit.right.rotation)
    for bad in (0.0, -0.1, math.nan):
        with pytest.raises(ValueError, match="baseline_m"):
            learned_camera_poses(geometry, bad)
    with pytest.raises(ValueError, match="not fitted"):
        learned_camera_poses(HeadGeometry(), 0.12)


@pytest.mark.slow
def test_fitted_from_motion_vectors_the_frames_are_the_rigs_whichever_way_the_pan_axis_counts() -> None:
    """A geometry fitted to exact motion vectors (0.3 px noise) of the lab scene, then the same with every pan reading negated
    (a driver with an inverted pan): both give the rig's camera frames within 0.2 deg and 5 mm."""
    rig = load_rig("bumblebee_ptu_d46")
    inputs, outputs = truth_vectors("bumblebee_ptu_d46", "lab", 60, noise_px=0.3, seed=5)
    inverted = inputs.copy()
    inverted[:, [0, 2]] *= -1.0
    for a, pan_sign in ((inputs, -1.0), (inverted, 1.0)):
        geometry = HeadGeometry(max_samples=2000, random_state=0).fit(a, outputs)
        assert geometry.pan_sign_ == pan_sign
        poses = learned_camera_poses(geometry, rig.baseline_m)
        for pose, camera in zip((poses.left, poses.right), rig.cameras):
            rotation_deg, position_m = pose_errors(pose, camera.mount_pose())
            assert rotation_deg < 0.2 and position_m < 0.005, (pan_sign, rotation_deg, position_m)
