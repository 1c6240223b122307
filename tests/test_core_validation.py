"""saccade_core.validation: the shared boundary checks name the bad value or shape."""

from __future__ import annotations

import math

import numpy as np
import pytest

from saccade_core.validation import finite_array, finite_number


@pytest.mark.parametrize(("value", "error", "message"), [
    (math.nan, ValueError, "speed must be finite, got nan"),
    (-math.inf, ValueError, "speed must be finite, got -inf"),
    ("3", TypeError, "speed must be a number, got '3'"),
    (True, TypeError, "speed must be a number, got True"),
    (None, TypeError, "speed must be a number, got None"),
])  # fmt: skip
def test_finite_number_refuses_with_the_value(value: object, error: type[Exception], message: str) -> None:
    with pytest.raises(error, match=message):
        finite_number("speed", value)  # type: ignore[arg-type]


def test_finite_number_passes_numbers_through() -> None:
    assert finite_number("x", np.float32(1.5)) == 1.5 and finite_number("x", 7) == 7.0


def test_finite_array_checks_the_shape_and_counts_bad_entries() -> None:
    assert finite_array("states", [], 2).shape == (0, 2)
    with pytest.raises(ValueError, match=r"states must have shape \(n, 2\) \(pan, tilt\), got \(3,\)"):
        finite_array("states", [1.0, 2.0, 3.0], 2, what="(pan, tilt)")
    with pytest.raises(ValueError, match=r"states must be finite; 2 entries of \(2, 2\) are NaN or inf"):
        finite_array("states", [[1.0, math.nan], [math.inf, 0.0]], 2)
