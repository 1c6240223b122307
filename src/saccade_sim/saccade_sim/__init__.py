"""Physically honest simulated stereo pan-tilt head: rig and scene models, renderer, PTU-D46 emulator on a pseudo-terminal.

The simulator's main names are importable from the package, lazily (importing ``saccade_sim``
itself loads neither OpenCV nor the rig/scene machinery): ``SimulatedHead``, ``Renderer``,
``GroundTruth``/``Seen``, ``Rig``/``load_rig``, ``Scene``/``load_scene``, ``ConfigError``, and the
messy world's ``WorldProfile``/``load_world``/``WORLD_NAMES``/``WorldRenderer`` (docs/world.md).
"""

from __future__ import annotations

import importlib
from typing import Any

__all__: list[str] = [
    "WORLD_NAMES",
    "ConfigError",
    "GroundTruth",
    "Renderer",
    "Rig",
    "Scene",
    "Seen",
    "SimulatedHead",
    "WorldProfile",
    "WorldRenderer",
    "auto_exposure",
    "camera",
    "config_io",
    "exposure",
    "ground_truth",
    "head",
    "head_fixed",
    "load_rig",
    "load_scene",
    "load_world",
    "motion",
    "mover_generation",
    "movers",
    "photometric",
    "ptu_emulator",
    "ptu_unit",
    "render",
    "rig",
    "scene",
    "scene_change",
    "shutter",
    "sim_node",
    "stream",
    "surfaces",
    "textures",
    "tiles",
    "transforms",
    "world",
    "world_specs",
]

_LAZY = {
    "ConfigError": "config_io",
    "GroundTruth": "ground_truth",
    "Renderer": "render",
    "Rig": "rig",
    "load_rig": "rig",
    "Scene": "scene",
    "load_scene": "scene",
    "SimulatedHead": "head",
    "Seen": "ground_truth",
    "WORLD_NAMES": "world",
    "WorldProfile": "world",
    "load_world": "world",
    "WorldRenderer": "exposure",
}


def __getattr__(name: str) -> Any:
    """Import the simulator's public names on first use (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'saccade_sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
