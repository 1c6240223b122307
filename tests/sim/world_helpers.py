"""Scenes and measurements the world tests share."""

from __future__ import annotations

from typing import Any

import numpy as np

from saccade_sim.scene import Scene


def wall_scene(level: float = 128.0, distance: float = 3.0, extra: list[dict[str, Any]] | None = None) -> Scene:
    """A uniform grey wall filling the view ``distance`` m ahead (and ``extra`` surfaces)."""
    wall = {
        "name": "wall",
        "type": "rectangle",
        "position_m": [distance, 0.0, 0.0],
        "size_m": [14.0, 10.0],
        "texture": {"type": "uniform", "level": level, "texels_per_m": 5},
    }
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


def room_yaml(seed: int = 11) -> str:
    """A plain 6 x 5 x 2.6 m room with a table and a crate, the head 1.1 m above the floor: a scene no test of the
    repository's configuration knows."""
    return f"""
name: plain_room
seed: {seed}
texels_per_m: 200
surfaces:
  - {{name: north, type: rectangle, position_m: [3.5, 0.0, 0.2], size_m: [5.0, 2.6], texture: {{type: clutter}}}}
  - {{name: south, type: rectangle, position_m: [-2.5, 0.0, 0.2], rotation_deg: {{yaw: 180}}, size_m: [5.0, 2.6], texture: {{type: noise}}}}
  - {{name: west, type: rectangle, position_m: [0.5, 2.5, 0.2], rotation_deg: {{yaw: 90}}, size_m: [6.0, 2.6], texture: {{type: collage}}}}
  - {{name: east, type: rectangle, position_m: [0.5, -2.5, 0.2], rotation_deg: {{yaw: -90}}, size_m: [6.0, 2.6], texture: {{type: clutter}}}}
  - {{name: floor, type: rectangle, position_m: [0.5, 0.0, -1.1], rotation_deg: {{pitch: 90}}, size_m: [6.0, 5.0], texture: {{type: checker}}}}
  - {{name: ceiling, type: rectangle, position_m: [0.5, 0.0, 1.5], rotation_deg: {{pitch: -90}}, size_m: [6.0, 5.0], texture: {{type: noise}}}}
  - {{name: table, type: box, position_m: [2.2, 1.2, -0.75], size_m: [0.8, 1.2, 0.7], texture: {{type: clutter, shapes_per_m2: 300}}}}
  - {{name: crate, type: box, position_m: [2.5, -1.0, -0.85], rotation_deg: {{yaw: 20}}, size_m: [0.5, 0.5, 0.5], texture: {{type: checker}}}}
"""
