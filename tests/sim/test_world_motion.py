"""Motion during the exposure: blur only for frames that overlap motion, rolling-shutter skew, stereo desync."""

from __future__ import annotations

import dataclasses

import numpy as np
from world_helpers import gradient_energy, wall_scene

from saccade_sim.exposure import WorldRenderer
from saccade_sim.render import Renderer
from saccade_sim.rig import Rig
from saccade_sim.world import load_world

SPEED = 60.0  # deg/s, the PTU's top speed in the rig


def _panning(speed: float, start_pan: float = 0.0):
    return lambda t: (start_pan + speed * t, 0.0)


def test_motion_blur_only_in_frames_that_overlap_motion(lab_renderer: Renderer) -> None:
    world = dataclasses.replace(load_world("motion_blur"), exposure_s=0.015)
    exposer = WorldRenderer(lab_renderer, world, seed=0)
    (still, _), still_exposure = exposer.render_pair(lambda _t: (10.0, 0.0), 0.0, 0, noise=False)
    assert np.array_equal(still, lab_renderer.render(0, 10.0, 0.0, noise=False))  # at rest: the clean image itself
    assert still_exposure.cameras[0].samples == 1
    (moving, _), moving_exposure = exposer.render_pair(_panning(SPEED, 10.0), 0.0, 1, noise=False)
    samples = moving_exposure.cameras[0].samples
    assert samples >= 5  # 60 deg/s x 15 ms is about 7 px: sub-exposures 1.5 px apart at most
    # the blurred frame against the sharp one at its middle instant: detail is lost, the content is the same
    middle = lab_renderer.render(0, 10.0 + SPEED * 0.0075, 0.0, noise=False)
    assert gradient_energy(moving) < 0.75 * gradient_energy(middle)
    assert np.abs(moving.astype(int) - middle.astype(int)).mean() < 8.0
    short = WorldRenderer(lab_renderer, dataclasses.replace(world, exposure_s=0.002), seed=0)
    (brief, _), _ = short.render_pair(_panning(SPEED, 10.0), 0.0, 1, noise=False)
    assert gradient_energy(brief) > gradient_energy(moving)  # a shorter exposure smears less


def _edge_columns(image: np.ndarray, rows: slice) -> float:
    """Sub-pixel column where the dark-to-bright step crosses mid-grey, averaged over ``rows``."""
    profile = image[rows, 200:440].astype(np.float64).mean(axis=0)
    level = 0.5 * (profile.min() + profile.max())
    k = int(np.flatnonzero((profile[:-1] < level) & (profile[1:] >= level))[0])
    return 200 + k + (level - profile[k]) / (profile[k + 1] - profile[k])


def test_rolling_shutter_skews_a_vertical_edge_during_a_pan(rig: Rig) -> None:
    # a dark panel whose right edge is a vertical line straight ahead of the left camera, on a bright wall
    panel = {
        "name": "panel",
        "type": "rectangle",
        "position_m": [2.99, 0.06 + 1.0, 0.06],
        "size_m": [2.0, 4.0],
        "texture": {"type": "uniform", "level": 40, "texels_per_m": 5},
    }
    renderer = Renderer(rig, wall_scene(level=200.0, extra=[panel]))
    world = load_world("rolling_shutter")
    readout = world.rolling_shutter.readout_s  # type: ignore[union-attr]
    exposer = WorldRenderer(renderer, world, seed=0)
    speed = 20.0
    (skewed, _), _ = exposer.render_pair(_panning(speed), 0.0, 0, noise=False)
    (rest, _), _ = exposer.render_pair(lambda _t: (0.0, 0.0), 0.0, 0, noise=False)
    top, bottom = slice(60, 100), slice(380, 420)
    lean = (_edge_columns(skewed, bottom) - _edge_columns(skewed, top)) - (_edge_columns(rest, bottom) - _edge_columns(rest, top))
    # positive pan moves the scene right; rows 320 apart start 320/480 of the readout apart
    expected = np.radians(speed) * rig.cameras[0].intrinsics.fx * readout * (400 - 80) / 480
    assert abs(lean - expected) < 0.25 * expected, (lean, expected)
    global_shutter = WorldRenderer(renderer, load_world("motion_blur"), seed=0)
    (upright, _), _ = global_shutter.render_pair(_panning(speed), 0.0, 0, noise=False)
    straight = (_edge_columns(upright, bottom) - _edge_columns(upright, top)) - (_edge_columns(rest, bottom) - _edge_columns(rest, top))
    assert abs(straight) < 0.3


def test_stereo_desync_exposes_the_right_camera_later(lab_renderer: Renderer) -> None:
    world = load_world("stereo_desync")
    spec = world.stereo_desync
    assert spec is not None
    exposer = WorldRenderer(lab_renderer, world, seed=5)
    offsets = []
    for frame in range(20):
        _, exposure = exposer.render_pair(lambda _t: (0.0, 0.0), 1.0 + frame / 30, frame, noise=False)
        offsets.append(exposure.cameras[1].start_s - exposure.cameras[0].start_s)
    assert abs(np.mean(offsets) - spec.offset_s) < 3 * spec.jitter_s / np.sqrt(20) + 1e-9
    assert 0.3 * spec.jitter_s < np.std(offsets) < 2.0 * spec.jitter_s
    # during a pan the right image is the one of the pan reached at its own, later start: not the left's instant
    (left, right), exposure = exposer.render_pair(_panning(SPEED), 0.0, 0, noise=False)
    later = exposure.cameras[1].start_s
    assert later > 0.5 * spec.offset_s
    assert np.array_equal(left, lab_renderer.render(0, 0.0, 0.0, noise=False))
    assert np.array_equal(right, lab_renderer.render(1, SPEED * later, 0.0, noise=False))
    assert np.abs(right.astype(int) - lab_renderer.render(1, 0.0, 0.0, noise=False).astype(int)).mean() > 2.0
