"""The messy world on a rig and a scene given as paths outside config/ (what the reviewers do), and the ground
truth's verdict on motion vectors there."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from world_helpers import room_yaml

from saccade_sim.ground_truth import Seen
from saccade_sim.head import SimulatedHead

REPO = Path(__file__).resolve().parents[2]


def _half_size_rig(tmp_path: Path) -> Path:
    """The repository's rig at 320 x 240 with its own name: a camera no generator was written for."""
    data = yaml.safe_load((REPO / "config" / "rigs" / "bumblebee_ptu_d46.yaml").read_text())
    data["name"] = "half_size"
    data["image_size"] = [320, 240]
    for side in ("left", "right"):
        camera = data["cameras"][side]
        camera["focal_px"] = [v / 2 for v in camera["focal_px"]]
        camera["principal_point_px"] = [v / 2 for v in camera["principal_point_px"]]
    path = tmp_path / "rigs" / "half.yaml"
    path.parent.mkdir()
    path.write_text(yaml.safe_dump(data))
    return path


def test_messy_works_on_a_rig_and_a_scene_from_anywhere(tmp_path: Path) -> None:
    scene_path = tmp_path / "scenes" / "room.yaml"
    scene_path.parent.mkdir()
    scene_path.write_text(room_yaml())
    head = SimulatedHead(str(_half_size_rig(tmp_path)), str(scene_path), seed=5, world="messy")
    assert head.speed_limited and head.scene.name == "plain_room" and head.image_size == (320, 240)
    assert [m.kind for m in head.world.movers.movers] == ["person", "door", "object"]  # type: ignore[union-attr]
    grid = np.stack(np.meshgrid(np.arange(2, 320, 4), np.arange(2, 240, 4)), axis=-1).reshape(-1, 2).astype(np.float64)
    seen = np.zeros(4, int)
    pairs = []
    for pan, tilt in ((0.0, 0.0), (40.0, -10.0), (-50.0, 5.0), (80.0, -20.0)):
        head.move_to(pan, tilt)
        pair = head.capture()
        pairs.append(pair)
        assert pair.left.shape == (240, 320) and pair.left.dtype == np.uint8 and pair.left.std() > 10.0
        exposure = head.exposure_of(pair)
        seen += np.bincount(head.ground_truth.classify(0, grid, pair.state, time=exposure.cameras[0].row_time(grid[:, 1])), minlength=4)
    assert seen[Seen.STATIC] > 0.6 * seen.sum() and seen[Seen.HEAD_FIXED] > 0.01 * seen.sum()
    change = head.change_scene()
    assert change is not None and {name for name, _, _ in change.moved} <= {"table", "crate"} and change.moved
    assert head.capture().left.shape == (240, 320)


def test_true_matches_are_static_points_where_they_project(tmp_path: Path) -> None:
    scene_path = tmp_path / "room.yaml"
    scene_path.write_text(room_yaml(seed=3))
    head = SimulatedHead("bumblebee_ptu_d46", str(scene_path), seed=1, world="movers,head_fixed")
    truth = head.ground_truth
    before_state, after_state = head.move_to(0.0, 0.0), None
    time_before = head.clock
    pixels = np.stack(np.meshgrid(np.arange(20, 640, 20), np.arange(20, 480, 20)), axis=-1).reshape(-1, 2).astype(np.float64)
    after_state = head.move_to(6.0, -3.0)
    time_after = head.clock
    kinds = truth.classify(0, pixels, before_state, time=time_before)
    points = truth.backproject(0, pixels, before_state, time=time_before)
    after = truth.project_camera(0, points, after_state)
    verdict = truth.true_matches(0, pixels, after, before_state, after_state, time_before=time_before, time_after=time_after)
    seen_after = truth.visible(points, after_state, time=time_after)[:, 0]
    static_after = truth.classify(0, after, after_state, time=time_after) == Seen.STATIC
    assert np.array_equal(verdict, (kinds == Seen.STATIC) & seen_after & static_after)
    assert verdict.mean() > 0.6 and not verdict[kinds == Seen.HEAD_FIXED].any() and (kinds == Seen.HEAD_FIXED).any()
    moved = truth.true_matches(0, pixels, after + [4.0, 0.0], before_state, after_state, time_before=time_before, time_after=time_after)
    assert not moved.any()  # 4 px off the true projection: a false match
    centred = truth.true_matches(
        0, pixels - [319.5, 239.5], after - [319.5, 239.5], before_state, after_state, time_before=time_before, time_after=time_after, centred=True
    )
    assert np.array_equal(centred, verdict)
