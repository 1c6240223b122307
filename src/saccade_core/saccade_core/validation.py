"""The checks every public boundary makes, with messages that quote the offending value or shape.

``finite_number`` for one number, ``finite_array`` for an array of a given trailing shape (the
message counts the NaN and inf entries rather than printing a large array). Pure: numpy only.
"""

from __future__ import annotations

import math
from typing import SupportsFloat

import numpy as np
import numpy.typing as npt

__all__ = ["finite_array", "finite_number", "finite_state"]


def finite_number(name: str, value: SupportsFloat) -> float:
    """``value`` as a finite float; ``TypeError`` for a bool, a string or a non-number, ``ValueError`` for NaN or inf
    (both name it)."""
    if isinstance(value, (bool, str, bytes)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError) as error:
        raise TypeError(f"{name} must be a number, got {value!r}") from error
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return number


def finite_array(name: str, value: npt.ArrayLike, columns: int | None = None, *, what: str = "") -> npt.NDArray[np.float64]:
    """``value`` as a float64 array, all finite; with ``columns``, of shape ``(n, columns)`` (an empty input gives ``(0, columns)``).

    ``what`` describes the columns in the shape error, e.g. ``"(pan, tilt in degrees)"``.
    """
    array = np.asarray(value, dtype=np.float64)
    if columns is not None:
        if array.size == 0:
            array = array.reshape(0, columns)
        if array.ndim != 2 or array.shape[1] != columns:
            raise ValueError(f"{name} must have shape (n, {columns}){' ' + what if what else ''}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite; {int(np.sum(~np.isfinite(array)))} entries of {array.shape} are NaN or inf")
    return array


def finite_state(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``value`` as a finite ``(pan, tilt)`` pair in degrees, shape ``(2,)`` (the message quotes the value)."""
    state = np.array(value, dtype=np.float64).reshape(-1)
    if state.shape != (2,) or not np.all(np.isfinite(state)):
        raise ValueError(f"{name} must be a finite (pan, tilt) pair in degrees, got {np.asarray(value)!r}")
    return state
