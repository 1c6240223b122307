"""The stream: lost frames (the direct head takes the next one) and stamps that are not the exposure time."""

from __future__ import annotations

import numpy as np
import pytest

from saccade_sim.head import SimulatedHead
from saccade_sim.render import Renderer
from saccade_sim.rig import Rig
from saccade_sim.scene import Scene
from saccade_sim.stream import FrameStream
from saccade_sim.world import load_world, override_world
from saccade_sim.world_specs import FrameDropSpec, StampJitterSpec


def test_a_lost_frame_is_skipped_and_the_clock_moves_on(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    world = override_world(load_world("frame_drops"), {"frame_drops": {"probability": 0.4}})
    head = SimulatedHead(rig, lab, seed=9, world=world, renderer=lab_renderer)
    period = 1.0 / rig.imaging.frame_rate_hz
    stream = FrameStream(world.frame_drops, None, seed=9)
    captures = 30
    for _ in range(captures):
        start_frame, start_clock = head.frame_index, head.clock
        pair = head.capture()
        exposure = head.exposure_of(pair)
        lost = exposure.frame - start_frame
        assert all(stream.pair_dropped(f) for f in range(start_frame, exposure.frame)) and not stream.pair_dropped(exposure.frame)
        assert pair.stamp == pytest.approx(start_clock + lost * period)
        assert head.clock == pytest.approx(start_clock + (lost + 1) * period)
    assert head.frames_lost == head.frame_index - captures
    share = head.frames_lost / head.frame_index
    assert 0.5 < share < 0.8  # a pair is lost when either camera's frame is: 1 - 0.6^2 = 0.64


def test_drop_decisions_are_per_camera_and_seeded() -> None:
    stream = FrameStream(FrameDropSpec(probability=0.25), None, seed=3)
    lost = np.array([[stream.dropped(f, c) for c in (0, 1)] for f in range(4000)])
    assert lost.mean(axis=0) == pytest.approx([0.25, 0.25], abs=0.03)
    assert abs(np.corrcoef(lost[:, 0], lost[:, 1])[0, 1]) < 0.05  # independent cameras
    again = FrameStream(FrameDropSpec(probability=0.25), None, seed=3)
    assert all(again.dropped(f, 0) == lost[f, 0] for f in range(200))
    assert not FrameStream(None, None).dropped(0, 0)


def test_stamps_carry_an_offset_and_jitter(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    world = load_world("stamp_jitter")
    spec = world.stamp_jitter
    assert spec is not None
    head = SimulatedHead(rig, lab, seed=4, world=world, renderer=lab_renderer)
    errors = []
    for _ in range(60):
        pair = head.capture()
        errors.append(pair.stamp - head.exposure_of(pair).start_s)
    assert np.mean(errors) == pytest.approx(spec.offset_s, abs=4 * spec.std_s / np.sqrt(60))
    assert np.std(errors) == pytest.approx(spec.std_s, rel=0.35)
    stream = FrameStream(None, StampJitterSpec(std_s=0.001, offset_s=0.0), seed=1)
    assert stream.stamp(2.0, 5, 0) != stream.stamp(2.0, 5, 1)  # each camera's own stamp
    assert FrameStream(None, None).stamp(2.0, 5, 0) == 2.0
    with pytest.raises(KeyError, match="no exposure recorded"):
        SimulatedHead(rig, lab, world="clean", renderer=lab_renderer).exposure_of(pair)
