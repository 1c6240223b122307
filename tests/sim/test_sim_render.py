"""Renderer: rendered pixels agree with the ground truth, z-buffer, mip-mapping, sensor noise, determinism."""

from __future__ import annotations

import dataclasses
import threading
from typing import Any

import numpy as np
import pytest

from saccade_sim.ground_truth import GroundTruth
from saccade_sim.render import Renderer
from saccade_sim.rig import Rig
from saccade_sim.scene import Scene

BACKGROUND = 200.0


def _wall(x: float = 3.0, texture: dict[str, Any] | None = None, size: tuple[float, float] = (9.0, 7.0)) -> dict[str, Any]:
    texture = texture or {"type": "uniform", "level": BACKGROUND, "texels_per_m": 10}
    return {"name": "wall", "type": "rectangle", "position_m": [x, 0.0, 0.1], "size_m": list(size), "texture": texture}


def _dot_scene(rig: Rig, pixels: np.ndarray, state: tuple[float, float]) -> tuple[Scene, np.ndarray]:
    """A grey wall 3 m ahead with a Gaussian dot where camera 0 sees each of ``pixels``."""
    wall_only = GroundTruth(rig, Scene.from_dict({"name": "wall", "surfaces": [_wall()]}))
    centres = wall_only.backproject(0, pixels, state) - [0.001, 0.0, 0.0]  # 1 mm in front of the wall
    dot = {"type": "dot", "sigma_m": 0.01, "level": 20, "background": BACKGROUND, "texels_per_m": 2000}
    dots = [{"name": f"dot{i}", "type": "rectangle", "position_m": c.tolist(), "size_m": [0.12, 0.12], "texture": dot} for i, c in enumerate(centres)]
    return Scene.from_dict({"name": "dots", "surfaces": [_wall(), *dots]}), centres


def _centroid(image: np.ndarray, near: np.ndarray, radius: int = 9) -> np.ndarray:
    x0, y0 = np.rint(near).astype(int)
    window = BACKGROUND - image[y0 - radius : y0 + radius + 1, x0 - radius : x0 + radius + 1].astype(np.float64)
    window = np.clip(window - 2.0, 0.0, None)
    ys, xs = np.mgrid[-radius : radius + 1, -radius : radius + 1]
    return np.array([x0 + (xs * window).sum() / window.sum(), y0 + (ys * window).sum() / window.sum()])


@pytest.mark.parametrize("state", [(0.0, 0.0), (7.3, -4.1)])
def test_rendered_dots_appear_where_the_ground_truth_projects_them(rig: Rig, state: tuple[float, float]) -> None:
    pixels = np.array(
        [
            [320.0, 240.0],
            [40.0, 35.0],
            [600.0, 40.0],
            [35.0, 445.0],
            [605.0, 440.0],
            [320.0, 25.0],
            [20.0, 240.0],
            [100.0, 80.0],
            [540.0, 80.0],
            [100.0, 400.0],
            [540.0, 400.0],
        ]
    )
    scene, centres = _dot_scene(rig, pixels, state)
    renderer, truth = Renderer(rig, scene), GroundTruth(rig, scene)
    for camera in (0, 1):
        image = renderer.render(camera, *state, noise=False)
        expected = truth.project_camera(camera, centres, state)
        inside = np.all((expected > 12) & (expected < [627, 467]), axis=1)
        assert inside.sum() >= 9
        found = np.array([_centroid(image, p) for p in expected[inside]])
        error = np.linalg.norm(found - expected[inside], axis=1)
        assert error.max() < 0.08, error  # measured: <= 0.03 px
        # the same dots in an ideal-lens rendering sit elsewhere: the check above sees the distortion
        ideal = renderer.render(camera, *state, noise=False, distortion=False)
        no_lens = dataclasses.replace(rig.cameras[camera].intrinsics, distortion=(0.0,) * 5)
        pinhole = no_lens.project(truth.camera_pose(camera, state).inverse().apply(centres))
        both = inside & np.all((pinhole > 12) & (pinhole < [627, 467]), axis=1)
        assert both.sum() >= 3
        assert np.linalg.norm(np.array([_centroid(ideal, p) for p in pinhole[both]]) - pinhole[both], axis=1).max() < 0.15
        assert np.linalg.norm(pinhole[both] - expected[both], axis=1).max() > 20.0


def test_depth_test_not_drawing_order_decides_occlusion(rig: Rig) -> None:
    near = {"name": "near", "type": "rectangle", "position_m": [1.5, 0.0, 0.0], "size_m": [0.4, 0.4], "texture": {"type": "uniform", "level": 30}}
    far = {"name": "far", "type": "rectangle", "position_m": [2.5, 0.0, 0.0], "size_m": [1.0, 1.0], "texture": {"type": "uniform", "level": 230}}
    images = []
    for surfaces in ([near, far], [far, near]):
        renderer = Renderer(rig, Scene.from_dict({"name": "order", "surfaces": surfaces}))
        images.append(renderer.render(0, 0.0, 0.0, noise=False, blur=False))
    assert np.array_equal(images[0], images[1])
    truth = GroundTruth(rig, Scene.from_dict({"name": "order", "surfaces": [near, far]}))
    centre = truth.project_camera(0, np.array([[1.5, 0.0, 0.0]]), (0.0, 0.0))[0]
    x, y = np.rint(centre).astype(int)
    assert images[0][y, x] == 30  # the near square hides the far one
    assert images[0][y, x + 80] == 230  # the far square shows around it
    assert images[0][5, 5] == round(rig.imaging.background_dn)  # nothing there: background


def test_one_sided_faces_are_culled_from_behind(rig: Rig) -> None:
    box = {"name": "box", "type": "box", "position_m": [2.0, 0.0, 0.0], "size_m": [0.5, 0.5, 0.5], "texture": {"type": "uniform", "level": 90}}
    renderer = Renderer(rig, Scene.from_dict({"name": "box", "surfaces": [box]}))
    image = renderer.render(0, 0.0, 0.0, noise=False, blur=False)
    assert np.median(image[200:280, 280:360]) == 90  # the front face
    # seen from inside (camera within the box) nothing is drawn
    inside = Renderer(rig, Scene.from_dict({"name": "box", "surfaces": [{**box, "position_m": [0.0, 0.0, 0.1], "size_m": [1.0, 1.0, 1.0]}]}))
    assert np.all(inside.render(0, 0.0, 0.0, noise=False, blur=False) == round(rig.imaging.background_dn))


def test_far_fine_texture_is_filtered_not_aliased(rig: Rig) -> None:
    fine = {"type": "noise", "min_scale_m": 0.0017, "max_scale_m": 0.0034, "std": 60, "texels_per_m": 600, "seed": 1}
    scene = Scene.from_dict({"name": "far", "surfaces": [_wall(x=6.0, texture=fine, size=(4.0, 3.0))]})
    image = Renderer(rig, scene).render(0, 0.0, 0.0, noise=False, blur=False)
    # a pixel covers about 13 mm = 8 texels of 2-3 mm noise: a filtered image is nearly flat grey
    # (sampling the full-resolution texture instead leaves a standard deviation of about 40)
    patch = image[170:310, 230:410]
    assert patch.std() < 12.0
    assert abs(patch.mean() - 128.0) < 6.0


def test_sensor_noise_level_and_seeds(rig: Rig) -> None:
    renderer = Renderer(rig, Scene.from_dict({"name": "wall", "surfaces": [_wall(texture={"type": "uniform", "level": 128, "texels_per_m": 10})]}))
    clean = renderer.render(0, 0.0, 0.0, noise=False).astype(np.float64)
    noisy = renderer.render(0, 0.0, 0.0, seed=5, frame=0).astype(np.float64)
    expected_std = np.sqrt(rig.imaging.read_noise_dn**2 + rig.imaging.shot_noise_gain * 128.0)
    assert (noisy - clean).std() == pytest.approx(expected_std, rel=0.1)
    assert abs((noisy - clean).mean()) < 0.05
    again = renderer.render(0, 0.0, 0.0, seed=5, frame=0)
    assert np.array_equal(again, noisy.astype(np.uint8))
    assert not np.array_equal(renderer.render(0, 0.0, 0.0, seed=6, frame=0), again)
    assert not np.array_equal(renderer.render(0, 0.0, 0.0, seed=5, frame=1), again)
    assert not np.array_equal(renderer.render(1, 0.0, 0.0, seed=5, frame=0), renderer.render(0, 0.0, 0.0, seed=5, frame=0))


def test_lab_pairs_are_deterministic_per_seed(lab_renderer: Renderer) -> None:
    first = lab_renderer.render_pair(12.3, -4.5, seed=3, frame=7)
    again = lab_renderer.render_pair(12.3, -4.5, seed=3, frame=7)
    other = lab_renderer.render_pair(12.3, -4.5, seed=4, frame=7)
    for a, b, c in zip(first, again, other, strict=True):
        assert a.shape == (480, 640) and a.dtype == np.uint8
        assert np.array_equal(a, b)
        difference = np.abs(a.astype(int) - c.astype(int))
        assert 0.5 < difference.mean() < 5.0  # only the noise differs
    clean = [lab_renderer.render_pair(12.3, -4.5, seed=s, noise=False) for s in (3, 4)]
    assert all(np.array_equal(a, b) for a, b in zip(*clean, strict=True))


def test_a_head_at_rest_reuses_its_optical_image_and_gets_fresh_noise(rig: Rig, lab: Scene) -> None:
    """The noiseless image of the last pose is kept per camera: same output as a fresh renderer, new noise per frame."""
    warm = Renderer(rig, lab)
    warm.render_pair(20.0, 3.0, seed=2, frame=0)
    warm.render(0, 20.0, 3.0, seed=2, frame=1, noise=False)  # the same pose without noise: the kept image is not altered
    reused = warm.render_pair(20.0, 3.0, seed=2, frame=1)
    fresh = Renderer(rig, lab).render_pair(20.0, 3.0, seed=2, frame=1)
    assert all(np.array_equal(a, b) for a, b in zip(reused, fresh, strict=True))
    moved = warm.render(0, 20.5, 3.0, seed=2, frame=1)  # another pose is drawn anew
    assert np.array_equal(moved, Renderer(rig, lab).render(0, 20.5, 3.0, seed=2, frame=1))
    assert not np.array_equal(warm.render(0, 20.5, 3.0, seed=2, frame=2), moved)  # noise of another frame


def test_a_pose_prepared_ahead_renders_the_same_pair_and_a_render_during_the_drawing_waits_for_it(rig: Rig, lab: Scene) -> None:
    """:meth:`Renderer.prepare` draws the pose's noiseless images ahead; the pair rendered there is a fresh renderer's."""
    ahead = Renderer(rig, lab)
    ahead.render_pair(0.0, 0.0, seed=5, frame=0)
    drawing = threading.Thread(target=ahead.prepare, args=(14.0, -6.0))
    drawing.start()
    during = ahead.render_pair(14.0, -6.0, seed=5, frame=1)  # while the drawing ahead may still run
    drawing.join()
    after = ahead.render_pair(14.0, -6.0, seed=5, frame=2)
    fresh = Renderer(rig, lab)
    assert all(np.array_equal(a, b) for a, b in zip(during, fresh.render_pair(14.0, -6.0, seed=5, frame=1), strict=True))
    assert all(np.array_equal(a, b) for a, b in zip(after, fresh.render_pair(14.0, -6.0, seed=5, frame=2), strict=True))
