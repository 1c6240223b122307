"""Scene changes between exploration and centring: boxes moved (and the ground truth follows), a light switched."""

from __future__ import annotations

import numpy as np
import pytest

from saccade_sim.head import SimulatedHead
from saccade_sim.render import Renderer
from saccade_sim.rig import Rig
from saccade_sim.scene import BOX_FACES, Scene
from saccade_sim.scene_change import movable_boxes
from saccade_sim.world import load_world, override_world


def _centre(scene: Scene, box: str) -> np.ndarray:
    return np.mean([scene.rectangle(f"{box}.{face}").pose.translation for face in BOX_FACES], axis=0)


def test_a_scene_change_moves_boxes_and_the_ground_truth_follows(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    head = SimulatedHead(rig, lab, seed=1, world="scene_change", renderer=lab_renderer)
    spec = head.world.scene_change
    assert spec is not None
    candidates = movable_boxes(lab, spec.max_size_m)
    assert "desk_box" in candidates and "bookshelf" not in candidates  # 1.9 m tall: not carried around
    before_truth, before_scene = head.ground_truth, head.scene
    change = head.change_scene()
    assert change is not None and len(change.moved) == max(1, round(spec.fraction * len(candidates)))
    assert change.light_factor == spec.light_factor
    assert head.scene is not before_scene and head.ground_truth.scene is head.scene and head.renderer.scene is head.scene
    name, (dx, dy), turn = change.moved[0]
    assert spec.shift_m[0] <= np.hypot(dx, dy) <= spec.shift_m[1] and abs(turn) <= spec.yaw_deg
    assert _centre(head.scene, name) - _centre(lab, name) == pytest.approx([dx, dy, 0.0], abs=1e-9)
    # looking at the box: its silhouette in the ground truth moved with it (the old truth keeps the old one)
    centre = _centre(lab, name)
    pan = float(np.degrees(np.arctan2(centre[1], centre[0])))
    tilt = float(np.degrees(np.arctan2(centre[2], np.hypot(centre[0], centre[1]))))
    state = head.move_to(pan, min(max(tilt, -47.0), 31.0))
    middle = before_truth.project_camera(0, centre, state)
    grid = middle + np.stack(np.meshgrid(np.arange(-60, 61, 3), np.arange(-60, 61, 3)), axis=-1).reshape(-1, 2)
    was = np.array([(s or "").startswith(name + ".") for s in before_truth.surface_at(0, grid, state)])
    now = np.array([(s or "").startswith(name + ".") for s in head.ground_truth.surface_at(0, grid, state)])
    assert was.sum() > 20 and now.sum() > 20 and (was ^ now).sum() > 10
    # the rendered image follows too
    after = head.capture().left.astype(np.float64)
    old = lab_renderer.render(0, state.pan, state.tilt, noise=False).astype(np.float64)
    assert np.abs(after - old * spec.light_factor).mean() > 1.0
    assert head.change_scene() is not None and head.change_scene() is not None  # every change is another one


def test_the_light_switch_without_auto_exposure_darkens_and_comes_back(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    world = override_world(load_world("scene_change"), {"scene_change": {"fraction": 0.0}})
    head = SimulatedHead(rig, lab, seed=1, world=world, renderer=lab_renderer)
    head.move_to(30.0, 0.0)
    before = head.capture()
    first = head.change_scene()
    dark = head.capture()
    second = head.change_scene()
    back = head.capture()
    assert first is not None and first.moved == () and second is not None and second.light_factor == 1.0
    assert dark.left.mean() == pytest.approx(before.left.mean() * first.light_factor, rel=0.05)
    assert back.left.mean() == pytest.approx(before.left.mean(), rel=0.01)


def test_no_scene_change_when_it_is_off(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    for world in ("clean", "compression"):
        head = SimulatedHead(rig, lab, seed=1, world=world, renderer=lab_renderer)
        assert head.change_scene() is None and head.scene is lab
