"""Exact motion vectors from the simulator's ground truth (no rendering, no SIFT), for the geometry tests.

``truth_vectors`` draws saccades and pixels, back-projects each pixel at ``s(t)`` onto the scene
and projects the 3-D point at ``s(t+1)`` into both cameras: what a perfect matcher would observe.
``rig_parameters`` writes a rig's true geometry in :class:`HeadGeometry`'s parameters, to show the
model family contains the simulator's physics.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from saccade_model.head_geometry import PARAMETER_NAMES
from saccade_sim.ground_truth import GroundTruth
from saccade_sim.rig import Rig, load_rig
from saccade_sim.scene import load_scene
from saccade_sim.transforms import FLU_FROM_OPENCV

__all__ = ["rig_parameters", "truth_vectors"]

FloatArray = npt.NDArray[np.float64]


def truth_vectors(
    rig: str, scene: str, n_saccades: int, per_saccade: int = 40, *, max_shift: float = 25.0, noise_px: float = 0.0, seed: int = 0
) -> tuple[FloatArray, FloatArray]:
    """``inputs (N, 8)``, ``outputs (N, 4)`` of exact motion vectors (plus Gaussian pixel noise ``noise_px``)."""
    model = load_rig(rig)
    truth = GroundTruth(model, load_scene(scene))
    w, h = model.image_size
    lim = model.ptu.limits
    rng = np.random.default_rng(seed)
    half = np.array([w / 2 - 4, h / 2 - 4])
    inputs, outputs = [], []
    for _ in range(n_saccades):
        s0 = rng.uniform([lim.pan_min + 30, lim.tilt_min + 15], [lim.pan_max - 30, lim.tilt_max - 15])
        s1 = s0 + rng.uniform(-max_shift, max_shift, 2)
        pl = rng.uniform(-half, half, (per_saccade, 2))
        world = truth.backproject(0, pl, tuple(s0), centred=True)
        _, pr = truth.project(world, tuple(s0), centred=True)
        ql, qr = truth.project(world, tuple(s1), centred=True)
        both = np.hstack([pr, ql, qr])
        ok = np.all(np.isfinite(both), axis=1) & np.all(np.abs(both.reshape(-1, 3, 2)) < half, axis=(1, 2))
        for camera, state in ((1, s0), (0, s1), (1, s1)):  # a lens polynomial folds far-off rays into the image: not seen
            ok &= _in_view(model, camera, truth.camera_pose(camera, tuple(state)).inverse().apply(world))
        n = int(ok.sum())
        inputs.append(np.hstack([np.tile(s0, (n, 1)), np.tile(s1, (n, 1)), pl[ok], pr[ok]]))
        outputs.append(np.hstack([ql[ok], qr[ok]]))
    a, u = np.vstack(inputs), np.vstack(outputs)
    if noise_px:
        a[:, 4:] += rng.normal(0.0, noise_px, a[:, 4:].shape)
        u += rng.normal(0.0, noise_px, u.shape)
    return a, u


def _in_view(rig: Rig, camera: int, points: FloatArray) -> npt.NDArray[np.bool_]:
    """Whether camera-frame ``points`` lie within the camera's field of view (its corners' undistorted radius)."""
    intrinsics = rig.cameras[camera].intrinsics
    w, h = rig.image_size
    corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [-0.5, h - 0.5], [w - 0.5, h - 0.5]])
    limit = float(np.max(np.sum(intrinsics.undistort(intrinsics.pixels_to_normalised(corners)) ** 2, axis=1)))
    with np.errstate(invalid="ignore", divide="ignore"):
        r2 = np.sum(points[:, :2] ** 2, axis=1) / points[:, 2] ** 2
    return np.asarray((points[:, 2] > 0) & (r2 <= limit))


def rig_parameters(rig: Rig) -> FloatArray:
    """The rig's true geometry as :class:`HeadGeometry` parameters (pan sign -1, tilt sign +1)."""
    index = {name: i for i, name in enumerate(PARAMETER_NAMES)}
    w, h = rig.image_size
    p = np.zeros(len(PARAMETER_NAMES))
    for side, camera in zip(("left", "right"), rig.cameras, strict=True):
        c = camera.intrinsics
        k1, k2, p1, p2, k3 = c.distortion
        values = {"fx": c.fx, "fy": c.fy, "cx": c.cx - (w - 1) / 2, "cy": c.cy - (h - 1) / 2, "k1": k1, "k2": k2, "k3": k3, "p1": p1, "p2": p2}
        for name, value in values.items():
            p[index[f"{side}_{name}"]] = value
    left, right = rig.cameras[0].mount_pose(), rig.cameras[1].mount_pose()
    baseline = float(np.linalg.norm(left.translation - right.translation))
    cv = FLU_FROM_OPENCV  # tilt frame in OpenCV axes: x_cv = cv.T @ x_flu
    p[[index["mount_rx"], index["mount_ry"], index["mount_rz"]]] = Rotation.from_matrix(cv.T @ left.rotation).as_rotvec()
    p[[index["mount_x"], index["mount_y"], index["mount_z"]]] = cv.T @ left.translation / baseline
    p[[index["stereo_rx"], index["stereo_ry"], index["stereo_rz"]]] = Rotation.from_matrix(left.rotation.T @ right.rotation).as_rotvec()
    direction = left.rotation.T @ (right.translation - left.translation) / baseline
    p[index["baseline_elevation"]] = math.asin(direction[1])
    p[index["baseline_azimuth"]] = math.atan2(direction[2], direction[0])
    axis = cv.T @ np.asarray(rig.tilt_axis_m) / baseline
    p[index["tilt_axis_offset"]] = axis[2]
    return p
