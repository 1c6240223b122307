"""Photometric phenomena on rendered images: clean unchanged, auto-exposure, illumination, flicker, vignetting,
JPEG, sensor defects, and determinism of the messy world."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from world_helpers import block_energy_ratio, wall_scene

from saccade_sim.exposure import WorldRenderer
from saccade_sim.head import SimulatedHead
from saccade_sim.photometric import flicker_gain
from saccade_sim.render import Renderer
from saccade_sim.rig import Rig
from saccade_sim.scene import Scene
from saccade_sim.world import load_world, override_world
from saccade_sim.world_specs import FlickerSpec


def _still(pan: float = 0.0, tilt: float = 0.0):  # a head at rest
    return lambda _t: (pan, tilt)


def test_clean_world_gives_the_plain_renderers_bytes_and_stamps(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    head = SimulatedHead(rig, lab, seed=5, speed_limited=True, world="clean", renderer=lab_renderer)
    for frame, (pan, tilt) in enumerate(((0.0, 0.0), (20.0, -5.0), (-41.0, 12.0))):
        reached = head.move_to(pan, tilt)
        clock = head.clock
        pair = head.capture()
        left, right = lab_renderer.render_pair(reached.pan, reached.tilt, seed=5, frame=frame)
        assert np.array_equal(pair.left, left) and np.array_equal(pair.right, right) and pair.stamp == clock


def test_worlds_that_change_no_image_deliver_the_plain_renderers_bytes(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    """Frame drops and stamp jitter change which frames arrive and their stamps, never the pixels of one that does."""
    head = SimulatedHead(rig, lab, seed=2, world="frame_drops,stamp_jitter,motion_blur,stereo_desync", renderer=lab_renderer)
    head.move_to(15.0, 4.0)
    for _ in range(4):
        pair = head.capture()
        frame = head.exposure_of(pair).frame
        left, right = lab_renderer.render_pair(pair.state.pan, pair.state.tilt, seed=2, frame=frame)
        assert np.array_equal(pair.left, left) and np.array_equal(pair.right, right)  # at rest nothing moves: no blur


def test_auto_exposure_runs_each_camera_on_its_own(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    head = SimulatedHead(rig, lab, seed=1, world="auto_exposure", renderer=lab_renderer)
    assert head.speed_limited  # forced: the loops run in time
    head.move_to(10.0, -3.0)
    exposures, means = [], []
    for _ in range(40):
        head.clock += 1.0  # a second between captures: the loops and their drifts move on
        pair = head.capture()
        cameras = head.exposure_of(pair).cameras
        exposures.append([c.exposure_s * c.gain for c in cameras])
        means.append([pair.left.mean(), pair.right.mean()])
    e, m = np.array(exposures), np.array(means)
    ratio = e[:, 0] / e[:, 1]
    assert ratio.max() / ratio.min() > 1.15  # left and right differ, and by different amounts over time
    assert e[:, 0].max() / e[:, 0].min() > 1.08  # a camera's exposure drifts
    target = head.world.auto_exposure.target_dn  # type: ignore[union-attr]
    assert np.all(np.abs(m - target) < 0.3 * target)  # both held near the target meanwhile
    assert abs(m.mean() - target) < 0.1 * target


def test_auto_exposure_follows_a_light_switch_with_its_lag(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    world = override_world(load_world("auto_exposure,scene_change"), {"scene_change": {"fraction": 0.0, "light_factor": 0.5}, "auto_exposure": {"drift": 0.0}})
    head = SimulatedHead(rig, lab, seed=3, world=world, renderer=lab_renderer)
    head.move_to(-20.0, 0.0)
    head.clock += 5.0
    before = head.capture().left.mean()
    change = head.change_scene()
    assert change is not None and change.moved == () and change.light_factor == 0.5
    right_after = head.capture().left.mean()  # one frame later: the loop has hardly reacted
    head.clock += 3.0  # several time constants
    later = head.capture()
    assert right_after < 0.6 * before
    assert abs(later.left.mean() - before) < 0.05 * before
    assert head.exposure_of(later).cameras[0].exposure_s * head.exposure_of(later).cameras[0].gain > 1.8 * head.world.exposure_s * 0.7


def test_illumination_wanders_slowly_without_auto_exposure(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    head = SimulatedHead(rig, lab, seed=4, world="illumination", renderer=lab_renderer)
    means = []
    for _ in range(60):
        head.clock += 2.0
        means.append(head.capture().left.mean())
    level = np.array(means)
    assert level.std() / level.mean() > 0.03  # the light changes over minutes
    assert np.abs(np.diff(level)).max() / level.mean() < 0.04  # slowly: a few % in two seconds at most


def test_flicker_depends_on_the_exposure_time(rig: Rig) -> None:
    renderer = Renderer(rig, wall_scene())
    spec = FlickerSpec()
    strength = {}
    for exposure in (0.001, 0.010):
        world = dataclasses.replace(load_world("flicker"), exposure_s=exposure)
        exposer = WorldRenderer(renderer, world, seed=7)
        rng = np.random.default_rng(0)
        means = [exposer.render_pair(_still(), float(t), k, noise=False)[0][0][200:280, 280:360].mean() for k, t in enumerate(rng.uniform(0, 10, 40))]
        strength[exposure] = np.std(means) / np.mean(means)
    assert 0.5 * spec.depth / np.sqrt(2) < strength[0.001] < 1.2 * spec.depth  # a short exposure sees the flicker whole
    assert strength[0.010] < 0.005  # one whole 100 Hz period averages it out
    # the integral itself: a third of a period leaves sinc(1/3) of the depth
    rows = np.linspace(0.0, 0.01, 2001)
    assert np.ptp(flicker_gain(rows, 1.0 / 300.0, spec, 0.0)) / 2 == pytest.approx(spec.depth * np.sin(np.pi / 3) / (np.pi / 3), rel=1e-3)


def test_flicker_with_a_rolling_shutter_makes_bands_where_the_rows_expose(rig: Rig) -> None:
    renderer = Renderer(rig, wall_scene())
    world = dataclasses.replace(load_world("flicker,rolling_shutter"), exposure_s=0.002)
    exposer = WorldRenderer(renderer, world, seed=1)
    (left, _), exposure = exposer.render_pair(_still(), 0.3, 0, noise=False)
    clean = renderer.render(0, 0.0, 0.0, noise=False).astype(np.float64)
    profile = (left.astype(np.float64) / np.maximum(clean, 1.0))[:, 200:440].mean(axis=1)
    camera = exposure.cameras[0]
    rows_start = camera.start_s + np.arange(480) * camera.readout_s / 480
    expected = flicker_gain(rows_start, camera.exposure_s, world.flicker, exposer._flicker_phase)  # type: ignore[arg-type]
    assert np.corrcoef(profile, expected)[0, 1] > 0.95
    assert np.ptp(profile) > 0.1  # 10 ms of flicker period spans 192 rows: bands


def test_vignetting_darkens_the_corners_of_each_lens_differently(rig: Rig) -> None:
    renderer = Renderer(rig, wall_scene(level=150.0))
    images = WorldRenderer(renderer, load_world("vignetting"), seed=0).render_pair(_still(), 0.0, 0, noise=False)[0]
    ratios = []
    for image in images:
        centre = image[220:260, 300:340].mean()
        corners = np.mean([image[5:25, 5:25].mean(), image[5:25, -25:-5].mean(), image[-25:-5, 5:25].mean(), image[-25:-5, -25:-5].mean()])
        ratios.append(corners / centre)
    assert all(0.35 < r < 0.85 for r in ratios)
    assert abs(ratios[0] - ratios[1]) > 0.005  # each lens its own
    flat = renderer.render(0, 0.0, 0.0, noise=False)
    assert np.mean([flat[5:25, 5:25].mean(), flat[-25:-5, -25:-5].mean()]) / flat[220:260, 300:340].mean() > 0.97


def test_jpeg_leaves_8x8_block_artefacts(lab_renderer: Renderer) -> None:
    clean = lab_renderer.render(0, 5.0, -2.0, seed=1)
    world = load_world("compression")
    left, right = WorldRenderer(lab_renderer, world, seed=1).render_pair(_still(5.0, -2.0), 0.0, 0)[0]
    assert block_energy_ratio(clean) < 1.05
    assert block_energy_ratio(left) > 1.1 and block_energy_ratio(right) > 1.1
    assert 0.5 < np.abs(left.astype(int) - clean.astype(int)).mean() < 6.0  # lossy, not destroyed


def test_hot_and_dead_pixels_stay_where_they_are(rig: Rig) -> None:
    dark, bright = Renderer(rig, wall_scene(level=15.0)), Renderer(rig, wall_scene(level=200.0))
    world = load_world("sensor_defects")
    spec = world.sensor_defects
    assert spec is not None
    frames = [WorldRenderer(dark, world, seed=s).render_pair(_still(), 0.0, s)[0][0] for s in (0, 1)]
    hot = [set(np.flatnonzero(f > 60).tolist()) for f in frames]
    expected = spec.hot_fraction * 640 * 480 * np.exp(-(60 - 15) / spec.hot_dn)  # exponential hot-pixel strengths
    assert 0.4 * expected < len(hot[0]) < 2.0 * expected
    assert len(hot[0] & hot[1]) > 0.8 * len(hot[0])  # the same pixels in another frame (another noise seed)
    lit = WorldRenderer(bright, world, seed=0).render_pair(_still(), 0.0, 0)[0][0]
    dead = np.flatnonzero(lit == 0)
    assert 0.5 * spec.dead_fraction * 640 * 480 < len(dead) < 2.0 * spec.dead_fraction * 640 * 480 + 2


def test_messy_is_deterministic_for_a_seed(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    def run(seed: int) -> list[tuple[np.ndarray, np.ndarray, float]]:
        head = SimulatedHead(rig, lab, seed=seed, world="messy", renderer=lab_renderer)
        out = []
        for pan, tilt in ((0.0, 0.0), (25.0, -8.0)):
            head.move_to(pan, tilt)
            pair = head.capture()
            out.append((pair.left, pair.right, pair.stamp))
        return out

    first, again, other = run(3), run(3), run(4)
    for a, b, c in zip(first, again, other, strict=True):
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2]
        assert not np.array_equal(a[0], c[0])
