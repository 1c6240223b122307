"""A global model of the head's geometry, fitted to the motion vectors themselves (no calibration).

The locally weighted forward model (:mod:`saccade_model.forward_model`) interpolates well where it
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

from saccade_core.units import radians
from saccade_core.validation import integer, positive_number
from saccade_model import geometry_kernel as kernel

__all__ = ["GeometryFitResult", "HeadGeometry", "PARAMETER_NAMES"]

FloatArray = npt.NDArray[np.float64]

_CAMERA = ("fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1", "p2")
PARAMETER_NAMES: tuple[str, ...] = (
    *(f"left_{n}" for n in _CAMERA),
    *(f"right_{n}" for n in _CAMERA),
    "mount_rx",
    "mount_ry",
    "mount_rz",  # left camera orientation on the tilt platform (rotation vector, rad)
    "mount_x",
    "mount_y",
    "mount_z",  # left camera position in the tilt frame (baselines)
    "stereo_rx",
    "stereo_ry",
    "stereo_rz",  # right camera orientation in the left camera frame (rotation vector, rad)
    "baseline_azimuth",
    "baseline_elevation",  # direction of the right camera from the left (rad)
    "tilt_axis_angle",  # angle of the tilt axis out of the plane perpendicular to the pan axis (rad)
    "tilt_axis_offset",  # tilt axis offset from the pan axis along the optical axis (baselines)
)
_INDEX = {name: i for i, name in enumerate(PARAMETER_NAMES)}
_N = len(PARAMETER_NAMES)
_TRANSLATION = [_INDEX[n] for n in ("mount_x", "mount_y", "mount_z", "baseline_azimuth", "baseline_elevation", "tilt_axis_offset")]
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
_MOUNT_ROTATION = [_INDEX[n] for n in ("mount_rx", "mount_ry", "mount_rz")]
_MOUNT_POSITION = [_INDEX[n] for n in ("mount_x", "mount_y", "mount_z")]
_STEREO_ROTATION = [_INDEX[n] for n in ("stereo_rx", "stereo_ry", "stereo_rz")]
_CAMERAS = [_INDEX[f"{side}_{n}"] for side in ("left", "right") for n in _CAMERA]  # the kernel's order


def _rotvec(v: FloatArray) -> FloatArray:
    """The ``(3, 3)`` rotation of a rotation vector (radians, Rodrigues)."""
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    a = v / angle
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.asarray(np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k), dtype=np.float64)


class _Evaluator:
    """The model on one fixed batch of inputs ``(n, 8)``, caching what a parameter change leaves alone.

    A numerical Jacobian changes one parameter at a time: the rays of a camera whose intrinsics did
    not change are reused (keyed by value); the rest is one compiled pass over the rows
    (:func:`saccade_model.geometry_kernel.predict_rows`).
    """

    def __init__(self, model: HeadGeometry, inputs: FloatArray) -> None:
        self.model = model
        self.states = np.ascontiguousarray(inputs[:, 0:4])
        self.pixels = (np.ascontiguousarray(inputs[:, 4:6]), np.ascontiguousarray(inputs[:, 6:8]))
        self._rays: dict[tuple[int, bytes], FloatArray] = {}

    def rays(self, cam: int, g: FloatArray) -> FloatArray:
        """The rays ``(n, 2)`` of camera ``cam``'s pixels under the packed parameters ``g`` (cached by intrinsics)."""
        return self._cached_rays(cam, g)

    def _cached_rays(self, cam: int, g: FloatArray) -> FloatArray:
        c = kernel.G_CAMS + 9 * cam
        key = (cam, np.r_[g[c : c + 9], g[kernel.G_R2 + cam]].tobytes())
        rays = self._rays.get(key)
        if rays is None:
            if len(self._rays) > 8:
                self._rays.clear()
            rays = self._rays[key] = np.empty((self.states.shape[0], 2))
            kernel.rays_into(g, cam, self.pixels[cam], rays)
        return rays

    def predict(self, p: FloatArray, parallax: bool = True) -> FloatArray:
        g = self.model._packed(p)  # noqa: SLF001
        out = np.empty((self.states.shape[0], 4))
        kernel.predict_rows(g, self.states, self._cached_rays(0, g), self._cached_rays(1, g), parallax, out)
        return out


@dataclass(frozen=True)
class GeometryFitResult:
    """Outcome of :meth:`HeadGeometry.fit`, in the style of ``scipy.optimize.OptimizeResult``."""

    x: FloatArray  # (n_parameters,) fitted parameters, in the order of PARAMETER_NAMES
    fun: float  # robust cost at x
    nit: int  # least-squares fits run: stages times trimming rounds (MINPACK's LM reports no iteration count)
    nfev: int  # residual evaluations over all of them, as scipy counts them (not the numerical Jacobians' columns)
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
        Motion vectors used by the fit [4000], drawn evenly at random (the fit needs few: 31 parameters).
    outlier_factor, min_outlier_px:
        After each fit, vectors whose largest coordinate error exceeds ``outlier_factor`` robust
        standard deviations (1.4826 x median) [5], and at least ``min_outlier_px`` [2 px], are left
        out of the next fit.
    trim_rounds:
        Refits after trimming, per stage [2].
    max_nfev:
        Iteration budget of each least-squares fit [40]: at most ``max_nfev`` Jacobians and steps.
    max_first_stage_error:
        The largest median error of the first stage's fit (rotations and focal lengths, an ideal lens, every
        feature at infinity), as a fraction of the focal length [0.2]: a head leaves a few percent (the lens and
        the parallax it ignores), vectors that no head explains (a matcher's garbage, a view full of things
        moving) a third or more. Beyond it the fit stops at once with ``ValueError`` instead of spending the
        later stages' budgets on them.
    random_state:
        Seed or ``numpy.random.Generator`` for the choice of samples.

    Fitted attributes: ``params_ (31,)`` (see :data:`PARAMETER_NAMES`), ``pan_sign_``, ``tilt_sign_``
    (which way a positive command turns the cameras in the camera frame), ``r2_max_ (2,)`` (squared
    normalised radius of the data per camera), ``rho_max_`` (the largest inverse depth the model gives a
    feature, baselines^-1: that of a disparity of the images' whole width, which no stereo match can
    exceed), ``fit_result_``.
    """

    params_: FloatArray
    pan_sign_: float
    tilt_sign_: float

    def __init__(
        self,
        max_samples: int = 4000,
        outlier_factor: float = 5.0,
        min_outlier_px: float = 2.0,
        trim_rounds: int = 2,
        max_nfev: int = 40,
        max_first_stage_error: float = 0.2,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        self.max_samples = integer("max_samples", max_samples, 50, floats=False)
        self.outlier_factor = positive_number("outlier_factor", outlier_factor)
        self.min_outlier_px = positive_number("min_outlier_px", min_outlier_px, unit="px")
        self.trim_rounds = integer("trim_rounds", trim_rounds, 0, floats=False)
        self.max_nfev = integer("max_nfev", max_nfev, 1, floats=False)
        self.max_first_stage_error = positive_number("max_first_stage_error", max_first_stage_error)
        self.random_state = random_state

    # --- parameters -----------------------------------------------------------------------------

    @classmethod
    def from_params(cls, params: npt.ArrayLike, pan_sign: float, tilt_sign: float, r2_max: npt.ArrayLike, rho_max: float = math.inf) -> HeadGeometry:
        """A fitted model from stored parameters (see :meth:`state_arrays`); raises ``ValueError`` on bad values."""
        p = np.asarray(params, dtype=np.float64)
        r2 = np.asarray(r2_max, dtype=np.float64)
        if p.shape != (_N,) or not np.all(np.isfinite(p)):
            raise ValueError(f"head geometry parameters must be {_N} finite numbers, got shape {p.shape}")
        if r2.shape != (2,) or not np.all(np.isfinite(r2)) or not np.all(r2 > 0):
            raise ValueError(f"r2_max must be two positive numbers, got {r2_max!r}")
        if not (isinstance(rho_max, (int, float, np.floating)) and rho_max > 0 and not math.isnan(rho_max)):
            raise ValueError(f"rho_max must be a positive number or inf, got {rho_max!r}")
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
        model.rho_max_ = float(rho_max)
        return model

    def state_arrays(self) -> FloatArray:
        """Everything a fitted model needs, as one ``(36,)`` array: params, pan sign, tilt sign, r2_max, rho_max."""
        self._check_fitted()
        return np.concatenate([self.params_, [self.pan_sign_, self.tilt_sign_], self.r2_max_, [self.rho_max_]])

    @classmethod
    def from_state_array(cls, state: npt.ArrayLike) -> HeadGeometry:
        """Inverse of :meth:`state_arrays`; a ``(35,)`` state (no ``rho_max``) bounds no inverse depth."""
        s = np.asarray(state, dtype=np.float64)
        if s.shape not in ((_N + 4,), (_N + 5,)):
            raise ValueError(f"a head-geometry state must have shape ({_N + 5},) or ({_N + 4},), got {s.shape}")
        rho_max = float(s[_N + 4]) if s.shape[0] == _N + 5 else math.inf
        return cls.from_params(s[:_N], float(s[_N]), float(s[_N + 1]), s[_N + 2 : _N + 4], rho_max)

    @property
    def command_signs(self) -> tuple[float, float]:
        """``(pan, tilt)``: ``+1`` where a positive command turns the cameras as ``docs/CONVENTIONS.md`` says (pan left:
        features move right; tilt up: features move down), ``-1`` where the fitted head turns them the other way."""
        self._check_fitted()
        return -self.pan_sign_, self.tilt_sign_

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

    def _packed(self, p: FloatArray) -> FloatArray:
        """The parameters ``p`` in the compiled kernel's layout (:mod:`saccade_model.geometry_kernel`, ``(61,)``), the
        feature slots zero: the axis signs, the tilt axis, the mount, the tilt axis offset, the right camera's
        orientation ``R_s`` and position ``t_s`` (unit length) in the left camera frame, the cameras, ``r2_max_``."""
        g = np.zeros(kernel.N_GEOMETRY)
        g[kernel.G_SIGNS : kernel.G_SIGNS + 2] = self.pan_sign_, self.tilt_sign_
        angle = p[_INDEX["tilt_axis_angle"]]
        g[kernel.G_AXIS : kernel.G_AXIS + 2] = math.cos(angle), math.sin(angle)
        g[kernel.G_MOUNT_R : kernel.G_MOUNT_R + 9] = _rotvec(p[_MOUNT_ROTATION]).ravel()
        g[kernel.G_MOUNT_T : kernel.G_MOUNT_T + 3] = p[_MOUNT_POSITION]
        g[kernel.G_OFFSET + 2] = p[_INDEX["tilt_axis_offset"]]
        g[kernel.G_RS : kernel.G_RS + 9] = _rotvec(p[_STEREO_ROTATION]).ravel()
        az, el = p[_INDEX["baseline_azimuth"]], p[_INDEX["baseline_elevation"]]
        g[kernel.G_TS : kernel.G_TS + 3] = math.cos(el) * math.cos(az), math.sin(el), math.cos(el) * math.sin(az)
        g[kernel.G_CAMS : kernel.G_CAMS + 18] = p[_CAMERAS]
        g[kernel.G_R2 : kernel.G_R2 + 2] = self.r2_max_
        g[kernel.G_RHO_MAX] = getattr(self, "rho_max_", math.inf)
        return g

    def _predict(self, p: FloatArray, inputs: FloatArray, parallax: bool = True) -> FloatArray:
        return _Evaluator(self, inputs).predict(p, parallax)

    def feature_arrays(self, state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike) -> FloatArray:
        """What the compiled one-feature path (:mod:`saccade_model.fast_predict`) needs, packed in ``(61,)``:
        the parameters and every quantity of :meth:`predict` that depends only on the start state and the
        feature's pixels (its rays, depth and start pose folded together, :func:`geometry_kernel.fold_start`)."""
        self._check_fitted()
        g = self._packed(self.params_)
        pixels = np.asarray([p_left, p_right], dtype=np.float64).reshape(2, 1, 2)
        rays = np.empty((2, 1, 2))
        for cam in range(2):
            kernel.rays_into(g, cam, pixels[cam], rays[cam])
        s0 = np.asarray(state, dtype=np.float64).reshape(2)
        kernel.fold_start(g, s0[0], s0[1], rays[0, 0, 0], rays[0, 0, 1], rays[1, 0, 0], rays[1, 0, 1], True)
        return g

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
            gains.append(float(np.median(motion[use, axis] / radians(shift[use, axis]))))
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

    def fit(  # one function: the stages share the vectors, the trimmed inliers and the counts; each fit is _fit_free
        self, inputs: npt.ArrayLike, outputs: npt.ArrayLike, *, start: HeadGeometry | None = None
    ) -> HeadGeometry:
        """Fit the parameters to motion vectors ``inputs (N, 8)`` -> ``outputs (N, 4)`` (see the module docstring).

        Stages (``_STAGES``): (1) rotations and focal lengths, every feature at infinity, an ideal
        lens; (2) with the radial ``k1``; (3) with the whole lens; (4) every parameter, depths
        triangulated. Each starts where the last ended, so none starts far from its basin (from a live
        exploration's first, small saccades a one-step fit can end in another basin: held-out RMS 6.8 px
        against 0.21 px staged, tests/model/test_head_geometry.py). Each stage is a Levenberg-Marquardt fit repeated after trimming the
        vectors whose error exceeds ``outlier_factor`` robust standard deviations (false matches,
        features on moving or occluding edges), so they do not pull the fit.

        ``start``, a fitted geometry of the same head (e.g. fitted on part of these vectors), is the
        start instead: its parameters and axis signs, and only the last stage runs.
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
        if start is None:
            p, stages = self._initial(a, u), _STAGES
        else:
            if not hasattr(start, "params_"):
                raise ValueError("start must be a fitted HeadGeometry")
            p, stages = np.array(start.params_, dtype=np.float64), _STAGES[-1:]
            self.pan_sign_, self.tilt_sign_ = start.pan_sign_, start.tilt_sign_
        # the distortion polynomial is trusted out to the largest radius the data reach, with a margin
        focal = p[_INDEX["left_fx"]]
        r2 = (
            np.array([np.max(np.sum(np.vstack([a[:, 4:6], u[:, 0:2]]) ** 2, axis=1)), np.max(np.sum(np.vstack([a[:, 6:8], u[:, 2:4]]) ** 2, axis=1))])
            / focal**2
        )
        self.r2_max_ = 1.5 * r2
        self.rho_max_ = math.inf  # set from the fitted model's depths at the end
        counts = {"nit": 0, "nfev": 0}
        messages: list[str] = []
        inliers = np.ones(a.shape[0], dtype=bool)
        success = False
        for stage, (free_index, parallax) in enumerate(stages, start=len(_STAGES) - len(stages)):
            mask = np.zeros(_N, dtype=bool)
            mask[free_index] = True
            for round_ in range(self.trim_rounds + 1):
                # The very first fit sees every vector, wrong ones included: a Cauchy loss (scale: a hundredth of the
                # focal length) keeps them from pulling it into another basin; the later ones, on trimmed vectors,
                # use Levenberg-Marquardt (MINPACK), which on these small dense problems needs a fraction of the
                # trust-region method's evaluations (narrow lens: 6 s instead of 28 s, the same fit).
                robust = stage == 0 and round_ == 0
                p, success = self._fit_free(p, a[inliers], u[inliers], mask, parallax, robust, 0.01 * focal, counts, messages)
                error = np.abs(_Evaluator(self, a).predict(p, parallax) - u).max(axis=1)
                scale = 1.4826 * float(np.median(error[inliers]))
                keep = error <= max(self.outlier_factor * scale, self.min_outlier_px)
                if np.array_equal(keep, inliers) or keep.sum() < 50:
                    break
                inliers = keep
            if stage == 0:
                self._check_first_stage(float(np.median(error[inliers])), p[_INDEX["left_fx"]])
        self._check_result(p, focal, inliers)
        self.params_ = p
        # no stereo match spans more than the image: a disparity of its whole width (as the data show it) bounds rho
        width = float(np.ptp(np.concatenate([a[:, 4], a[:, 6], u[:, 0], u[:, 2]])))
        self.rho_max_ = width / focal if width > 0 else math.inf
        error = _Evaluator(self, a).predict(p) - u
        good = error[inliers]
        self.fit_result_ = GeometryFitResult(
            x=p.copy(),
            fun=float(0.5 * np.sum(good**2)),
            nit=counts["nit"],
            nfev=counts["nfev"],
            success=success,
            message=messages[-1],
            rms_px=float(np.sqrt(np.mean(good**2))),
            median_px=float(np.median(np.abs(good))),
            n_samples=int(a.shape[0]),
            n_inliers=int(inliers.sum()),
        )
        return self

    def _fit_free(
        self,
        p: FloatArray,
        a: FloatArray,
        u: FloatArray,
        mask: npt.NDArray[np.bool_],
        parallax: bool,
        robust: bool,
        f_scale: float,
        counts: dict[str, int],
        messages: list[str],
    ) -> tuple[FloatArray, bool]:
        """One least-squares fit of the parameters ``mask`` frees, the rest as in ``p``; returns the new parameters
        and scipy's success flag (``counts`` and ``messages`` collect what the fit result reports)."""
        from scipy.optimize import least_squares  # noqa: PLC0415

        evaluator = _Evaluator(self, a)
        target = u.ravel()

        def residuals(free: FloatArray) -> FloatArray:
            q = p.copy()
            q[mask] = free
            return evaluator.predict(q, parallax).ravel() - target

        budget = self.max_nfev * (int(mask.sum()) + 1)
        if robust:
            result = least_squares(residuals, p[mask], x_scale="jac", max_nfev=budget, method="trf", loss="cauchy", f_scale=f_scale)
        else:
            result = least_squares(residuals, p[mask], x_scale="jac", max_nfev=budget, method="lm")
        out = p.copy()
        out[mask] = result.x
        counts["nit"] += 1
        counts["nfev"] += int(result.nfev)
        messages.append(str(result.message))
        return out, bool(result.success)

    def _check_first_stage(self, median_px: float, focal: float) -> None:
        """``ValueError`` when the first stage left a median error beyond ``max_first_stage_error`` focal lengths."""
        if not median_px <= self.max_first_stage_error * abs(focal):
            raise ValueError(
                f"no head geometry explains the motion vectors: the first stage's fit leaves a median error of {median_px:.1f} px, "
                f"{median_px / abs(focal):.0%} of its focal length {abs(focal):.1f} px (a head leaves a few percent; max_first_stage_error "
                f"{self.max_first_stage_error:g})"
            )

    def _check_result(self, p: FloatArray, focal: float, inliers: npt.NDArray[np.bool_]) -> None:
        """Refuse a fit that cannot describe a head (``ValueError`` saying why): non-finite parameters, a focal length
        beyond half or twice the one the motion per degree shows, or fewer than half the vectors explained."""
        if not np.all(np.isfinite(p)):
            raise ValueError("the head geometry fit diverged: non-finite parameters")
        for side in ("left", "right"):
            for name in ("fx", "fy"):
                value = p[_INDEX[f"{side}_{name}"]]
                if not 0.5 * focal <= value <= 2.0 * focal:
                    raise ValueError(f"the head geometry fit diverged: {side}_{name} {value:.1f} px, the motion per degree shows {focal:.1f} px")
        if inliers.mean() < 0.5:
            raise ValueError(f"the head geometry explains only {inliers.mean():.0%} of the motion vectors: no head fits them")

    def __repr__(self) -> str:
        fitted = f", focal_px={self.focal_px:.1f}" if hasattr(self, "params_") else ""
        return f"HeadGeometry(max_samples={self.max_samples}, outlier_factor={self.outlier_factor}{fitted})"
