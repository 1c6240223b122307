"""The checks every public boundary makes, with messages that quote the offending value or shape.

``finite_number`` for one number, ``finite_array`` for an array of a given trailing shape (the
message counts the NaN and inf entries rather than printing a large array). Pure: numpy only.
"""

from __future__ import annotations

import math
from typing import SupportsFloat

import numpy as np
import numpy.typing as npt

__all__ = ["finite_array", "finite_number", "finite_state", "integer", "number_in_range", "one_of"]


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


def integer(name: str, value: object, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` as an int within ``[minimum, maximum]`` (either bound optional); a float with an integral value is
    taken, a bool, a fraction or a string is not (``TypeError`` / ``ValueError`` naming it and the value)."""
    if isinstance(value, (bool, str, bytes)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if isinstance(value, (float, np.floating)) and not (math.isfinite(value) and float(value).is_integer()):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    number = int(value)
    if (minimum is not None and number < minimum) or (maximum is not None and number > maximum):
        low = "-inf" if minimum is None else str(minimum)
        high = "inf" if maximum is None else str(maximum)
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return number


def number_in_range(
    name: str, value: SupportsFloat, low: float = -math.inf, high: float = math.inf, *, low_open: bool = False, high_open: bool = False
) -> float:
    """``value`` as a finite float within ``low .. high`` (bounds closed unless ``low_open`` / ``high_open``); the
    error names the value and the interval."""
    number = finite_number(name, value)
    if number < low or number > high or (low_open and number == low) or (high_open and number == high):
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return number


def one_of(name: str, value: object, allowed: tuple[object, ...]) -> object:
    """``value`` if it is one of ``allowed``; else ``ValueError`` naming it and the allowed values."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(repr(a) for a in allowed)}; got {value!r}")
    return value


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
