"""Scenes and measurements the world tests share."""

from __future__ import annotations

from typing import Any

import numpy as np

from saccade_sim.scene import Scene


def wall_scene(level: float = 128.0, distance: float = 3.0, extra: list[dict[str, Any]] | None = None) -> Scene:
    """A uniform grey wall filling the view ``distance`` m ahead (and ``extra`` surfaces)."""
    wall = {"name": "wall", "type": "rectangle", "position_m": [distance, 0.0, 0.0], "size_m": [14.0, 10.0],
            "texture": {"type": "uniform", "level": level, "texels_per_m": 5}}  # fmt: skip
    return Scene.from_dict({"name": "wall", "surfaces": [wall, *(extra or [])]})


def block_energy_ratio(image: np.ndarray) -> float:
    """Mean absolute horizontal step across 8-pixel block boundaries over the mean step elsewhere (JPEG blocking)."""
    steps = np.abs(np.diff(image.astype(np.float64), axis=1))  # step k lies between columns k and k + 1
    boundary = (np.arange(steps.shape[1]) % 8) == 7
    return float(steps[:, boundary].mean() / steps[:, ~boundary].mean())


def gradient_energy(image: np.ndarray) -> float:
    """Mean squared finite-difference gradient."""
    values = image.astype(np.float64)
    return float((np.diff(values, axis=1) ** 2).mean() + (np.diff(values, axis=0) ** 2).mean())
