"""saccade_core.validation: the shared boundary checks name the bad value or shape."""

from __future__ import annotations

import math

import numpy as np
import pytest

from saccade_core.validation import (
    centred_pixel,
    finite_array,
    finite_number,
    image_size,
    integer,
    interval,
    non_negative_number,
    optional,
    positive_number,
    reraised_as,
)


@pytest.mark.parametrize(
    ("value", "error", "message"),
    [
        (math.nan, ValueError, "speed must be finite, got nan"),
        (-math.inf, ValueError, "speed must be finite, got -inf"),
        ("3", TypeError, "speed must be a number, got '3'"),
        (True, TypeError, "speed must be a number, got True"),
        (None, TypeError, "speed must be a number, got None"),
    ],
)
def test_finite_number_refuses_with_the_value(value: object, error: type[Exception], message: str) -> None:
    with pytest.raises(error, match=message):
        finite_number("speed", value)  # type: ignore[arg-type]


def test_finite_number_passes_numbers_through() -> None:
    assert finite_number("x", np.float32(1.5)) == 1.5 and finite_number("x", 7) == 7.0


def test_finite_array_checks_the_shape_and_counts_bad_entries() -> None:
    assert finite_array("states", [], 2).shape == (0, 2)
    with pytest.raises(ValueError, match=r"states must have shape \(n, 2\) \(pan, tilt\), got \(3,\)"):
        finite_array("states", [1.0, 2.0, 3.0], 2, what="(pan, tilt)")
    with pytest.raises(ValueError, match=r"states must be finite; 2 entries of \(2, 2\) are NaN or inf \(first in row 0\)"):
        finite_array("states", [[1.0, math.nan], [math.inf, 0.0]], 2)


def test_bounds_at_zero_name_the_value_and_unit() -> None:
    assert positive_number("rate", 2) == 2.0 and non_negative_number("offset", 0) == 0.0
    with pytest.raises(ValueError, match=r"^rate must be > 0 Hz, got 0$"):
        positive_number("rate", 0, unit="Hz")
    with pytest.raises(ValueError, match=r"^offset must be >= 0 s, got -0.5$"):
        non_negative_number("offset", -0.5, unit="s")
    with pytest.raises(ValueError, match="rate must be finite, got inf"):
        positive_number("rate", math.inf)
    assert positive_number("timeout", math.inf, allow_inf=True) == math.inf
    with pytest.raises(TypeError, match="rate must be a number, got '1'"):
        positive_number("rate", "1")  # type: ignore[arg-type]


def test_optional_lets_none_through_and_checks_the_rest() -> None:
    assert optional(positive_number, "timeout", None, unit="s") is None
    assert optional(integer, "size", 4.0, minimum=1) == 4
    with pytest.raises(ValueError, match=r"size must be an integer >= 1, got 0"):
        optional(integer, "size", 0, minimum=1)


def test_interval_image_size_and_centred_pixel() -> None:
    assert interval("pan", (-1, 2)) == (-1.0, 2.0)
    for bad in [(2, 1), (0, math.nan), (1,), "ab"]:
        with pytest.raises(ValueError, match=r"pan must be \(min, max\) deg with min < max"):
            interval("pan", bad, unit="deg")
    assert image_size("size", (640, np.int64(480))) == (640, 480)
    for bad_size in [(0, 480), (640.0, 480), (True, 2), (640,), None]:
        with pytest.raises(ValueError, match=r"size must be positive integers \(width, height\)"):
            image_size("size", bad_size)
    pixel = centred_pixel("p", [1.0, -2.0], (11, 11))
    assert pixel.tolist() == [1.0, -2.0] and not pixel.flags.writeable
    with pytest.raises(ValueError, match=r"p \(6.0, 0.0\) px lies outside the 11x11 image \(centred x in \[-5, 5\]"):
        centred_pixel("p", (6, 0), (11, 11))
    with pytest.raises(ValueError, match="p must be a finite centred pixel"):
        centred_pixel("p", (math.nan, 0))


def test_integer_refuses_a_float_where_a_file_must_hold_an_integer() -> None:
    assert integer("quality", 80.0) == 80
    with pytest.raises(ValueError, match=r"^quality must be an integer, got 80.0$"):
        integer("quality", 80.0, floats=False)


def test_reraised_as_keeps_the_message_in_the_readers_own_error() -> None:
    class ReaderError(ValueError):
        pass

    with pytest.raises(ReaderError, match="^rate must be > 0, got -1$") as caught:
        with reraised_as(ReaderError):
            positive_number("rate", -1)
    assert isinstance(caught.value.__cause__, ValueError)
