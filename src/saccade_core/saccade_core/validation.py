"""The checks every public boundary makes, with messages that quote the offending value or shape.

``finite_number`` for one number, ``positive_number`` / ``non_negative_number`` for a bound at zero
(``optional`` lets ``None`` through any check), ``integer`` and ``number_in_range`` for other bounds,
``finite_array`` for an array of a given trailing shape (the message counts the NaN and inf entries
rather than printing a large array), ``interval`` for a ``(min, max)`` pair, ``image_size`` and
``centred_pixel`` for image coordinates. Pure: numpy only.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator
from typing import Concatenate, ParamSpec, SupportsFloat, TypeVar

import numpy as np
import numpy.typing as npt

__all__ = [
    "centred_pixel",
    "finite_array",
    "finite_number",
    "finite_state",
    "image_size",
    "integer",
    "interval",
    "non_negative_number",
    "number_in_range",
    "one_of",
    "optional",
    "positive_number",
    "reraised_as",
]

P = ParamSpec("P")
T = TypeVar("T")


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


def _at_zero(name: str, value: SupportsFloat, unit: str, allow_inf: bool, strict: bool) -> float:
    if allow_inf and not isinstance(value, (bool, str, bytes)):
        try:
            if float(value) == math.inf:
                return math.inf
        except (TypeError, ValueError):
            pass  # finite_number below names the value
    number = finite_number(name, value)
    if number < 0.0 or (strict and number == 0.0):
        raise ValueError(f"{name} must be {'>' if strict else '>='} 0{' ' + unit if unit else ''}, got {value!r}")
    return number


def positive_number(name: str, value: SupportsFloat, *, unit: str = "", allow_inf: bool = False) -> float:
    """``value`` as a finite float ``> 0`` (``inf`` too with ``allow_inf``); the error names it, the value and ``unit``
    (e.g. ``"tolerance must be > 0 deg, got -1"``)."""
    return _at_zero(name, value, unit, allow_inf, strict=True)


def non_negative_number(name: str, value: SupportsFloat, *, unit: str = "", allow_inf: bool = False) -> float:
    """``value`` as a finite float ``>= 0`` (``inf`` too with ``allow_inf``); the error names it, the value and ``unit``."""
    return _at_zero(name, value, unit, allow_inf, strict=False)


def optional(check: Callable[Concatenate[str, T, P], T], name: str, value: T | None, *args: P.args, **kwargs: P.kwargs) -> T | None:
    """``None`` if ``value`` is ``None``, else ``check(name, value, ...)``: e.g. ``optional(positive_number, "timeout", t, unit="s")``."""
    return None if value is None else check(name, value, *args, **kwargs)


def integer(name: str, value: object, minimum: int | None = None, maximum: int | None = None, *, floats: bool = True) -> int:
    """``value`` as an int within ``[minimum, maximum]`` (either bound optional); a float with an integral value is
    taken (unless ``floats`` is false: a file's ``2.0`` for an integer key is a typo), a bool, a fraction or a string is
    not (``TypeError`` / ``ValueError`` naming it and the value)."""
    if isinstance(value, (bool, str, bytes)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if isinstance(value, (float, np.floating)) and not (floats and math.isfinite(value) and float(value).is_integer()):
        raise ValueError(f"{name} must be an integer, got {value!r}")

    number = int(value)
    if (minimum is not None and number < minimum) or (maximum is not None and number > maximum):
        if maximum is None:
            bound = f">= {minimum}"
        elif minimum is None:
            bound = f"<= {maximum}"
        else:
            bound = f"in [{minimum}, {maximum}]"
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}")
    return number


def number_in_range(
    name: str,
    value: SupportsFloat,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
) -> float:
    """``value`` as a finite float within ``low .. high`` (bounds closed unless ``low_open`` / ``high_open``; with
    ``allow_inf``, ``inf`` is taken where ``high`` is ``inf``); the error names the value and the interval."""
    if allow_inf and high == math.inf and not isinstance(value, (bool, str, bytes)) and float(value) == math.inf:
        return math.inf
    number = finite_number(name, value)
    if number < low or number > high or (low_open and number == low) or (high_open and number == high):
        interval = f"{'(' if low_open or low == -math.inf else '['}{low:g}, {high:g}{')' if high_open or high == math.inf else ']'}"

        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return number


def one_of(name: str, value: object, allowed: tuple[object, ...]) -> object:
    """``value`` if it is one of ``allowed``; else ``ValueError`` naming it and the allowed values."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(repr(a) for a in allowed)}; got {value!r}")
    return value


def interval(name: str, value: object, *, unit: str = "") -> tuple[float, float]:
    """``value`` as a finite ``(min, max)`` pair with ``min < max``; the error names it and quotes the value."""
    try:
        low, high = (float(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be (min, max){' ' + unit if unit else ''} with min < max, got {value!r}") from error
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ValueError(f"{name} must be (min, max){' ' + unit if unit else ''} with min < max, got {value!r}")
    return low, high


def image_size(name: str, value: object) -> tuple[int, int]:
    """``value`` as ``(width, height)``, two positive integers; the error names it and quotes the value."""
    sides: tuple[object, ...] = tuple(value) if isinstance(value, (tuple, list, np.ndarray)) else ()
    if len(sides) != 2 or any(isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0 for v in sides):
        raise ValueError(f"{name} must be positive integers (width, height), got {value!r}")
    return int(sides[0]), int(sides[1])  # type: ignore[call-overload]


def _finite_pair(value: object, refusal: str) -> npt.NDArray[np.float64]:
    """``value`` as a finite float64 ``(2,)``; ``ValueError(refusal)`` otherwise."""
    try:
        pair = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as error:
        raise ValueError(refusal) from error
    if pair.shape != (2,) or not np.all(np.isfinite(pair)):
        raise ValueError(refusal)
    return pair


def centred_pixel(name: str, value: npt.ArrayLike, image_size: tuple[int, int] | None = None) -> npt.NDArray[np.float64]:
    """``value`` as a read-only finite centred pixel ``(x, y)`` (``saccade_core.pixels``); with ``image_size``, inside
    that image (the error gives the centred bounds)."""
    pixel = _finite_pair(value, f"{name} must be a finite centred pixel (x, y) in px, got {value!r}")
    if image_size is not None:
        half = 0.5 * (np.asarray(image_size, dtype=np.float64) - 1.0)
        if np.any(np.abs(pixel) > half + 1e-9):
            raise ValueError(
                f"{name} {tuple(pixel.tolist())} px lies outside the {image_size[0]}x{image_size[1]} image "
                f"(centred x in [-{half[0]:g}, {half[0]:g}], y in [-{half[1]:g}, {half[1]:g}])"
            )
    pixel.setflags(write=False)
    return pixel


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
        bad = ~np.isfinite(array)
        first = f" (first in row {int(np.flatnonzero(bad.any(axis=tuple(range(1, array.ndim))))[0])})" if array.ndim > 1 else ""
        raise ValueError(f"{name} must be finite; {int(np.sum(bad))} entries of {array.shape} are NaN or inf{first}")

    return array


def finite_state(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``value`` as a finite ``(pan, tilt)`` pair in degrees, shape ``(2,)`` (the message quotes the value)."""
    return _finite_pair(value, f"{name} must be a finite (pan, tilt) pair in degrees, got {value!r}")


@contextlib.contextmanager
def reraised_as(error_type: type[ValueError]) -> Iterator[None]:
    """Turns a refusal of these checks (``TypeError`` / ``ValueError``) inside the block into ``error_type`` with the
    same message, raised from it (e.g. a configuration reader's own error class); ``error_type`` passes unchanged."""
    try:
        yield
    except error_type:
        raise
    except (TypeError, ValueError) as error:
        raise error_type(str(error)) from error
