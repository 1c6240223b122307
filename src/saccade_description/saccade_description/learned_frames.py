"""The self-calibrated camera frames: the forward model's fitted head geometry as poses in the tilt link (pure: no ROS).

:class:`saccade_model.head_geometry.HeadGeometry` fits the head from motion vectors alone, in
its own frames and with the baseline as the unit of length (images cannot show metric scale):

* its tilt frame has OpenCV-like axes, ``x`` along the tilt axis (image right), ``y`` along the pan
  axis (image down), ``z`` forward, and its origin on the tilt axis where the axis passes the pan
  axis (``tilt_axis_offset`` baselines in front of it);
* the left camera sits at ``mount_x, mount_y, mount_z`` (baselines) in that frame, turned by the
  rotation vector ``mount_r*`` (its columns the camera's axes);
* the right camera is turned by ``stereo_r*`` in the left camera's frame and sits one baseline
  from it, in the direction ``baseline_azimuth, baseline_elevation``.

The fitted ``pan_sign_``/``tilt_sign_`` say which way a positive command turns; they change the
sign of the joint angle, not these axes, which the cameras' own image axes fix. So the poses need
no sign: :func:`learned_camera_poses` turns the model's frame into the tilt link's (REP 103: x
forward, y left, z up at zero joint positions, as :mod:`saccade_description.urdf` writes it), scales
by one known length (``baseline_m``: the rig's, or ``-P[3] / P[0]`` of the right camera_info) and
moves the origin to ``tilt_origin_m``, the model's origin in the tilt link
(:func:`tilt_axis_origin`: the point of the tilt axis nearest the pan axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from saccade_core.units import degrees
from saccade_core.validation import finite_array, finite_number, positive_number
from saccade_description.frames import LEARNED_OPTICAL_FRAMES, OPTICAL_FRAMES, TILT_LINK, prefixed
from saccade_description.robot_tree import RobotTree, Transform
from saccade_model.head_geometry import HeadGeometry
from saccade_sim.transforms import FLU_FROM_OPENCV, Pose

__all__ = ["LearnedCameraPoses", "learned_camera_poses", "learned_frames_in_tree", "learned_transforms", "model_baseline", "pose_errors", "tilt_axis_origin"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class LearnedCameraPoses:
    """The learned optical frames in the tilt link (metres; OpenCV camera axes) and the learned tilt axis."""

    left: Pose
    right: Pose
    baseline_m: float  # the known length that scaled them
    tilt_axis_offset_m: float  # the tilt axis in front of the pan axis (forward, metres)
    tilt_axis_angle_deg: float  # the tilt axis out of the plane perpendicular to the pan axis


def learned_camera_poses(geometry: HeadGeometry, baseline_m: float, tilt_origin_m: npt.ArrayLike = (0.0, 0.0, 0.0)) -> LearnedCameraPoses:
    """The fitted ``geometry``'s cameras in the tilt link, scaled by ``baseline_m`` (module docstring)."""
    baseline = positive_number("baseline_m", baseline_m, unit="m")
    origin = finite_array("tilt_origin_m", tilt_origin_m).reshape(-1)
    if origin.shape != (3,):
        raise ValueError(f"tilt_origin_m must be three numbers, got shape {origin.shape}")
    p = geometry.parameters()  # raises for a geometry not fitted
    mount = Rotation.from_rotvec([p["mount_rx"], p["mount_ry"], p["mount_rz"]]).as_matrix()
    stereo = Rotation.from_rotvec([p["stereo_rx"], p["stereo_ry"], p["stereo_rz"]]).as_matrix()
    az, el = p["baseline_azimuth"], p["baseline_elevation"]
    direction = np.array([math.cos(el) * math.cos(az), math.sin(el), math.cos(el) * math.sin(az)])  # the kernel's t_s
    left_position = np.array([p["mount_x"], p["mount_y"], p["mount_z"]])
    right_position = left_position + mount @ direction
    c = FLU_FROM_OPENCV  # the model's frame (x right, y down, z forward) -> the tilt link's (x forward, y left, z up)
    left = Pose(c @ mount, c @ left_position * baseline + origin)
    right = Pose(c @ mount @ stereo, c @ right_position * baseline + origin)
    return LearnedCameraPoses(left, right, baseline, float(p["tilt_axis_offset"]) * baseline, degrees(p["tilt_axis_angle"]))


def tilt_axis_origin(tree: RobotTree, pan_joint: str, tilt_joint: str) -> FloatArray:
    """The learned tilt frame's origin in the tilt link of ``tree``: the point of the tilt joint's axis nearest the pan
    joint's axis, at zero joint positions (metres)."""
    pan, tilt = tree.joint(pan_joint), tree.joint(tilt_joint)
    pan_pose, tilt_pose = tree.pose(pan.child), tree.pose(tilt.child)
    p0, d0 = pan_pose[:3, 3], pan_pose[:3, :3] @ pan.axis
    p1, d1 = tilt_pose[:3, 3], tilt_pose[:3, :3] @ tilt.axis
    cross = np.cross(d0, d1)
    if float(np.linalg.norm(cross)) < 1e-6:
        raise ValueError(f"the axes of {pan_joint!r} and {tilt_joint!r} are parallel: no tilt axis point nearest the pan axis")
    # p1 + s d1 nearest to the line p0 + r d0
    s = float(np.dot(np.cross(d0, p0 - p1), cross) / np.dot(cross, cross))
    nearest = p1 + s * d1
    return np.asarray(tilt_pose[:3, :3].T @ (nearest - tilt_pose[:3, 3]), dtype=np.float64)


def learned_transforms(poses: LearnedCameraPoses, parent: str = TILT_LINK, child_prefix: str = "") -> list[Transform]:
    """``parent`` (the tilt link) -> ``<child_prefix>learned/{left,right}_camera_optical_frame`` (``/tf_static``)."""
    out = []
    for pose, frame in zip((poses.left, poses.right), LEARNED_OPTICAL_FRAMES):
        x, y, z, w = Rotation.from_matrix(pose.rotation).as_quat()
        if w < 0:
            x, y, z, w = -x, -y, -z, -w
        t = pose.translation
        out.append(Transform(parent, prefixed(child_prefix, frame), (float(t[0]), float(t[1]), float(t[2])), (float(x), float(y), float(z), float(w))))
    return out


def model_baseline(tree: RobotTree) -> float:
    """The distance of the robot model's two optical frames (links named ``[prefix]left_camera_optical_frame`` and
    ``[prefix]right_camera_optical_frame``), metres; ``ValueError`` when the model lacks them."""
    found = []
    for name in OPTICAL_FRAMES:
        links = [link for link in tree.links if link.endswith(name)]
        if len(links) != 1:
            raise ValueError(f"the robot model has {len(links)} links named '*{name}' ({links}): give the baseline (baseline_m)")
        found.append(tree.pose(links[0])[:3, 3])
    return float(np.linalg.norm(found[0] - found[1]))


def learned_frames_in_tree(
    tree: RobotTree, geometry: HeadGeometry, pan_joint: str, tilt_joint: str, baseline_m: float = 0.0
) -> tuple[LearnedCameraPoses, list[Transform]]:
    """The learned camera poses in the tilt link of ``tree`` (the child of ``tilt_joint``) and their transforms, scaled by
    ``baseline_m`` (0: :func:`model_baseline`); the learned frames take the tilt link's prefix (``left_head/tilt_link``
    -> ``left_head/learned/left_camera_optical_frame``)."""
    baseline = finite_number("baseline_m", baseline_m) or model_baseline(tree)
    parent = tree.joint(tilt_joint).child
    poses = learned_camera_poses(geometry, baseline, tilt_axis_origin(tree, pan_joint, tilt_joint))
    child_prefix = parent[: -len(TILT_LINK)] if parent.endswith(TILT_LINK) else ""
    return poses, learned_transforms(poses, parent, child_prefix)


def pose_errors(learned: Pose, true: Pose) -> tuple[float, float]:
    """``(rotation error in degrees, position error in metres)`` of ``learned`` against ``true`` (same parent frame)."""
    relative = learned.rotation.T @ true.rotation
    angle = degrees(float(np.linalg.norm(Rotation.from_matrix(relative).as_rotvec())))
    return angle, float(np.linalg.norm(learned.translation - true.translation))
