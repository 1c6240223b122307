"""Shared fixtures of the simulator tests: rigs, scenes and renderers are built once per session."""

from __future__ import annotations

import pytest

from saccade_sim.render import Renderer
from saccade_sim.rig import Rig, load_rig
from saccade_sim.scene import Scene, load_scene


@pytest.fixture(scope="session")
def rig() -> Rig:
    return load_rig("bumblebee_ptu_d46")


@pytest.fixture(scope="session")
def lab() -> Scene:
    return load_scene("lab")


@pytest.fixture(scope="session")
def lab_near() -> Scene:
    return load_scene("lab_near")


@pytest.fixture(scope="session")
def lab_renderer(rig: Rig, lab: Scene) -> Renderer:
    return Renderer(rig, lab)


@pytest.fixture(scope="session")
def near_renderer(rig: Rig, lab_near: Scene) -> Renderer:
    return Renderer(rig, lab_near)
