"""Angles change units in one place (saccade_core.units): the conversions, and that no other module converts on its own."""

from __future__ import annotations

import math
import pathlib
import re

import numpy as np
import pytest

from saccade_core.units import degrees, degrees_per_pixel, focal_from_pixels_per_degree, pixels_per_degree, radians

SRC = pathlib.Path(__file__).resolve().parents[1] / "src"


def test_conversions_round_trip_for_scalars_and_arrays() -> None:
    assert radians(180.0) == math.pi and degrees(math.pi) == 180.0
    assert isinstance(radians(1.0), float) and isinstance(degrees(np.float64(1.0)), float)
    values = np.array([-90.0, 0.0, 31.0])
    np.testing.assert_allclose(degrees(radians(values)), values)
    assert isinstance(radians(values), np.ndarray)
    assert pixels_per_degree(460.0) == 460.0 * math.pi / 180.0
    assert focal_from_pixels_per_degree(pixels_per_degree(460.0)) == 460.0
    assert degrees_per_pixel(460.0) * pixels_per_degree(460.0) == pytest.approx(1.0, rel=1e-15)


def test_no_module_converts_angles_on_its_own() -> None:
    pattern = re.compile(r"\b(?:math|np|numpy)\.(?:radians|degrees|deg2rad|rad2deg)\(|pi\s*/\s*180|180(?:\.0)?\s*/\s*(?:math\.)?pi")
    allowed = {
        SRC / "saccade_core" / "saccade_core" / "units.py",
        SRC / "saccade_model" / "saccade_model" / "geometry_kernel.py",
    }  # numba's compiled code cannot call units
    bad = [
        f"{p.relative_to(SRC)}:{n}"
        for p in SRC.rglob("*.py")
        if p not in allowed
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if pattern.search(line)
    ]
    assert bad == [], "convert with saccade_core.units:\n" + "\n".join(bad)
