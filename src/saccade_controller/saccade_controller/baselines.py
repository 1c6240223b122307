"""No-learning geometric saccade baseline (the paper's ref. [7]): an ideal pinhole head.

Assumptions: one pinhole camera with the nominal focal length ``f`` (px) looking along the mean of
the two feature pixels, principal point at the image centre, no distortion, and rotation purely
about the optical centre (pan about the base's vertical axis, then tilt about the panned
horizontal axis; the convention of ``docs/CONVENTIONS.md``: positive pan turns left so features
move right, positive tilt turns up so features move down).

The feature's viewing ray in the camera is ``d = (x̄, ȳ, f)`` (x right, y down, z forward) with
``(x̄, ȳ)`` the mean of the left and right centred pixels. Undoing the current tilt ``θ`` gives the
ray in the panned frame, ``r = R_x(θ) d = (x̄, ȳ cos θ - f sin θ, ȳ sin θ + f cos θ)``, and the state
that puts the optical axis on the ray is exactly

    pan'  = pan - atan2(r_x, r_z),
    tilt' = atan2(-r_y, hypot(r_x, r_z)).

At tilt 0 this is ``Δpan = -atan(x̄ / f)``, ``Δtilt = -atan(ȳ / sqrt(f² + x̄²))`` (degrees). The
target is clipped to the head limits.

A head whose axes turn the other way (a driver that inverts the pan, a unit mounted upside down) is
the same pinhole head with its commands negated: :class:`GeometricBaseline` takes ``axis_signs``,
``+1`` for an axis that follows the convention and ``-1`` for one that is reversed (the controller
takes them from the learned head geometry, :attr:`saccade_model.head_geometry.HeadGeometry.command_signs`).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from saccade_controller.planning import PolicyPlanner
from saccade_core.head import HeadLimits
from saccade_core.units import degrees, pixels_per_degree, radians
from saccade_core.validation import centred_pixel, finite_state, positive_number

FloatArray = npt.NDArray[np.float64]

__all__ = ["GeometricBaseline", "pinhole_target", "pinhole_transfer"]


def pinhole_target(state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike, focal_length_px: float) -> tuple[float, float]:
    """Unclipped ``(pan, tilt)`` degrees that centre the feature under the ideal pinhole head.

    ``state`` is the current ``(pan, tilt)`` degrees; ``p_left``, ``p_right`` centred px.
    """
    pan, tilt = finite_state("state", state).tolist()
    xl, yl = centred_pixel("p_left", p_left).tolist()
    xr, yr = centred_pixel("p_right", p_right).tolist()
    f = positive_number("focal_length_px", focal_length_px, unit="px")
    x, y = 0.5 * (xl + xr), 0.5 * (yl + yr)
    t = radians(tilt)
    rx, ry, rz = x, y * math.cos(t) - f * math.sin(t), y * math.sin(t) + f * math.cos(t)
    return pan - degrees(math.atan2(rx, rz)), degrees(math.atan2(-ry, math.hypot(rx, rz)))


def _rot_x(angle: FloatArray) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    out[..., 0, 0] = 1.0
    out[..., 1, 1], out[..., 1, 2], out[..., 2, 1], out[..., 2, 2] = c, -s, s, c
    return out


def _rot_y(angle: FloatArray) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    out[..., 1, 1] = 1.0
    out[..., 0, 0], out[..., 0, 2], out[..., 2, 0], out[..., 2, 2] = c, s, -s, c
    return out


def pinhole_transfer(state: npt.ArrayLike, pixels: npt.ArrayLike, states: npt.ArrayLike, focal_length_px: float) -> FloatArray:
    """Where the ideal pinhole head of this module sees ``pixels (n, 2)`` (centred px, seen at ``state``) after
    moving to each of ``states (M, 2)`` degrees: ``(M, n, 2)`` centred px (the rotation homography).

    The ray ``d = (x, y, f)`` is ``R_y(-pan) R_x(tilt) d`` in the base frame (the convention of
    :func:`pinhole_target`); at the new state it is ``R_x(-tilt') R_y(pan')`` of that.
    """
    s0 = radians(np.asarray(state, dtype=np.float64).reshape(2))
    p = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    s1 = radians(np.asarray(states, dtype=np.float64).reshape(-1, 2))
    f = float(focal_length_px)
    d = np.column_stack([p, np.full(p.shape[0], f)])
    base = d @ (_rot_y(np.array(-s0[0])) @ _rot_x(np.array(s0[1]))).T  # (n, 3)
    to_camera = _rot_x(-s1[:, 1]) @ _rot_y(s1[:, 0])  # (M, 3, 3)
    cam = np.einsum("mij,nj->mni", to_camera, base)
    z = np.where(cam[..., 2] > 1e-9, cam[..., 2], np.nan)
    return np.asarray(f * cam[..., 0:2] / z[..., None], dtype=np.float64)


class GeometricBaseline:
    """Centring saccades from the ideal pinhole head of :func:`pinhole_target`, clipped to ``limits``.

    Parameters
    ----------
    focal_length_px
        Nominal focal length, px (the lens's data sheet value over the pixel pitch, or the model's learned px per degree).
    limits
        Reachable states; targets are clipped into them.
    axis_signs
        ``(pan, tilt)``: ``+1`` where a positive command turns the cameras as ``docs/CONVENTIONS.md`` says
        (pan left, tilt up), ``-1`` where it turns them the other way [``(1, 1)``].
    """

    def __init__(self, focal_length_px: float, limits: HeadLimits, axis_signs: tuple[float, float] = (1.0, 1.0)) -> None:
        if not isinstance(limits, HeadLimits):
            raise TypeError(f"limits must be a HeadLimits, got {type(limits).__name__}")
        pinhole_target((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), focal_length_px)  # validates the focal length
        if len(axis_signs) != 2 or any(v not in (-1.0, 1.0) for v in axis_signs):
            raise ValueError(f"axis_signs must be (pan, tilt) of +1 or -1, got {axis_signs!r}")
        self.focal_length_px = float(focal_length_px)
        self.limits = limits
        self.axis_signs = (float(axis_signs[0]), float(axis_signs[1]))
        self._signs = np.asarray(self.axis_signs)

    def target(self, state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike) -> tuple[float, float]:
        """Target ``(pan, tilt)`` degrees for a feature at centred ``p_left``, ``p_right`` px seen at ``state``."""
        conventional = self._signs * np.asarray(state, dtype=np.float64).reshape(2)  # a sign is its own inverse
        pan, tilt = self._signs * np.asarray(pinhole_target(conventional, p_left, p_right, self.focal_length_px))
        return self.limits.clip(float(pan), float(tilt))

    def expect(self, state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike, states: npt.ArrayLike) -> FloatArray:
        """Where the pinhole head expects the feature after moving to ``states (M, 2)``: ``(M, 4) = (p_l, p_r)`` px."""
        pixels = np.vstack([np.asarray(p_left, dtype=np.float64).reshape(1, 2), np.asarray(p_right, dtype=np.float64).reshape(1, 2)])
        start = self._signs * np.asarray(state, dtype=np.float64).reshape(2)
        moved = pinhole_transfer(start, pixels, self._signs * np.asarray(states, dtype=np.float64).reshape(-1, 2), self.focal_length_px)
        return moved.reshape(moved.shape[0], 4)

    @property
    def pixels_per_degree(self) -> float:
        """The image motion per degree the pinhole head assumes at the centre, px/deg."""
        return pixels_per_degree(self.focal_length_px)

    def planner(self) -> PolicyPlanner:
        """This baseline as a planner for :func:`saccade_controller.centring.centre_feature` (corrections included)."""
        return PolicyPlanner(self.target, self.expect, self.pixels_per_degree)

    def __repr__(self) -> str:
        return f"GeometricBaseline(focal_length_px={self.focal_length_px:g}, limits={self.limits!r}, axis_signs={self.axis_signs})"
