"""Parts fixed to the head: where they appear (never moving when the head turns), how much they cover, rig YAML."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from saccade_sim.config_io import ConfigError
from saccade_sim.exposure import WorldRenderer
from saccade_sim.ground_truth import GroundTruth, Seen
from saccade_sim.head_fixed import defocus_sigma_px, generate_head_fixed
from saccade_sim.render import Renderer
from saccade_sim.rig import Rig, load_rig
from saccade_sim.scene import Scene
from saccade_sim.world import load_world

REPO = Path(__file__).resolve().parents[2]
GRID = np.stack(np.meshgrid(np.arange(2, 640, 6), np.arange(2, 480, 6)), axis=-1).reshape(-1, 2).astype(np.float64)


def test_head_fixed_parts_stay_at_their_pixels_when_the_head_turns(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    world = load_world("head_fixed", rig, lab)
    truth = GroundTruth(rig, lab, world)
    exposer = WorldRenderer(lab_renderer, world, seed=0)
    states = ((0.0, 0.0), (35.0, -20.0), (-60.0, 15.0))
    images = [exposer.render_pair(lambda _t, s=s: s, 0.0, k, noise=False)[0] for k, s in enumerate(states)]
    for camera in (0, 1):
        masks = [truth.classify(camera, GRID, s) == Seen.HEAD_FIXED for s in states]
        assert masks[0].mean() > 0.01 and all(np.array_equal(masks[0], m) for m in masks[1:])
        inside = truth.classify(camera, GRID, states[0], margin_px=12.0) == Seen.HEAD_FIXED  # ... and its blurred edge
        core = masks[0] & np.all([truth.classify(camera, GRID + d, states[0]) == Seen.HEAD_FIXED for d in ((12, 0), (-12, 0), (0, 12), (0, -12))], axis=0)
        at, rim = GRID[core].astype(int), GRID[~inside].astype(int)
        first, *others = (image[camera].astype(np.float64) for image in images)
        for other in others:
            assert np.abs(other[at[:, 1], at[:, 0]] - first[at[:, 1], at[:, 0]]).mean() < 1.5  # the part: the same
            assert np.abs(other[rim[:, 1], rim[:, 0]] - first[rim[:, 1], rim[:, 0]]).mean() > 15.0  # the room: another view


def test_generated_parts_cover_a_modest_part_of_the_view(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    parts = generate_head_fixed(rig)
    cable, bracket = [p for p in parts if p.name == "head_fixed:cable"], [p for p in parts if p.name.startswith("head_fixed:bracket")]
    assert len(cable) == 1 and len(bracket) == 6
    coverage = {}
    for camera in (0, 1):
        for name, group in (("cable", cable), ("bracket", bracket)):
            to_camera = rig.cameras[camera].mount_pose().inverse()
            _, covered = lab_renderer.draw_camera_frame(camera, [p.moved(to_camera) for p in group])
            coverage[(camera, name)] = float(covered.mean())
    assert 0.02 < coverage[(0, "cable")] < 0.08  # a few % of the left image
    assert 0.01 < coverage[(1, "bracket")] < 0.06  # along the bottom edge of the right one
    assert all(value < 0.12 for value in coverage.values()), coverage  # seen from the other camera too, never more
    assert defocus_sigma_px(0.07, 460.0, 0.002, 2.5) > 2.5 > defocus_sigma_px(0.5, 460.0, 0.002, 2.5)  # near: out of focus


def test_a_rig_file_may_list_its_own_parts(tmp_path: Path, lab: Scene) -> None:
    data = yaml.safe_load((REPO / "config" / "rigs" / "bumblebee_ptu_d46.yaml").read_text())
    data["name"] = "with_cable"
    data["head_fixed"] = [
        {"name": "strap", "type": "rectangle", "position_m": [0.12, 0.03, 0.061], "size_m": [0.01, 0.2], "texture": {"type": "uniform", "level": 20}}
    ]
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    rig = load_rig(path)
    assert [p.name for p in rig.head_fixed] == ["head_fixed:strap"]
    world = load_world("head_fixed", rig, lab)
    assert world.head_fixed is not None and world.head_fixed.parts == rig.head_fixed  # the rig's own, none generated
    truth = GroundTruth(rig, lab, world)
    straight_ahead = truth.project_camera(0, truth.scene.head_pose.apply(rig.tilt_pose(0.0, 0.0).apply([0.12, 0.03, 0.061])), (0.0, 0.0))
    assert truth.classify(0, straight_ahead[None], (0.0, 0.0))[0] == Seen.HEAD_FIXED
    data["head_fixed"] = [{"name": "strap", "type": "cylinder"}]
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"head_fixed\[0\].type': must be one of \['rectangle', 'box'\], got 'cylinder'"):
        load_rig(path)
