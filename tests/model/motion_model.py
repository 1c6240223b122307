"""A synthetic stereo pan-tilt rig that generates plausible motion vectors (paper eq. 3) for tests and benchmarks.

Pinhole cameras with barrel distortion, a 12 cm baseline, cameras offset from both rotation axes
(parallax), the right camera slightly rolled, principal points off-centre; static 3-D points at
1.5-6 m. Conventions as in ``docs/CONVENTIONS.md``: states in degrees, positive pan turns the
cameras left so features move right (+x), positive tilt turns them up so features move down (+y);
pixels centred. Ground truth for the learner tests only; the simulator proper lives in
``saccade_sim``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["SyntheticRig", "synthetic_samples"]

FloatArray = npt.NDArray[np.float64]


def _rotation(pan_deg: FloatArray, tilt_deg: FloatArray) -> FloatArray:
    """Camera-to-world rotations ``(..., 3, 3)`` (x right, y down, z forward) for states in degrees."""
    p = np.radians(pan_deg)[..., None, None]
    t = np.radians(tilt_deg)[..., None, None]
    one, zero = np.ones_like(p), np.zeros_like(p)
    r_pan = np.concatenate(
        [
            np.concatenate([np.cos(p), zero, -np.sin(p)], -1),
            np.concatenate([zero, one, zero], -1),
            np.concatenate([np.sin(p), zero, np.cos(p)], -1),
        ],
        -2,
    )
    r_tilt = np.concatenate(
        [
            np.concatenate([one, zero, zero], -1),
            np.concatenate([zero, np.cos(t), -np.sin(t)], -1),
            np.concatenate([zero, np.sin(t), np.cos(t)], -1),
        ],
        -2,
    )
    return r_pan @ r_tilt


@dataclass(frozen=True)
class SyntheticRig:
    """Stereo rig geometry; lengths in metres, focal length and principal points in pixels."""

    focal: float = 460.0
    image_size: tuple[int, int] = (640, 480)
    baseline: float = 0.12
    offset: tuple[float, float, float] = (0.0, -0.08, 0.05)  # cameras' midpoint from the rotation centre
    distortion: float = -0.12  # k1 on normalised radius (barrel)
    right_roll_deg: float = 1.5
    principal_left: tuple[float, float] = (4.0, -3.0)  # centred px
    principal_right: tuple[float, float] = (-5.0, 2.0)

    def project(self, points: FloatArray, pan: FloatArray, tilt: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Centred pixels ``(..., 2)`` of world ``points (..., 3)`` in the left and right camera, and a visibility mask."""
        rot = _rotation(np.asarray(pan, float), np.asarray(tilt, float))
        off = np.asarray(self.offset)
        half = np.array([self.baseline / 2.0, 0.0, 0.0])
        roll = np.radians(self.right_roll_deg)
        r_roll = np.array([[np.cos(roll), -np.sin(roll), 0.0], [np.sin(roll), np.cos(roll), 0.0], [0.0, 0.0, 1.0]])
        w, h = self.image_size
        outs = []
        visible = np.ones(points.shape[:-1], bool)
        for centre, principal, extra in ((off - half, self.principal_left, np.eye(3)), (off + half, self.principal_right, r_roll)):
            cam_rot = rot @ extra
            cam_pos = np.einsum("...ij,j->...i", rot, centre)
            local = np.einsum("...ji,...j->...i", cam_rot, points - cam_pos)
            z = local[..., 2]
            safe_z = np.where(z > 1e-3, z, 1e-3)
            norm = local[..., :2] / safe_z[..., None]
            radius2 = np.sum(norm**2, -1, keepdims=True)
            pix = self.focal * norm * (1.0 + self.distortion * radius2) + np.asarray(principal)
            outs.append(pix)
            visible &= (z > 0.1) & (np.abs(pix[..., 0]) < w / 2 - 1) & (np.abs(pix[..., 1]) < h / 2 - 1) & (radius2[..., 0] < 0.6)
        return outs[0], outs[1], visible


def synthetic_samples(
    n_saccades: int,
    per_saccade: int = 100,
    *,
    rig: SyntheticRig | None = None,
    max_step: float = 25.0,
    pan_range: tuple[float, float] = (-90.0, 90.0),
    tilt_range: tuple[float, float] = (-47.0, 31.0),
    depth_range: tuple[float, float] = (1.5, 6.0),
    random_state: int | np.random.Generator | None = None,
) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int64], FloatArray]:
    """Motion vectors of a random-walk trajectory: ``inputs (N, 8)``, ``outputs (N, 4)``, ``saccade_index (N,)``, ``states (S+1, 2)``.

    Each saccade keeps up to ``per_saccade`` scene points visible in both cameras before and after.
    """
    rig = rig or SyntheticRig()
    rng = np.random.default_rng(random_state)
    states = np.empty((n_saccades + 1, 2))
    states[0] = rng.uniform([pan_range[0], tilt_range[0]], [pan_range[1], tilt_range[1]])
    for k in range(n_saccades):
        step = rng.uniform(-max_step, max_step, 2)
        states[k + 1] = np.clip(states[k] + step, [pan_range[0], tilt_range[0]], [pan_range[1], tilt_range[1]])
    inputs, outputs, index = [], [], []
    n_points = per_saccade * 6
    for k in range(n_saccades):
        # Points around the gaze direction halfway between the two states, at random depths.
        mid = 0.5 * (states[k] + states[k + 1])
        direction_pan = mid[0] + rng.uniform(-45.0, 45.0, n_points)
        direction_tilt = mid[1] + rng.uniform(-35.0, 35.0, n_points)
        axis = _rotation(direction_pan, direction_tilt)[..., :, 2]
        points = axis * rng.uniform(*depth_range, n_points)[:, None]
        left0, right0, vis0 = rig.project(points, states[k, 0], states[k, 1])
        left1, right1, vis1 = rig.project(points, states[k + 1, 0], states[k + 1, 1])
        keep = np.flatnonzero(vis0 & vis1)[:per_saccade]
        if keep.size == 0:
            continue
        m = keep.size
        inputs.append(np.hstack([np.tile(states[k], (m, 1)), np.tile(states[k + 1], (m, 1)), left0[keep], right0[keep]]))
        outputs.append(np.hstack([left1[keep], right1[keep]]))
        index.append(np.full(m, k, np.int64))
    return np.vstack(inputs), np.vstack(outputs), np.concatenate(index), states
