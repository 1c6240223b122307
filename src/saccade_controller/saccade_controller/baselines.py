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
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from saccade_learner.head import HeadLimits

__all__ = ["GeometricBaseline", "pinhole_target"]


def _pixel(name: str, value: npt.ArrayLike) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite centred pixel (x, y) in px, got {value!r}") from exc
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite centred pixel (x, y) in px, got {value!r}")
    return float(arr[0]), float(arr[1])


def pinhole_target(
    state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike, focal_length_px: float
) -> tuple[float, float]:
    """Unclipped ``(pan, tilt)`` degrees that centre the feature under the ideal pinhole head.

    ``state`` is the current ``(pan, tilt)`` degrees; ``p_left``, ``p_right`` centred px.
    """
    pan, tilt = _pixel("state", state)
    xl, yl = _pixel("p_left", p_left)
    xr, yr = _pixel("p_right", p_right)
    if isinstance(focal_length_px, bool) or not isinstance(focal_length_px, (int, float, np.number)):
        raise ValueError(f"focal_length_px must be a positive number of pixels, got {focal_length_px!r}")
    f = float(focal_length_px)
    if not (math.isfinite(f) and f > 0.0):
        raise ValueError(f"focal_length_px must be a positive number of pixels, got {focal_length_px!r}")
    x, y = 0.5 * (xl + xr), 0.5 * (yl + yr)
    t = math.radians(tilt)
    rx, ry, rz = x, y * math.cos(t) - f * math.sin(t), y * math.sin(t) + f * math.cos(t)
    return pan - math.degrees(math.atan2(rx, rz)), math.degrees(math.atan2(-ry, math.hypot(rx, rz)))


class GeometricBaseline:
    """Centring saccades from the ideal pinhole head of :func:`pinhole_target`, clipped to ``limits``.

    Parameters
    ----------
    focal_length_px
        Nominal focal length, px (e.g. 460 for the simulated 640x480 rig, 320 for the paper's).
    limits
        Reachable states; targets are clipped into them.
    """

    def __init__(self, focal_length_px: float, limits: HeadLimits) -> None:
        if not isinstance(limits, HeadLimits):
            raise TypeError(f"limits must be a HeadLimits, got {type(limits).__name__}")
        pinhole_target((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), focal_length_px)  # validates the focal length
        self.focal_length_px = float(focal_length_px)
        self.limits = limits

    def target(self, state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike) -> tuple[float, float]:
        """Target ``(pan, tilt)`` degrees for a feature at centred ``p_left``, ``p_right`` px seen at ``state``."""
        pan, tilt = pinhole_target(state, p_left, p_right, self.focal_length_px)
        return self.limits.clip(pan, tilt)

    def __repr__(self) -> str:
        return f"GeometricBaseline(focal_length_px={self.focal_length_px:g}, limits={self.limits!r})"
