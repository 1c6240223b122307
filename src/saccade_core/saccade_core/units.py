"""The one place angles change units: degrees <-> radians, and a camera's focal length <-> pixels per degree.

The core works in degrees (states) and pixels (images), the ROS boundary in radians (REP 103); a
centring error in pixels becomes degrees of gaze at the image centre through the focal length
(``1 / f`` rad per px, the paper's "5.5 pixels ... about 0.60 degrees"). Every package converts through
these functions (the compiled geometry kernel, which numba cannot call into plain Python from, writes
the same factor inline). Scalars give floats, arrays arrays. Pure: numpy only.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np
import numpy.typing as npt

__all__ = ["DEG_PER_RAD", "RAD_PER_DEG", "degrees", "degrees_per_pixel", "focal_from_pixels_per_degree", "pixels_per_degree", "radians"]

FloatArray = npt.NDArray[np.float64]
RAD_PER_DEG = math.pi / 180.0
DEG_PER_RAD = 180.0 / math.pi


@overload
def radians(value: float) -> float: ...
@overload
def radians(value: FloatArray) -> FloatArray: ...
def radians(value: float | FloatArray) -> float | FloatArray:
    """Degrees to radians."""
    if isinstance(value, np.ndarray):
        return np.asarray(value, dtype=np.float64) * RAD_PER_DEG
    return float(value) * RAD_PER_DEG


@overload
def degrees(value: float) -> float: ...
@overload
def degrees(value: FloatArray) -> FloatArray: ...
def degrees(value: float | FloatArray) -> float | FloatArray:
    """Radians to degrees."""
    if isinstance(value, np.ndarray):
        return np.asarray(value, dtype=np.float64) * DEG_PER_RAD
    return float(value) * DEG_PER_RAD


def pixels_per_degree(focal_px: float) -> float:
    """Image motion per degree of gaze at the image centre of a camera of focal length ``focal_px`` [px/deg]."""
    return float(focal_px) * RAD_PER_DEG


def focal_from_pixels_per_degree(px_per_deg: float) -> float:
    """The focal length [px] whose image moves ``px_per_deg`` pixels per degree of gaze at its centre."""
    return float(px_per_deg) * DEG_PER_RAD


def degrees_per_pixel(focal_px: float) -> float:
    """Degrees of gaze per pixel at the image centre: ``1 / f`` rad per px."""
    return DEG_PER_RAD / float(focal_px)
