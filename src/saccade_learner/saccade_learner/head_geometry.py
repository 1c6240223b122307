"""A global model of the head's geometry, fitted to the motion vectors themselves (no calibration).

The locally weighted forward model (:mod:`saccade_learner.forward_model`) interpolates well where it
has seen data but extrapolates poorly: a nearer scene brings disparities, and hence parallax, that
the exploration never produced. The physics behind the motion of a feature is simple, though: two
cameras rigidly mounted on a tilt platform that turns about a tilt axis, carried by a pan axis. This
module writes that physics down with unknown parameters and fits them to the observed motion
vectors by robust non-linear least squares:

* each camera: focal lengths ``fx, fy``, principal point offset ``cx, cy`` (centred px), radial
  ``k1, k2, k3`` and tangential ``p1, p2`` lens distortion (OpenCV's model);
* the left camera's pose on the tilt platform (rotation vector and position), the right camera's
  pose relative to the left (rotation vector, baseline direction; the baseline length is the unit
  of length, since images alone cannot tell the scale);
* the tilt axis: its angle to the plane perpendicular to the pan axis, and its offset from the
  pan axis along the optical axis.

The pan and tilt directions (which way a positive command turns) and a first focal length come
from the data (median feature motion per degree). A feature's depth is not a parameter: it is
triangulated from its two pixels ``p_l(t), p_r(t)`` with the current stereo geometry, as an inverse
depth, so a feature at infinity is exact and nearer ones get the parallax that the cameras'
offsets from the axes cause. The fit releases the parameters in stages (rotations with every
feature at infinity and an ideal lens, then the lens, then everything), each refitted after
trimming outliers, so false matches do not pull it.

Units: states in degrees, pixels centred (origin at the image centre, x right, y down), as every
core module. The model answers the forward model's question, ``(s(t), s(t+1), p_l(t), p_r(t)) ->
(p_l(t+1), p_r(t+1))``, for any batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

__all__ = ["GeometryFitResult", "HeadGeometry", "PARAMETER_NAMES"]

FloatArray = npt.NDArray[np.float64]

_CAMERA = ("fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1", "p2")
PARAMETER_NAMES: tuple[str, ...] = (
    *(f"left_{n}" for n in _CAMERA),
    *(f"right_{n}" for n in _CAMERA),
    "mount_rx", "mount_ry", "mount_rz",  # left camera orientation on the tilt platform (rotation vector, rad)
    "mount_x", "mount_y", "mount_z",  # left camera position in the tilt frame (baselines)
    "stereo_rx", "stereo_ry", "stereo_rz",  # right camera orientation in the left camera frame (rotation vector, rad)
    "baseline_azimuth", "baseline_elevation",  # direction of the right camera from the left (rad)
    "tilt_axis_angle",  # angle of the tilt axis out of the plane perpendicular to the pan axis (rad)
    "tilt_axis_offset",  # tilt axis offset from the pan axis along the optical axis (baselines)
)  # fmt: skip
_INDEX = {name: i for i, name in enumerate(PARAMETER_NAMES)}
_N = len(PARAMETER_NAMES)
_TRANSLATION = [_INDEX[n] for n in ("mount_x", "mount_y", "mount_z", "baseline_azimuth", "baseline_elevation",
                                    "tilt_axis_offset")]  # fmt: skip
_KINEMATIC = [_INDEX[n] for n in ("mount_rx", "mount_ry", "mount_rz", "mount_x", "mount_y", "mount_z", "tilt_axis_angle",
                                   "tilt_axis_offset")]  # fmt: skip
_NEWTON_STEPS = 8  # at most
_NEWTON_TOLERANCE = 1e-13  # normalised image coordinates: far below a micro-pixel
_LENS = [_INDEX[f"{side}_{n}"] for side in ("left", "right") for n in ("k1", "k2", "k3", "p1", "p2")]
_HIGHER_LENS = [_INDEX[f"{side}_{n}"] for side in ("left", "right") for n in ("k2", "k3", "p1", "p2")]
# The fit releases the parameters in stages, each from where the last one ended, so that no stage starts
# far from its basin: rotations and focal lengths with every feature at infinity and an ideal lens;
# then the radial k1; then the rest of the lens; then everything, depths triangulated (parallax).
_STAGES: tuple[tuple[npt.NDArray[np.int64], bool], ...] = (
    (np.setdiff1d(np.arange(_N), np.r_[_TRANSLATION, _LENS]), False),
    (np.setdiff1d(np.arange(_N), np.r_[_TRANSLATION, _HIGHER_LENS]), False),
    (np.setdiff1d(np.arange(_N), _TRANSLATION), False),
    (np.arange(_N), True),
)
_MIN_DEPTH = 1e-3  # a ray component along the optical axis below this is clamped (behind the camera)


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

    def project(self, v: FloatArray) -> FloatArray:
        """Camera-frame rays ``(n, 3)`` to centred pixels ``(n, 2)``."""
        z = np.maximum(v[:, 2], _MIN_DEPTH)
        xd, yd = self.distort(v[:, 0] / z, v[:, 1] / z)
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
        return np.stack([x, y, np.ones_like(x)], axis=1)


def _depths(d_l: FloatArray, d_r: FloatArray, r_s: FloatArray, t_s: FloatArray) -> tuple[FloatArray, FloatArray]:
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
    rho = (ux * vx + uy * vy) / np.maximum(vx * vx + vy * vy, 1e-12)
    rho_r = rho / np.maximum(a[:, 2] - rho * b[2], _MIN_DEPTH)
    return rho, rho_r


class _Evaluator:
    """The model on one fixed batch of inputs, caching what a parameter change leaves alone.

    A numerical Jacobian changes one parameter at a time: the rays of a camera whose intrinsics did
    not change, and the poses when no kinematic parameter changed, are reused (keyed by value).
    """

    def __init__(self, model: HeadGeometry, inputs: FloatArray) -> None:
        self.model = model
        self.inputs = inputs
        n = inputs.shape[0]
        states = np.concatenate([inputs[:, 0:2], inputs[:, 2:4]])
        self.states, inverse = np.unique(states, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        self.start, self.end = inverse[:n], inverse[n:]
        self._rays: dict[tuple[int, bytes], FloatArray] = {}
        self._poses: dict[bytes, tuple[FloatArray, FloatArray]] = {}

    def _cached_rays(self, k: int, camera: _Camera, pixels: FloatArray) -> FloatArray:
        key = (k, np.array([camera.fx, camera.fy, camera.cx, camera.cy, camera.k1, camera.k2, camera.k3, camera.p1,
                            camera.p2]).tobytes())  # fmt: skip
        rays = self._rays.get(key)
        if rays is None:
            if len(self._rays) > 8:
                self._rays.clear()
            rays = self._rays[key] = camera.rays(pixels)
        return rays

    def _cached_poses(self, p: FloatArray) -> tuple[FloatArray, FloatArray]:
        key = p[_KINEMATIC].tobytes()
        poses = self._poses.get(key)
        if poses is None:
            if len(self._poses) > 8:
                self._poses.clear()
            poses = self._poses[key] = self.model._poses(p, self.states)
        return poses

    def predict(self, p: FloatArray, parallax: bool = True) -> FloatArray:
        model, inputs = self.model, self.inputs
        left_cam, right_cam = model._cameras(p)
        r_s, t_s = model._stereo(p)
        d_l = self._cached_rays(0, left_cam, inputs[:, 4:6])
        d_r = self._cached_rays(1, right_cam, inputs[:, 6:8])
        if parallax:
            rho, rho_r = _depths(d_l, d_r, r_s, t_s)
        else:
            rho = rho_r = np.zeros(inputs.shape[0])
        rot_u, trans_u = self._cached_poses(p)
        rot0, rot1 = rot_u[self.start], rot_u[self.end]
        # camera at s(t) -> camera at s(t+1): X1 = R1^T (R0 X0 + t0 - t1)
        r_rel = np.matmul(rot1.transpose(0, 2, 1), rot0)
        t_rel = np.einsum("nji,nj->ni", rot1, trans_u[self.start] - trans_u[self.end])
        v_l = np.einsum("nij,nj->ni", r_rel, d_l) + rho[:, None] * t_rel
        # right: X_r0 = d_r / rho_r, in the left frame R_s X_r0 + t_s, moved, back in the right frame R_s^T (X - t_s)
        x0 = d_r @ r_s.T + rho_r[:, None] * t_s
        x1 = np.einsum("nij,nj->ni", r_rel, x0) + rho_r[:, None] * (t_rel - t_s)
        v_r = x1 @ r_s
        return np.hstack([left_cam.project(v_l), right_cam.project(v_r)])


@dataclass(frozen=True)
class GeometryFitResult:
    """Outcome of :meth:`HeadGeometry.fit`, in the style of ``scipy.optimize.OptimizeResult``."""

    x: FloatArray  # (n_parameters,) fitted parameters, in the order of PARAMETER_NAMES
    fun: float  # robust cost at x
    nit: int  # least-squares iterations over both stages
    nfev: int  # model evaluations over both stages
    success: bool
    message: str
    rms_px: float  # RMS prediction error on the fitting samples kept as inliers (all four coordinates)
    median_px: float  # median per-coordinate absolute error on those samples
    n_samples: int  # motion vectors used for the fit
    n_inliers: int  # of which kept after trimming the outliers


class HeadGeometry:
    """Pan-tilt stereo head kinematics and cameras, self-calibrated from motion vectors (module docstring).

    Parameters
    ----------
    max_samples:
        Motion vectors used by the fit [6000], drawn evenly at random (the fit needs few: 31 parameters).
    outlier_factor, min_outlier_px:
        After each fit, vectors whose largest coordinate error exceeds ``outlier_factor`` robust
        standard deviations (1.4826 x median) [5], and at least ``min_outlier_px`` [2 px], are left
        out of the next fit.
    trim_rounds:
        Refits after trimming, per stage [2].
    max_nfev:
        Iteration budget of each least-squares fit [40]: at most ``max_nfev`` Jacobians and steps.
    random_state:
        Seed or ``numpy.random.Generator`` for the choice of samples.

    Fitted attributes: ``params_ (31,)`` (see :data:`PARAMETER_NAMES`), ``pan_sign_``, ``tilt_sign_``
    (which way a positive command turns the cameras in the camera frame), ``r2_max_ (2,)`` (squared
    normalised radius of the data per camera), ``fit_result_``.
    """

    def __init__(
        self,
        max_samples: int = 4000,
        outlier_factor: float = 5.0,
        min_outlier_px: float = 2.0,
        trim_rounds: int = 2,
        max_nfev: int = 40,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        for name, value, minimum in (("max_samples", max_samples, 50), ("trim_rounds", trim_rounds, 0), ("max_nfev", max_nfev, 1)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
                raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
        for name, number in (("outlier_factor", outlier_factor), ("min_outlier_px", min_outlier_px)):
            if not (isinstance(number, (int, float)) and math.isfinite(number) and number > 0):
                raise ValueError(f"{name} must be a positive number, got {number!r}")
        self.max_samples = int(max_samples)
        self.outlier_factor = float(outlier_factor)
        self.min_outlier_px = float(min_outlier_px)
        self.trim_rounds = int(trim_rounds)
        self.max_nfev = int(max_nfev)
        self.random_state = random_state

    # --- parameters -----------------------------------------------------------------------------

    @classmethod
    def from_params(cls, params: npt.ArrayLike, pan_sign: float, tilt_sign: float, r2_max: npt.ArrayLike) -> HeadGeometry:
        """A fitted model from stored parameters (see :meth:`state_arrays`); raises ``ValueError`` on bad values."""
        p = np.asarray(params, dtype=np.float64)
        r2 = np.asarray(r2_max, dtype=np.float64)
        if p.shape != (_N,) or not np.all(np.isfinite(p)):
            raise ValueError(f"head geometry parameters must be {_N} finite numbers, got shape {p.shape}")
        if r2.shape != (2,) or not np.all(np.isfinite(r2)) or not np.all(r2 > 0):
            raise ValueError(f"r2_max must be two positive numbers, got {r2_max!r}")
        if pan_sign not in (-1.0, 1.0) or tilt_sign not in (-1.0, 1.0):
            raise ValueError(f"pan_sign and tilt_sign must be -1 or +1, got {pan_sign!r}, {tilt_sign!r}")
        for side in ("left", "right"):
            for n in ("fx", "fy"):
                if not p[_INDEX[f"{side}_{n}"]] > 0:
                    raise ValueError(f"{side}_{n} must be positive, got {p[_INDEX[f'{side}_{n}']]!r}")
        model = cls()
        model.params_ = p.copy()
        model.pan_sign_, model.tilt_sign_ = float(pan_sign), float(tilt_sign)
        model.r2_max_ = r2.copy()
        return model

    def state_arrays(self) -> FloatArray:
        """Everything a fitted model needs, as one ``(35,)`` array: params, pan sign, tilt sign, r2_max."""
        self._check_fitted()
        return np.concatenate([self.params_, [self.pan_sign_, self.tilt_sign_], self.r2_max_])

    @classmethod
    def from_state_array(cls, state: npt.ArrayLike) -> HeadGeometry:
        """Inverse of :meth:`state_arrays`."""
        s = np.asarray(state, dtype=np.float64)
        if s.shape != (_N + 4,):
            raise ValueError(f"a head-geometry state must have shape ({_N + 4},), got {s.shape}")
        return cls.from_params(s[:_N], float(s[_N]), float(s[_N + 1]), s[_N + 2 :])

    def parameters(self) -> dict[str, float]:
        """The fitted parameters by name."""
        self._check_fitted()
        return {name: float(v) for name, v in zip(PARAMETER_NAMES, self.params_, strict=True)}

    @property
    def focal_px(self) -> float:
        """Mean fitted focal length of the two cameras, px: ``1/focal_px`` rad per px at the image centre."""
        self._check_fitted()
        return float(np.mean([self.params_[_INDEX[f"{s}_{n}"]] for s in ("left", "right") for n in ("fx", "fy")]))

    def _check_fitted(self) -> None:
        if not hasattr(self, "params_"):
            raise ValueError("this HeadGeometry is not fitted yet: call fit(inputs, outputs) first")

    # --- the model ------------------------------------------------------------------------------

    def _cameras(self, p: FloatArray) -> tuple[_Camera, _Camera]:
        out = []
        for k, side in enumerate(("left", "right")):
            values = {n: float(p[_INDEX[f"{side}_{n}"]]) for n in _CAMERA}
            out.append(_Camera(**values, r2_max=float(self.r2_max_[k])))
        return out[0], out[1]

    def _stereo(self, p: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Right camera orientation ``R_s`` and position ``t_s`` (unit length) in the left camera frame."""
        rot = _rotvec(p[[_INDEX["stereo_rx"], _INDEX["stereo_ry"], _INDEX["stereo_rz"]]])
        az, el = p[_INDEX["baseline_azimuth"]], p[_INDEX["baseline_elevation"]]
        direction = np.array([math.cos(el) * math.cos(az), math.sin(el), math.cos(el) * math.sin(az)])
        return rot, direction

    def _poses(self, p: FloatArray, states: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Left camera pose in the base frame, ``R (n, 3, 3)`` and ``t (n, 3)``, at ``states (n, 2)`` degrees."""
        pan = np.radians(states[:, 0]) * self.pan_sign_
        tilt = np.radians(states[:, 1]) * self.tilt_sign_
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

    def _predict(self, p: FloatArray, inputs: FloatArray, parallax: bool = True) -> FloatArray:
        return _Evaluator(self, inputs).predict(p, parallax)

    def feature_arrays(self, state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike) -> FloatArray:
        """What the compiled one-feature path (:mod:`saccade_learner.fast_predict`) needs, packed in ``(60,)``:
        every quantity of :meth:`predict` that depends only on the start state and the feature's pixels
        (its rays, depth and start pose folded together), and the parameters. The layout is
        ``fast_predict``'s ``_G_*`` offsets."""
        self._check_fitted()
        p = self.params_
        left_cam, right_cam = self._cameras(p)
        r_s, t_s = self._stereo(p)
        d_l = left_cam.rays(np.asarray(p_left, dtype=np.float64).reshape(1, 2))
        d_r = right_cam.rays(np.asarray(p_right, dtype=np.float64).reshape(1, 2))
        rho, rho_r = _depths(d_l, d_r, r_s, t_s)
        rot0, trans0 = self._poses(p, np.asarray(state, dtype=np.float64).reshape(1, 2))
        x0 = d_r[0] @ r_s.T + rho_r[0] * t_s  # the right ray in the left camera frame, scaled to the same point
        angle = p[_INDEX["tilt_axis_angle"]]
        cams = [[c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.k3, c.p1, c.p2] for c in (left_cam, right_cam)]
        packed = np.concatenate([
            [self.pan_sign_, self.tilt_sign_], [math.cos(angle), math.sin(angle), 0.0],
            _rotvec(p[[_INDEX["mount_rx"], _INDEX["mount_ry"], _INDEX["mount_rz"]]]).ravel(),
            p[[_INDEX["mount_x"], _INDEX["mount_y"], _INDEX["mount_z"]]], [0.0, 0.0, p[_INDEX["tilt_axis_offset"]]],
            rot0[0] @ d_l[0] + rho[0] * trans0[0], rot0[0] @ x0 + rho_r[0] * trans0[0], [rho[0], rho_r[0]],
            r_s.ravel(), t_s, np.ravel(cams), self.r2_max_,
        ])  # fmt: skip
        return np.ascontiguousarray(packed, dtype=np.float64)

    def predict(self, inputs: npt.ArrayLike) -> FloatArray:
        """Predicted ``(M, 4)`` centred pixels ``(p_l(t+1), p_r(t+1))`` for ``inputs (M, 8)``."""
        self._check_fitted()
        a = np.asarray(inputs, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 8:
            raise ValueError(f"inputs must have shape (M, 8), got {a.shape}")
        if a.shape[0] == 0:
            return np.empty((0, 4))
        return self._predict(self.params_, a)

    def inliers(self, inputs: npt.ArrayLike, outputs: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Which motion vectors the model explains: largest coordinate error within ``outlier_factor`` robust
        standard deviations of all of them (and at most ``min_outlier_px`` otherwise); the rest are false
        matches or features the physics does not cover (the rule that trims the fit)."""
        u = np.asarray(outputs, dtype=np.float64)
        error = np.abs(self.predict(inputs) - u).max(axis=1)
        if error.size == 0:
            return np.zeros(0, dtype=bool)
        limit = max(self.outlier_factor * 1.4826 * float(np.median(error)), self.min_outlier_px)
        return np.asarray(error <= limit)

    # --- fitting --------------------------------------------------------------------------------

    def _initial(self, a: FloatArray, u: FloatArray) -> FloatArray:
        """Signs of the axes and a first focal length from the median motion per degree; the rest nominal."""
        shift = a[:, 2:4] - a[:, 0:2]
        motion = u[:, 0:2] - a[:, 4:6]
        gains = []
        for axis in range(2):
            other = 1 - axis
            use = (np.abs(shift[:, axis]) > 1.0) & (np.abs(shift[:, axis]) > 2.0 * np.abs(shift[:, other]))
            if not np.any(use):
                use = np.abs(shift[:, axis]) > 1e-6
            if not np.any(use):
                raise ValueError(f"the motion vectors hold no {'pan' if axis == 0 else 'tilt'} motion: cannot fit the head geometry")
            gains.append(float(np.median(motion[use, axis] / np.radians(shift[use, axis]))))
        if not all(math.isfinite(g) and g != 0 for g in gains):
            raise ValueError(f"cannot estimate the image motion per degree from the data (got {gains})")
        # a pan command that moves features right (+x) turns the camera about -y; tilt moving them down, about +x
        self.pan_sign_ = -1.0 if gains[0] > 0 else 1.0
        self.tilt_sign_ = 1.0 if gains[1] > 0 else -1.0
        focal = 0.5 * (abs(gains[0]) + abs(gains[1]))
        p = np.zeros(_N)
        for side in ("left", "right"):
            p[_INDEX[f"{side}_fx"]] = p[_INDEX[f"{side}_fy"]] = focal
        disparity = float(np.median(a[:, 4] - a[:, 6]))
        p[_INDEX["baseline_azimuth"]] = 0.0 if disparity >= 0 else math.pi  # right camera to the right (+x)
        return p

    def fit(self, inputs: npt.ArrayLike, outputs: npt.ArrayLike) -> HeadGeometry:
        """Fit the parameters to motion vectors ``inputs (N, 8)`` -> ``outputs (N, 4)`` (see the module docstring).

        Stages (``_STAGES``): (1) rotations and focal lengths, every feature at infinity, an ideal
        lens; (2) with the radial ``k1``; (3) with the whole lens; (4) every parameter, depths
        triangulated. Each starts where the last ended, so none starts far from its basin (a live
        exploration's first, small saccades once led a one-step fit astray: held-out RMS 6.8 px
        instead of 0.21). Each stage is a Levenberg-Marquardt fit repeated after trimming the
        vectors whose error exceeds ``outlier_factor`` robust standard deviations (false matches,
        features on moving or occluding edges), so they do not pull the fit.
        """
        a = np.asarray(inputs, dtype=np.float64)
        u = np.asarray(outputs, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != 8 or u.shape != (a.shape[0], 4):
            raise ValueError(f"inputs must be (N, 8) and outputs (N, 4), got {a.shape} and {u.shape}")
        if a.shape[0] < 50:
            raise ValueError(f"the head geometry needs at least 50 motion vectors, got {a.shape[0]}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(u))):
            raise ValueError("inputs and outputs must be finite")
        rng = np.random.default_rng(self.random_state)
        if a.shape[0] > self.max_samples:
            pick = np.sort(rng.choice(a.shape[0], self.max_samples, replace=False))
            a, u = a[pick], u[pick]
        p = self._initial(a, u)
        # the distortion polynomial is trusted out to the largest radius the data reach, with a margin
        focal = p[_INDEX["left_fx"]]
        r2 = np.array([np.max(np.sum(np.vstack([a[:, 4:6], u[:, 0:2]]) ** 2, axis=1)),
                       np.max(np.sum(np.vstack([a[:, 6:8], u[:, 2:4]]) ** 2, axis=1))]) / focal**2  # fmt: skip
        self.r2_max_ = 1.5 * r2
        nit = nfev = 0
        messages = []
        inliers = np.ones(a.shape[0], dtype=bool)
        for free_index, parallax in _STAGES:
            mask = np.zeros(_N, dtype=bool)
            mask[free_index] = True
            for _ in range(self.trim_rounds + 1):
                evaluator = _Evaluator(self, a[inliers])
                target = u[inliers].ravel()
                base = p

                def residuals(free: FloatArray) -> FloatArray:  # used by this iteration's fit only
                    q = base.copy()  # noqa: B023
                    q[mask] = free  # noqa: B023
                    return evaluator.predict(q, parallax).ravel() - target  # noqa: B023

                # Levenberg-Marquardt (MINPACK): on these small dense problems it needs a fraction of the
                # evaluations of the trust-region method (narrow lens: 6 s instead of 28 s, the same fit)
                result = least_squares(residuals, p[mask], x_scale="jac", max_nfev=self.max_nfev * (int(mask.sum()) + 1), method="lm")
                p = p.copy()
                p[mask] = result.x
                nit += int(result.njev or 0)
                nfev += int(result.nfev)
                messages.append(str(result.message))
                error = np.abs(_Evaluator(self, a).predict(p, parallax) - u).max(axis=1)
                scale = 1.4826 * float(np.median(error[inliers]))
                keep = error <= max(self.outlier_factor * scale, self.min_outlier_px)
                if np.array_equal(keep, inliers) or keep.sum() < 50:
                    break
                inliers = keep
        self.params_ = p
        error = _Evaluator(self, a).predict(p) - u
        good = error[inliers]
        self.fit_result_ = GeometryFitResult(
            x=p.copy(), fun=float(0.5 * np.sum(good**2)), nit=nit, nfev=nfev, success=bool(result.success),
            message=messages[-1], rms_px=float(np.sqrt(np.mean(good**2))),
            median_px=float(np.median(np.abs(good))), n_samples=int(a.shape[0]), n_inliers=int(inliers.sum()),
        )  # fmt: skip
        return self

    def __repr__(self) -> str:
        fitted = f", focal_px={self.focal_px:.1f}" if hasattr(self, "params_") else ""
        return f"HeadGeometry(max_samples={self.max_samples}, outlier_factor={self.outlier_factor}{fitted})"
