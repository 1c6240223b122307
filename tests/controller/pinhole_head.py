"""Ideal pinhole head for the controller tests: rotation about the optical centre, no distortion.

Camera-to-world rotation ``R = R_pan R_tilt`` (x right, y down, z forward), the convention of
``docs/CONVENTIONS.md``: positive pan turns left so features move right, positive tilt turns up so
features move down. States in degrees, pixels centred.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["PinholeMotionModel", "project", "rotation"]

FloatArray = npt.NDArray[np.float64]


def rotation(pan_deg: npt.ArrayLike, tilt_deg: npt.ArrayLike) -> FloatArray:
    """Camera-to-world rotations ``(..., 3, 3)``."""
    p, t = np.radians(np.asarray(pan_deg, float)), np.radians(np.asarray(tilt_deg, float))
    cp, sp, ct, st = np.cos(p), np.sin(p), np.cos(t), np.sin(t)
    zero, one = np.zeros_like(p), np.ones_like(p)
    r_pan = np.stack([np.stack([cp, zero, -sp], -1), np.stack([zero, one, zero], -1), np.stack([sp, zero, cp], -1)], -2)
    r_tilt = np.stack([np.stack([one, zero, zero], -1), np.stack([zero, ct, -st], -1), np.stack([zero, st, ct], -1)], -2)
    return r_pan @ r_tilt


def project(ray_world: FloatArray, state: npt.ArrayLike, focal: float) -> FloatArray:
    """Centred pixel ``(..., 2)`` of world directions ``(..., 3)`` seen at ``state (..., 2)``."""
    s = np.asarray(state, float)
    local = np.einsum("...ji,...j->...i", rotation(s[..., 0], s[..., 1]), ray_world)
    return focal * local[..., :2] / local[..., 2:3]


class PinholeMotionModel:
    """A forward model (paper eq. 3) that is exact for the ideal pinhole head; counts predict calls."""

    def __init__(self, focal: float) -> None:
        self.focal = focal
        self.calls: list[FloatArray] = []

    def predict(self, inputs: FloatArray) -> FloatArray:
        self.calls.append(np.array(inputs))
        s0, s1 = inputs[:, 0:2], inputs[:, 2:4]
        out = np.empty((inputs.shape[0], 4))
        for k, cols in enumerate((slice(4, 6), slice(6, 8))):
            pix = inputs[:, cols]
            ray_cam = np.column_stack([pix, np.full(pix.shape[0], self.focal)])
            ray = np.einsum("...ij,...j->...i", rotation(s0[:, 0], s0[:, 1]), ray_cam)
            out[:, 2 * k : 2 * k + 2] = project(ray, s1, self.focal)
        return out
