"""Physically honest simulated stereo pan-tilt head: rig and scene models, renderer, PTU-D46 emulator on a pseudo-terminal.

The simulator's main names are importable from the package, lazily (importing ``saccade_sim``
itself loads neither OpenCV nor the rig/scene machinery): ``SimulatedHead``, ``Renderer``,
``GroundTruth``, ``Rig``/``load_rig``, ``Scene``/``load_scene``, ``ConfigError``.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__: list[str] = [
    "ConfigError",
    "GroundTruth",
    "Renderer",
    "Rig",
    "Scene",
    "SimulatedHead",
    "camera",
    "config_io",
    "ground_truth",
    "head",
    "load_rig",
    "load_scene",
    "motion",
    "ptu_emulator",
    "ptu_unit",
    "render",
    "rig",
    "scene",
    "sim_node",
    "textures",
    "transforms",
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
