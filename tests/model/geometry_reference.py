"""The head geometry's formulas in vectorised numpy, as they stood before the compiled kernel: the reference
:mod:`saccade_model.geometry_kernel` is tested against (``test_geometry_kernel.py``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_model.head_geometry import _CAMERA, _INDEX, HeadGeometry

__all__ = ["reference_camera", "reference_predict"]

FloatArray = npt.NDArray[np.float64]
_NEWTON_STEPS = 8
_NEWTON_TOLERANCE = 1e-13
_MIN_DEPTH = 1e-3


def _rotation_matrices(axis: FloatArray, angle: FloatArray) -> FloatArray:
    """Rotations ``(n, 3, 3)`` about the unit ``axis (3,)`` by ``angle (n,)`` radians (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def _rotvec(v: FloatArray) -> FloatArray:
    """The ``(3, 3)`` rotation of a rotation vector (radians)."""
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    return _rotation_matrices(v / angle, np.array([angle]))[0]


@dataclass(frozen=True)
class _Camera:
    fx: float
    fy: float
    cx: float
    cy: float
    k1: float
    k2: float
    k3: float
    p1: float
    p2: float
    r2_max: float  # squared normalised radius beyond which the radial polynomial is continued linearly

    def distort(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        r2 = x * x + y * y
        radial = self._radial(r2)
        xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x)
        yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y
        return xd, yd

    def _radial(self, r2: FloatArray) -> FloatArray:
        return self._radial_and_slope(r2)[0]

    def _radial_and_slope(self, r2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The radial factor ``1 + k1 r² + k2 r⁴ + k3 r⁶`` and its derivative in ``r²``, within the data.

        Beyond ``r2_max`` the distorted radius ``r_d = r * factor`` continues along its tangent at the
        edge of the data (with a positive slope), so far outside the view the model stays monotonic
        and never folds a point back into the image: a lens polynomial fitted to the image says
        nothing about rays far outside it, and a folded one makes spurious minima for the search.
        """
        k1, k2, k3, m = self.k1, self.k2, self.k3, self.r2_max
        inside = r2 <= m
        c = np.where(inside, r2, m)
        factor = 1.0 + c * (k1 + c * (k2 + c * k3))
        slope = k1 + c * (2.0 * k2 + 3.0 * k3 * c)  # d factor / d r²
        if np.all(inside):
            return factor, slope
        rm = math.sqrt(m)
        fm = 1.0 + m * (k1 + m * (k2 + m * k3))
        edge = fm + 2.0 * m * (k1 + m * (2.0 * k2 + 3.0 * k3 * m))  # d r_d / d r at the edge
        edge = max(edge, 0.1 * max(fm, 1e-3))
        r = np.sqrt(np.where(inside, m, r2))  # only the rays beyond the edge use it
        rd = rm * fm + edge * (r - rm)
        out_factor = rd / r
        out_slope = (r * edge - rd) / (2.0 * r**3)
        return np.where(inside, factor, out_factor), np.where(inside, slope, out_slope)

    def reach(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Rays beyond ``R`` = 4 times the trusted radius drawn in: radius ``r`` -> ``R (1 + log(r / R))``."""
        r = np.hypot(x, y)
        big = 4.0 * math.sqrt(self.r2_max)
        with np.errstate(divide="ignore", invalid="ignore"):
            shrink = np.where(r > big, big * (1.0 + np.log(np.maximum(r, big) / big)) / np.maximum(r, 1e-300), 1.0)
        return x * shrink, y * shrink

    def project(self, v: FloatArray) -> FloatArray:
        """Camera-frame rays ``(n, 3)`` to centred pixels ``(n, 2)``."""
        z = np.maximum(v[:, 2], _MIN_DEPTH)
        xd, yd = self.distort(*self.reach(v[:, 0] / z, v[:, 1] / z))
        return np.stack([self.fx * xd + self.cx, self.fy * yd + self.cy], axis=1)

    def rays(self, pixels: FloatArray) -> FloatArray:
        """Centred pixels ``(n, 2)`` to ray directions ``(n, 3) = (x, y, 1)`` (undistorted, Newton's method)."""
        tx = (pixels[:, 0] - self.cx) / self.fx
        ty = (pixels[:, 1] - self.cy) / self.fy
        x, y = tx.copy(), ty.copy()
        p1, p2 = self.p1, self.p2
        for _ in range(_NEWTON_STEPS):
            r2 = x * x + y * y
            radial, slope = self._radial_and_slope(r2)
            xy = x * y
            ex = x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x * x) - tx
            ey = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * xy - ty
            j00 = radial + 2.0 * slope * x * x + 2.0 * p1 * y + 6.0 * p2 * x
            j01 = 2.0 * slope * xy + 2.0 * p1 * x + 2.0 * p2 * y
            j11 = radial + 2.0 * slope * y * y + 6.0 * p1 * y + 2.0 * p2 * x
            det = j00 * j11 - j01 * j01
            det = np.where(np.abs(det) > 1e-9, det, 1e-9)
            dx = (j11 * ex - j01 * ey) / det
            dy = (j00 * ey - j01 * ex) / det
            x -= dx
            y -= dy
            if max(float(np.max(np.abs(dx), initial=0.0)), float(np.max(np.abs(dy), initial=0.0))) < _NEWTON_TOLERANCE:
                break  # converged (quadratically: a few steps for a real lens); the rest would change nothing
        x, y = self.reach(x, y)
        return np.stack([x, y, np.ones_like(x)], axis=1)


def _depths(d_l: FloatArray, d_r: FloatArray, r_s: FloatArray, t_s: FloatArray, rho_max: float) -> tuple[FloatArray, FloatArray]:
    """Inverse depths of features seen along the rays ``d_l``, ``d_r`` ``(n, 3)``: ``rho`` along the left ray
    (``X = d_l / rho``, baselines) and ``rho_r`` of the same point along the right ray.

    The right camera sees ``R_s^T (d_l - rho t_s)`` along ``d_r``: linear least squares of that
    constraint in its cross-product form (exact for consistent rays, nearly the image error otherwise).
    """
    a = d_l @ r_s  # rows: R_s^T d_l
    b = t_s @ r_s  # R_s^T t_s
    ux = a[:, 0] - d_r[:, 0] * a[:, 2]
    uy = a[:, 1] - d_r[:, 1] * a[:, 2]
    vx = b[0] - d_r[:, 0] * b[2]
    vy = b[1] - d_r[:, 1] * b[2]
    rho = np.clip((ux * vx + uy * vy) / np.maximum(vx * vx + vy * vy, 1e-12), 0.0, rho_max)
    rho_r = rho / np.maximum(a[:, 2] - rho * b[2], _MIN_DEPTH)
    return rho, rho_r


def _cameras(model: HeadGeometry, p: FloatArray) -> tuple[_Camera, _Camera]:
    out = []
    for k, side in enumerate(("left", "right")):
        values = {n: float(p[_INDEX[f"{side}_{n}"]]) for n in _CAMERA}
        out.append(_Camera(**values, r2_max=float(model.r2_max_[k])))
    return out[0], out[1]


def _poses(model: HeadGeometry, p: FloatArray, states: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Left camera pose in the base frame, ``R (n, 3, 3)`` and ``t (n, 3)``, at ``states (n, 2)`` degrees."""
    pan = np.radians(states[:, 0]) * model.pan_sign_
    tilt = np.radians(states[:, 1]) * model.tilt_sign_
    angle = p[_INDEX["tilt_axis_angle"]]
    tilt_axis = np.array([math.cos(angle), math.sin(angle), 0.0])
    r_pan = _rotation_matrices(np.array([0.0, 1.0, 0.0]), pan)
    r_tilt = _rotation_matrices(tilt_axis, tilt)
    mount_r = _rotvec(p[[_INDEX["mount_rx"], _INDEX["mount_ry"], _INDEX["mount_rz"]]])
    mount_t = p[[_INDEX["mount_x"], _INDEX["mount_y"], _INDEX["mount_z"]]]
    offset = np.array([0.0, 0.0, p[_INDEX["tilt_axis_offset"]]])
    r_pt = r_pan @ r_tilt
    rotation = r_pt @ mount_r
    translation = np.einsum("nij,j->ni", r_pan, offset) + np.einsum("nij,j->ni", r_pt, mount_t)
    return rotation, translation


def _stereo(p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Right camera orientation ``R_s`` and position ``t_s`` (unit length) in the left camera frame."""
    rot = _rotvec(p[[_INDEX["stereo_rx"], _INDEX["stereo_ry"], _INDEX["stereo_rz"]]])
    az, el = p[_INDEX["baseline_azimuth"]], p[_INDEX["baseline_elevation"]]
    direction = np.array([math.cos(el) * math.cos(az), math.sin(el), math.cos(el) * math.sin(az)])
    return rot, direction


def reference_camera(model: HeadGeometry, cam: int) -> _Camera:
    """Camera ``cam`` (0 left, 1 right) of a fitted ``model``, with numpy's ``project`` and ``rays``."""
    return _cameras(model, model.params_)[cam]


def reference_predict(model: HeadGeometry, p: FloatArray, inputs: FloatArray, parallax: bool = True) -> FloatArray:
    """``HeadGeometry``'s prediction for ``inputs (n, 8)`` with parameters ``p``, every step a whole-array operation."""
    left_cam, right_cam = _cameras(model, p)
    r_s, t_s = _stereo(p)
    d_l = left_cam.rays(inputs[:, 4:6])
    d_r = right_cam.rays(inputs[:, 6:8])
    if parallax:
        rho, rho_r = _depths(d_l, d_r, r_s, t_s, model.rho_max_)
    else:
        rho = rho_r = np.zeros(inputs.shape[0])
    rot0, trans0 = _poses(model, p, inputs[:, 0:2])
    rot1, trans1 = _poses(model, p, inputs[:, 2:4])
    # camera at s(t) -> camera at s(t+1): X1 = R1^T (R0 X0 + t0 - t1)
    r_rel = np.matmul(rot1.transpose(0, 2, 1), rot0)
    t_rel = np.einsum("nji,nj->ni", rot1, trans0 - trans1)
    v_l = np.einsum("nij,nj->ni", r_rel, d_l) + rho[:, None] * t_rel
    # right: X_r0 = d_r / rho_r, in the left frame R_s X_r0 + t_s, moved, back in the right frame R_s^T (X - t_s)
    x0 = d_r @ r_s.T + rho_r[:, None] * t_s
    x1 = np.einsum("nij,nj->ni", r_rel, x0) + rho_r[:, None] * (t_rel - t_s)
    v_r = x1 @ r_s
    return np.hstack([left_cam.project(v_l), right_cam.project(v_r)])
