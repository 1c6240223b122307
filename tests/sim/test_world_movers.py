"""Things that move on their own: motions, scene YAML, generation for any scene, occlusion, ground truth, SIFT."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from world_helpers import room_yaml

from saccade_sim.config_io import ConfigError
from saccade_sim.exposure import WorldRenderer
from saccade_sim.ground_truth import GroundTruth, Seen
from saccade_sim.head import SimulatedHead
from saccade_sim.movers import Mover, PathMotion, SwingMotion
from saccade_sim.render import Renderer
from saccade_sim.rig import Rig
from saccade_sim.scene import Scene
from saccade_sim.tiles import TileSet
from saccade_sim.world import load_world

GRID = np.stack(np.meshgrid(np.arange(4, 640, 8), np.arange(4, 480, 8)), axis=-1).reshape(-1, 2).astype(np.float64)


def test_a_path_goes_back_and_forth_facing_its_way() -> None:
    motion = PathMotion(((0.0, 0.0, 0.0), (2.0, 0.0, 0.0), (2.0, 1.0, 0.0)), speed_m_s=1.0, pause_s=0.5)
    assert motion.length_m == pytest.approx(3.0) and motion.period_s == pytest.approx(7.0)
    for t, where, yaw in (
        (0.5, (0.5, 0.0), 0.0),
        (2.5, (2.0, 0.5), 90.0),
        (3.2, (2.0, 1.0), 90.0),
        (4.0, (2.0, 0.5), -90.0),
        (5.5, (1.0, 0.0), 180.0),
        (6.8, (0.0, 0.0), 180.0),
        (7.5, (0.5, 0.0), 0.0),
    ):
        pose = motion.pose(t)
        assert pose.translation[:2] == pytest.approx(where, abs=1e-9), t
        heading = math.degrees(math.atan2(pose.rotation[1, 0], pose.rotation[0, 0]))
        assert (heading - yaw + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-6), t
    with pytest.raises(ValueError, match="speed_m_s must be in"):
        PathMotion(((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)), speed_m_s=0.0)
    with pytest.raises(ValueError, match="must not repeat a point"):
        PathMotion(((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), speed_m_s=1.0)


def test_a_door_dwells_closed_and_open() -> None:
    door = SwingMotion((1.0, 2.0, 0.0), closed_yaw_deg=-90.0, open_yaw_deg=-170.0, period_s=10.0)
    assert [door.opening(t) for t in (0.0, 2.9, 5.0, 7.9)] == [0.0, 0.0, 1.0, 1.0]
    assert 0.0 < door.opening(4.0) < 1.0 and 0.0 < door.opening(9.0) < 1.0
    assert door.pose(6.0).translation == pytest.approx([1.0, 2.0, 0.0])
    assert door.pose(6.0).rotation[:, 0] == pytest.approx([math.cos(math.radians(-170)), math.sin(math.radians(-170)), 0.0])


WALKER = {
    "name": "walker",
    "kind": "person",
    "type": "box",
    "size_m": [0.3, 0.5, 1.7],
    "texture": {"type": "collage"},
    "path": {"waypoints_m": [[2.0, -1.5, -0.25], [2.0, 1.5, -0.25]], "speed_m_s": 1.2},
}
DOOR = {
    "name": "exit",
    "kind": "door",
    "type": "rectangle",
    "size_m": [0.9, 2.0],
    "texture": {"type": "noise"},
    "hinge": {"position_m": [3.0, -0.5, -0.1], "yaw_deg": [0.0, -80.0], "period_s": 6.0},
}


def test_scene_files_define_movers() -> None:
    scene = Scene.from_dict(
        {
            "name": "s",
            "surfaces": [{"name": "w", "type": "rectangle", "position_m": [4, 0, 0], "size_m": [8, 4], "texture": {"type": "noise"}}],
            "movers": [WALKER, DOOR],
        }
    )
    walker, door = scene.movers
    assert isinstance(walker, Mover) and walker.kind == "person" and len(walker.surfaces) == 6
    assert walker.rectangles(0.0)[0].name == "mover:walker.front"
    assert walker.pose(1.0).translation == pytest.approx([2.0, -0.3, -0.25])
    closed = door.rectangles(0.0)[0]  # the panel's edge on the hinge, extending along -y of the door frame
    assert closed.pose.translation == pytest.approx([3.0, -0.95, -0.1]) and closed.normal == pytest.approx([-1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"hinge": DOOR["hinge"]}, r"needs exactly one of 'path' and 'hinge'"),
        ({"position_m": [1, 2, 3]}, r"movers\[0\] \(walker\).position_m': a mover's position comes from its path"),
        ({"kind": "ghost"}, r"must be one of \['person', 'door', 'object'\], got 'ghost'"),
        ({"path": {"waypoints_m": [[0, 0, 0]], "speed_m_s": 1.0}}, "expected a list of at least two"),
        ({"path": {"waypoints_m": [[0, 0, 0], [1, 0, 0]], "speed_m_s": -1.0}}, r"speed_m_s' must be in \(0, 20\], got -1.0"),
        ({"path": {"waypoints_m": [[0, 0, 0], [1, 0, 0]], "sped": 1.0}}, r"unknown key\(s\) \['movers\[0\] \(walker\).path.sped'\]"),
    ],
)
def test_bad_movers_are_named(change: dict[str, object], words: str) -> None:
    surfaces = [{"name": "w", "type": "rectangle", "position_m": [4, 0, 0], "size_m": [8, 4], "texture": {"type": "noise"}}]
    with pytest.raises(ConfigError, match=words):
        Scene.from_dict({"name": "s", "surfaces": surfaces, "movers": [{**WALKER, **change}]})


def test_movers_are_generated_inside_any_room(tmp_path: Path, rig: Rig) -> None:
    path = tmp_path / "room.yaml"
    path.write_text(room_yaml())
    scene = Scene.from_yaml(path)
    world = load_world("movers", rig, scene)
    movers = world.movers.movers  # type: ignore[union-attr]
    assert [m.kind for m in movers] == ["person", "door", "object"]
    assert load_world("movers", rig, scene).movers.movers[0].motion == movers[0].motion  # type: ignore[union-attr]  # seeded
    reseeded = load_world({"base": "movers", "seed": 5}, rig, scene).movers.movers  # type: ignore[union-attr]
    assert reseeded[0].motion != movers[0].motion
    low, high = np.array([-2.5, -2.5, -1.1]), np.array([3.5, 2.5, 1.5])
    for mover in movers:
        for t in np.linspace(0.0, 20.0, 41):
            corners = mover.corners(float(t))
            assert np.all(corners >= low - 0.05) and np.all(corners <= high + 0.05), (mover.name, t)
        if isinstance(mover.motion, PathMotion):
            a, b = (np.array(p)[:2] for p in mover.motion.waypoints_m)
            along = b - a
            closest = abs(along[0] * a[1] - along[1] * a[0]) / np.linalg.norm(along)  # the head is at the origin
            assert 1.5 - 1e-6 <= closest <= 4.0 + 1e-6, mover.name
            assert 1.0 <= mover.motion.speed_m_s <= 1.5 if mover.kind == "person" else 0.7 <= mover.motion.speed_m_s <= 1.2
    door = movers[1]
    assert isinstance(door.motion, SwingMotion)
    truth = GroundTruth(rig, scene)
    hinge = np.array(door.motion.hinge_m)
    closed_panel = door.rectangles(0.0 - door.motion.phase_s)[0]  # closed at the start of its period
    wall_distance = truth.raycast(closed_panel.pose.translation, -closed_panel.normal[None])[0][0]
    assert wall_distance < 0.05  # flat against the wall behind it
    open_panel = door.rectangles(0.6 * door.motion.period_s - door.motion.phase_s)[0]
    assert abs(float((open_panel.pose.translation - hinge) @ closed_panel.normal)) > 0.4  # swung into the room


def _look_at_person(head: SimulatedHead) -> tuple[float, float]:
    """Point the head at the person's path and return ``(t, speed)``: a clock time when it walks there mid-path."""
    person = next(m for m in head.world.movers.movers if m.kind == "person")  # type: ignore[union-attr]
    motion = person.motion
    assert isinstance(motion, PathMotion)
    a, b = (np.array(p) for p in motion.waypoints_m)
    middle = 0.5 * (a + b) - head.scene.head_pose.translation
    pan = math.degrees(math.atan2(middle[1], middle[0]))
    head.move_to(pan, 0.0)
    return 0.5 * motion.length_m / motion.speed_m_s - motion.phase_s + motion.period_s * 10, motion.speed_m_s


def test_a_mover_hides_the_scene_and_moves_between_two_captures_at_one_state(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    head = SimulatedHead(rig, lab, seed=2, world="movers", renderer=lab_renderer)
    when, _ = _look_at_person(head)
    state = head.state()
    clean = lab_renderer.render(0, state.pan, state.tilt, noise=False).astype(np.float64)
    seen = []
    for t in (when, when + 0.4):
        head.clock = t
        pair = head.capture()
        assert pair.state == state
        kinds = head.ground_truth.classify(0, GRID, state, time=head.exposure_of(pair).cameras[0].mid_s)
        mover = kinds == Seen.MOVER
        assert mover.mean() > 0.03  # the person is in view
        at = GRID[mover].astype(int)
        assert np.mean(np.abs(pair.left[at[:, 1], at[:, 0]] - clean[at[:, 1], at[:, 0]]) > 10.0) > 0.6  # it covers the wall
        seen.append(mover)
    assert (seen[0] ^ seen[1]).mean() > 0.01  # 0.4 s later it stands elsewhere in the same view


def test_the_ground_truth_says_what_the_renderer_drew(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    head = SimulatedHead(rig, lab, seed=2, world="movers,head_fixed", renderer=lab_renderer)
    when, _ = _look_at_person(head)
    state = head.state()
    exposer = WorldRenderer(lab_renderer, head.world, seed=2)
    images, exposure = exposer.render_pair(lambda _t: (state.pan, state.tilt), when, 0, noise=False)
    for camera in (0, 1):
        clean = lab_renderer.render(camera, state.pan, state.tilt, noise=False).astype(np.float64)
        time = exposure.cameras[camera].row_time(GRID[:, 1])  # each row when it was exposed
        kinds = head.ground_truth.classify(camera, GRID, state, time=time)
        wide = head.ground_truth.classify(camera, GRID, state, time=time, margin_px=4.0)
        at = GRID.astype(int)
        differs = np.abs(images[camera][at[:, 1], at[:, 0]] - clean[at[:, 1], at[:, 0]]) > 6.0
        static = wide == Seen.STATIC
        assert static.mean() > 0.5 and differs[static].mean() < 0.01  # the static scene as the clean renderer draws it
        for kind in (Seen.MOVER, Seen.HEAD_FIXED):
            inside = kinds == kind
            if camera == 0 or kind == Seen.MOVER:
                assert inside.mean() > 0.005, (camera, kind)
            if inside.any():
                assert differs[inside].mean() > 0.6, (camera, kind)  # something else than the static scene is there
    left_time = exposure.cameras[0].row_time(GRID[:, 1])
    movers_seen = GRID[head.ground_truth.classify(0, GRID, state, time=left_time) == Seen.MOVER][:3]
    names = head.ground_truth.surface_at(0, movers_seen, state, time=exposure.cameras[0].row_time(movers_seen[:, 1]))
    assert names and all(name is not None and name.startswith("mover:") for name in names)
    assert head.ground_truth.classify(0, GRID[:5], state).tolist() == head.ground_truth.classify(0, GRID[:5], state, time=None).tolist()


def test_sift_finds_features_on_the_movers(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    head = SimulatedHead(rig, lab, seed=2, world="movers", renderer=lab_renderer)
    when, _ = _look_at_person(head)
    head.clock = when
    pair = head.capture()
    keypoints = cv2.SIFT_create().detect(pair.left, None)
    points = np.array([k.pt for k in keypoints])
    kinds = head.ground_truth.classify(0, points, pair.state, time=head.exposure_of(pair).cameras[0].mid_s)
    assert (kinds == Seen.MOVER).sum() >= 15


def test_a_view_without_movers_is_the_clean_one(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    """Nothing moving in view: the frame is the resting head's kept image with fresh noise, as in the clean world;
    something moving in view: drawn anew."""
    head = SimulatedHead(rig, lab, seed=6, world="movers", renderer=lab_renderer)
    movers = head.world.movers.movers  # type: ignore[union-attr]

    def in_view(pan: float, tilt: float, t: float) -> bool:
        tiles = TileSet.of([r for m in movers for r in m.rectangles(t)], 1.5)
        return lab_renderer.in_view(0, pan, tilt, tiles)

    for pan in range(-90, 91, 15):  # a view no mover enters during the next half second
        head.move_to(float(pan), 31.0)
        if not any(in_view(float(pan), 31.0, head.clock + 0.05 * k) for k in range(10)):
            break
    else:
        pytest.fail("no view without movers")
    for _ in range(3):
        frame = head.frame_index
        pair = head.capture()
        assert head.exposure_of(pair).cameras[0].samples == 1
        assert np.array_equal(pair.left, lab_renderer.render(0, pair.state.pan, pair.state.tilt, seed=6, frame=frame))
    when, _ = _look_at_person(head)
    head.clock = when
    frame = head.frame_index
    pair = head.capture()
    assert not np.array_equal(pair.left, lab_renderer.render(0, pair.state.pan, pair.state.tilt, seed=6, frame=frame))


def test_movers_over_a_resting_head_are_drawn_in_their_region_only(rig: Rig, lab: Scene) -> None:
    """With the head at rest only the region the movers can reach is drawn per sub-exposure: the same image as
    drawing everything at every instant (to a grey level: float rounding)."""
    world = load_world("movers,motion_blur,rolling_shutter", rig, lab)
    quick, full = Renderer(rig, lab, parallel=False), Renderer(rig, lab, parallel=False)
    full.image_region = lambda *_args, **_kwargs: None  # type: ignore[method-assign]  # unbounded: the whole image
    head = SimulatedHead(rig, lab, seed=2, world=world, renderer=quick)
    when, _ = _look_at_person(head)
    state = head.state()
    for t in (when, when + 0.25):
        (a, _), exposure = WorldRenderer(quick, world).render_pair(lambda _t: (state.pan, state.tilt), t, 0, noise=False)
        (b, _), _ = WorldRenderer(full, world).render_pair(lambda _t: (state.pan, state.tilt), t, 0, noise=False)
        assert exposure.cameras[0].samples > 2
        assert np.abs(a.astype(int) - b.astype(int)).max() <= 1
