"""The head geometry's arithmetic, compiled (``numba``): one motion vector at a time, in scalar arithmetic.

:class:`saccade_model.head_geometry.HeadGeometry` fits and predicts with these functions; the
centring search's compiled forward model (:mod:`saccade_model.fast_predict`) calls
:func:`geometry_add` for each candidate state. Every function reads the head's parameters from one
packed ``(61,)`` array (:data:`N_GEOMETRY`; offsets ``G_*``, written by
``HeadGeometry.packed``): the axis signs, the tilt axis, the mount rotation and position, the tilt
axis offset, the stereo rotation and baseline, both cameras' intrinsics, the squared radius up
to which each lens polynomial is trusted and the largest inverse depth the data showed. Four slots hold one feature: its rays and depth folded
with its start pose (``G_QA``, ``G_QB``, ``G_RHO``, ``G_RHO_R``, see :func:`fold_start`).

Conventions: rotations are row-major ``3 x 3``; states in degrees; pixels centred; rays
``(x, y, 1)`` in the camera frame. A per-row loop costs a few hundred floating-point operations and
no allocation, where the vectorised numpy form of the same formulas paid each array operation's
overhead some two hundred times per evaluation: the geometry fit evaluates the model for every
column of its numerical Jacobian.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

__all__ = [
    "G_AXIS",
    "G_CAMS",
    "G_MOUNT_R",
    "G_MOUNT_T",
    "G_OFFSET",
    "G_QA",
    "G_QB",
    "G_R2",
    "G_RHO",
    "G_RHO_MAX",
    "G_RHO_R",
    "G_RS",
    "G_SIGNS",
    "G_TS",
    "MIN_DEPTH",
    "N_GEOMETRY",
    "fold_start",
    "geometry_add",
    "inverse_depths",
    "predict_rows",
    "project",
    "radial",
    "rays_into",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

MIN_DEPTH = 1e-3  # a ray component along the optical axis below this is clamped (behind the camera)
G_SIGNS, G_AXIS, G_MOUNT_R, G_MOUNT_T, G_OFFSET = 0, 2, 5, 14, 17
G_QA, G_QB, G_RHO, G_RHO_R, G_RS, G_TS, G_CAMS, G_R2, G_RHO_MAX = 20, 23, 26, 27, 28, 37, 40, 58, 60
N_GEOMETRY = 61
_NEWTON_STEPS = 8  # at most
_RAY_REACH = 16.0  # beyond 4 times the radius the lens is trusted to (squared: 16) rays are drawn in, see _reach
_NEWTON_TOLERANCE = 1e-13  # normalised image coordinates: far below a micro-pixel


@njit(cache=True)
def radial_and_slope(r2: float, k1: float, k2: float, k3: float, m: float) -> tuple[float, float]:  # pragma: no cover
    """The radial factor ``1 + k1 r² + k2 r⁴ + k3 r⁶`` and its derivative in ``r²``, within the data.

    Beyond ``m`` (the squared radius the data reach, with a margin) the distorted radius
    ``r_d = r * factor`` continues along its tangent at the edge (with a positive slope), so far
    outside the view the model stays monotonic and never folds a point back into the image: a lens
    polynomial fitted to the image says nothing about rays far outside it, and a folded one makes
    spurious minima for the search.
    """
    if r2 <= m:
        return 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3)), k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)
    rm = math.sqrt(m)
    fm = 1.0 + m * (k1 + m * (k2 + m * k3))
    edge = fm + 2.0 * m * (k1 + m * (2.0 * k2 + 3.0 * k3 * m))  # d r_d / d r at the edge
    edge = max(edge, 0.1 * max(fm, 1e-3))
    r = math.sqrt(r2)
    rd = rm * fm + edge * (r - rm)
    return rd / r, (r * edge - rd) / (2.0 * r**3)


@njit(cache=True)
def radial(r2: float, k1: float, k2: float, k3: float, m: float) -> float:  # pragma: no cover - compiled
    """:func:`radial_and_slope`, the factor only."""
    return radial_and_slope(r2, k1, k2, k3, m)[0]


@njit(cache=True)
def _reach(x: float, y: float, m: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """``(x, y)`` drawn in along its direction beyond ``R`` = 4 times the trusted radius ``sqrt(m)``: a radius ``r``
    becomes ``R (1 + log(r / R))``, still increasing (the search keeps a slope) but far outside the view (or
    behind the camera) only logarithmically further, so every prediction, fit and search stays finite instead
    of thousands of image widths away."""
    r2 = x * x + y * y
    reach2 = _RAY_REACH * m
    if r2 <= reach2:
        return x, y
    r, reach = math.sqrt(r2), math.sqrt(reach2)
    shrink = reach * (1.0 + math.log(r / reach)) / r
    return x * shrink, y * shrink


@njit(cache=True)
def project(g: FloatArray, cam: int, v0: float, v1: float, v2: float) -> tuple[float, float]:  # pragma: no cover
    """Centred pixel of the camera-frame ray ``v`` in camera ``cam`` (0 left, 1 right): OpenCV's lens model (rays far
    outside the view held at a bounded distance, :func:`_reach`)."""
    c = G_CAMS + 9 * cam
    z = max(v2, MIN_DEPTH)
    x, y = _reach(v0 / z, v1 / z, g[G_R2 + cam])
    r2 = x * x + y * y
    factor = radial(r2, g[c + 4], g[c + 5], g[c + 6], g[G_R2 + cam])
    p1, p2 = g[c + 7], g[c + 8]
    xd = x * factor + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * factor + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return g[c] * xd + g[c + 2], g[c + 1] * yd + g[c + 3]


@njit(cache=True)
def rays_into(g: FloatArray, cam: int, pixels: FloatArray, out: FloatArray) -> None:  # pragma: no cover - compiled
    """Centred ``pixels (n, 2)`` of camera ``cam`` to undistorted rays ``(x, y)`` in ``out (n, 2)``: Newton's method on
    :func:`project`'s lens, from the distorted point, until a step is below ``1e-13`` (at most 8 steps)."""
    c = G_CAMS + 9 * cam
    fx, fy, cx, cy = g[c], g[c + 1], g[c + 2], g[c + 3]
    k1, k2, k3, p1, p2, m = g[c + 4], g[c + 5], g[c + 6], g[c + 7], g[c + 8], g[G_R2 + cam]
    for i in range(pixels.shape[0]):
        tx = (pixels[i, 0] - cx) / fx
        ty = (pixels[i, 1] - cy) / fy
        x, y = tx, ty
        for _ in range(_NEWTON_STEPS):
            r2 = x * x + y * y
            factor, slope = radial_and_slope(r2, k1, k2, k3, m)
            xy = x * y
            ex = x * factor + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x * x) - tx
            ey = y * factor + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * xy - ty
            j00 = factor + 2.0 * slope * x * x + 2.0 * p1 * y + 6.0 * p2 * x
            j01 = 2.0 * slope * xy + 2.0 * p1 * x + 2.0 * p2 * y
            j11 = factor + 2.0 * slope * y * y + 6.0 * p1 * y + 2.0 * p2 * x
            det = j00 * j11 - j01 * j01
            if not abs(det) > 1e-9:
                det = 1e-9
            dx = (j11 * ex - j01 * ey) / det
            dy = (j00 * ey - j01 * ex) / det
            x -= dx
            y -= dy
            if abs(dx) < _NEWTON_TOLERANCE and abs(dy) < _NEWTON_TOLERANCE:
                break  # converged (quadratically: a few steps for a real lens)
        out[i, 0], out[i, 1] = _reach(x, y, m)


@njit(cache=True)
def _tilt(g: FloatArray, ct: float, st: float, w0: float, w1: float, w2: float) -> tuple[float, float, float]:  # pragma: no cover
    """``T w``: the rotation about the tilt axis by the angle of cosine ``ct``, sine ``st`` (Rodrigues)."""
    ax, ay, az = g[G_AXIS], g[G_AXIS + 1], g[G_AXIS + 2]
    dot = ax * w0 + ay * w1 + az * w2
    c0 = ay * w2 - az * w1
    c1 = az * w0 - ax * w2
    c2 = ax * w1 - ay * w0
    return (w0 * ct + c0 * st + ax * dot * (1.0 - ct), w1 * ct + c1 * st + ay * dot * (1.0 - ct), w2 * ct + c2 * st + az * dot * (1.0 - ct))


@njit(cache=True)
def fold_start(
    g: FloatArray, pan_deg: float, tilt_deg: float, l0: float, l1: float, r0: float, r1: float, parallax: bool
) -> None:  # pragma: no cover - compiled
    """Writes one feature's slots of ``g``: its left ray ``(l0, l1, 1)`` and right ray ``(r0, r1, 1)`` at the state
    ``(pan_deg, tilt_deg)``, triangulated (inverse depths ``rho`` along the left ray, ``rho_r`` along the right; zero
    without ``parallax``: every feature at infinity) and carried into the base frame with the start pose:
    ``qa = R0 d_l + rho t0`` and ``qb = R0 x0 + rho_r t0``, ``x0 = R_s d_r + rho_r t_s`` the right ray in the left
    camera's frame, ``R0 = P T M`` and ``t0 = P o + P T m`` the left camera's pose.

    The depths: the right camera sees ``R_s^T (d_l - rho t_s)`` along ``d_r``; linear least squares of that
    constraint in its cross-product form (exact for consistent rays, nearly the image error otherwise),
    kept within ``[0, g[G_RHO_MAX]]``: no point lies beyond infinity, and none nearer than a disparity of the
    image's width allows (a pair of rays that barely converge, a false stereo match, would otherwise put a
    point at the lens and send its prediction thousands of pixels away).
    """
    r = G_RS
    # a = R_s^T d_l, b = R_s^T t_s
    a0 = g[r] * l0 + g[r + 3] * l1 + g[r + 6]
    a1 = g[r + 1] * l0 + g[r + 4] * l1 + g[r + 7]
    a2 = g[r + 2] * l0 + g[r + 5] * l1 + g[r + 8]
    t0, t1, t2 = g[G_TS], g[G_TS + 1], g[G_TS + 2]
    rho = rho_r = 0.0
    if parallax:
        b0 = g[r] * t0 + g[r + 3] * t1 + g[r + 6] * t2
        b1 = g[r + 1] * t0 + g[r + 4] * t1 + g[r + 7] * t2
        b2 = g[r + 2] * t0 + g[r + 5] * t1 + g[r + 8] * t2
        ux, uy = a0 - r0 * a2, a1 - r1 * a2
        vx, vy = b0 - r0 * b2, b1 - r1 * b2
        rho = min(max((ux * vx + uy * vy) / max(vx * vx + vy * vy, 1e-12), 0.0), g[G_RHO_MAX])
        rho_r = rho / max(a2 - rho * b2, MIN_DEPTH)
    pan = math.radians(pan_deg) * g[G_SIGNS]
    tilt = math.radians(tilt_deg) * g[G_SIGNS + 1]
    cp, sp = math.cos(pan), math.sin(pan)
    ct, st = math.cos(tilt), math.sin(tilt)
    mr, mt = G_MOUNT_R, G_MOUNT_T
    for side in range(2):
        if side == 0:
            v0, v1, v2, depth, slot = l0, l1, 1.0, rho, G_QA
        else:  # x0 = R_s d_r + rho_r t_s
            v0 = g[r] * r0 + g[r + 1] * r1 + g[r + 2] + rho_r * t0
            v1 = g[r + 3] * r0 + g[r + 4] * r1 + g[r + 5] + rho_r * t1
            v2 = g[r + 6] * r0 + g[r + 7] * r1 + g[r + 8] + rho_r * t2
            depth, slot = rho_r, G_QB
        # M v + depth m
        w0 = g[mr] * v0 + g[mr + 1] * v1 + g[mr + 2] * v2 + depth * g[mt]
        w1 = g[mr + 3] * v0 + g[mr + 4] * v1 + g[mr + 5] * v2 + depth * g[mt + 1]
        w2 = g[mr + 6] * v0 + g[mr + 7] * v1 + g[mr + 8] * v2 + depth * g[mt + 2]
        # T (.) + depth o, then P (.): P the rotation about y by pan
        w0, w1, w2 = _tilt(g, ct, st, w0, w1, w2)
        w0 += depth * g[G_OFFSET]
        w1 += depth * g[G_OFFSET + 1]
        w2 += depth * g[G_OFFSET + 2]
        g[slot] = cp * w0 + sp * w2
        g[slot + 1] = w1
        g[slot + 2] = cp * w2 - sp * w0
    g[G_RHO] = rho
    g[G_RHO_R] = rho_r


@njit(cache=True)
def geometry_add(g: FloatArray, pan_deg: float, tilt_deg: float, out: FloatArray) -> None:  # pragma: no cover
    """Adds the predicted pixels ``(p_l, p_r)`` of the feature folded into ``g`` (:func:`fold_start`) at the state
    ``(pan_deg, tilt_deg)`` to ``out (4,)``.

    The camera at the new state sees ``M^T (T^T P^T q - rho (T^T o + m))`` (``P``, ``T`` the pan and
    tilt rotations, ``M``, ``m`` the camera's mount, ``o`` the tilt axis offset); the right camera
    then ``R_s^T (. - rho_r t_s)``.
    """
    pan = math.radians(pan_deg) * g[G_SIGNS]
    tilt = math.radians(tilt_deg) * g[G_SIGNS + 1]
    cp, sp = math.cos(pan), math.sin(pan)
    ct, st = math.cos(tilt), math.sin(tilt)
    o0, o1, o2 = _tilt(g, ct, -st, g[G_OFFSET], g[G_OFFSET + 1], g[G_OFFSET + 2])  # T^T o
    for side in range(2):
        q = G_QA if side == 0 else G_QB
        rho = g[G_RHO] if side == 0 else g[G_RHO_R]
        # P^T q, then T^T (.) - rho (T^T o + m)
        v0, v1, v2 = _tilt(g, ct, -st, cp * g[q] - sp * g[q + 2], g[q + 1], sp * g[q] + cp * g[q + 2])
        v0 -= rho * (o0 + g[G_MOUNT_T])
        v1 -= rho * (o1 + g[G_MOUNT_T + 1])
        v2 -= rho * (o2 + g[G_MOUNT_T + 2])
        m = G_MOUNT_R  # M^T v: M row-major, so column j of M is (m + j, m + 3 + j, m + 6 + j)
        y0 = g[m] * v0 + g[m + 3] * v1 + g[m + 6] * v2
        y1 = g[m + 1] * v0 + g[m + 4] * v1 + g[m + 7] * v2
        y2 = g[m + 2] * v0 + g[m + 5] * v1 + g[m + 8] * v2
        if side == 1:  # the right camera: x1 = y - rho_r t_s, seen as R_s^T x1
            y0 -= rho * g[G_TS]
            y1 -= rho * g[G_TS + 1]
            y2 -= rho * g[G_TS + 2]
            r = G_RS
            y0, y1, y2 = (
                g[r] * y0 + g[r + 3] * y1 + g[r + 6] * y2,
                g[r + 1] * y0 + g[r + 4] * y1 + g[r + 7] * y2,
                g[r + 2] * y0 + g[r + 5] * y1 + g[r + 8] * y2,
            )
        px, py = project(g, side, y0, y1, y2)
        out[2 * side] += px
        out[2 * side + 1] += py


@njit(cache=True)
def inverse_depths(g: FloatArray, states: FloatArray, rays_left: FloatArray, rays_right: FloatArray, out: FloatArray) -> None:  # pragma: no cover - compiled
    """Each motion vector's triangulated inverse depth ``rho`` (in baselines^-1, within ``[0, g[G_RHO_MAX]]``) into
    ``out (n,)``, from the same inputs as :func:`predict_rows`. ``g`` is used as scratch for each feature's slots."""
    for i in range(states.shape[0]):
        fold_start(g, states[i, 0], states[i, 1], rays_left[i, 0], rays_left[i, 1], rays_right[i, 0], rays_right[i, 1], True)
        out[i] = g[G_RHO]


@njit(cache=True)
def predict_rows(
    g: FloatArray, states: FloatArray, rays_left: FloatArray, rays_right: FloatArray, parallax: bool, out: FloatArray
) -> None:  # pragma: no cover - compiled
    """The head geometry's prediction for each motion vector: ``states (n, 4)`` (``s(t)``, ``s(t+1)`` degrees), the
    feature's rays at ``s(t)`` (``rays_left``, ``rays_right (n, 2)``, :func:`rays_into`) into ``out (n, 4)`` centred
    px ``(p_l(t+1), p_r(t+1))``. ``g`` is used as scratch for each feature's slots."""
    for i in range(states.shape[0]):
        fold_start(g, states[i, 0], states[i, 1], rays_left[i, 0], rays_left[i, 1], rays_right[i, 0], rays_right[i, 1], parallax)
        out[i, 0] = out[i, 1] = out[i, 2] = out[i, 3] = 0.0
        geometry_add(g, states[i, 2], states[i, 3], out[i])
