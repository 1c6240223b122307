"""SimulatedHead: the Head protocol, validation, PTU quantisation, simulated clock, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from saccade_core.head import Head, HeadState, StereoPair
from saccade_sim.head import SimulatedHead
from saccade_sim.render import Renderer
from saccade_sim.rig import Rig
from saccade_sim.scene import Scene


@pytest.fixture()
def head(rig: Rig, lab: Scene, lab_renderer: Renderer) -> SimulatedHead:
    return SimulatedHead(rig, lab, seed=0, renderer=lab_renderer)


def test_is_a_head(head: SimulatedHead) -> None:
    assert isinstance(head, Head)
    assert head.image_size == (640, 480)
    assert head.limits == head.rig.ptu.limits
    assert head.state() == HeadState(0.0, 0.0)
    assert head.ground_truth.scene is head.scene and head.rig.name == "bumblebee_ptu_d46"


@pytest.mark.parametrize(
    ("pan", "tilt", "message"),
    [
        (90.5, 0.0, "pan 90.5 deg is outside"),
        (-91.0, 0.0, "pan -91.0"),
        (0.0, 31.01, "tilt 31.01"),
        (0.0, -47.5, "tilt -47.5"),
        (float("nan"), 0.0, "pan must be finite, got nan"),
        (0.0, float("inf"), "tilt must be finite, got inf"),
        ("10", 0.0, "pan must be a number"),
        (True, 0.0, "pan must be a number"),
    ],
)
def test_move_to_rejects_bad_targets(head: SimulatedHead, pan: float, tilt: float, message: str) -> None:
    head.move_to(5.0, 5.0)
    with pytest.raises(TypeError if "number" in message else ValueError, match=message):
        head.move_to(pan, tilt)
    assert head.state().pan == pytest.approx(5.0, abs=0.0129)  # a rejected command does not move the head


def test_moves_are_quantised_to_ptu_steps(head: SimulatedHead) -> None:
    reached = head.move_to(10.0, -3.3333)
    assert head.steps == (round(10.0 / 0.0129), round(-3.3333 / 0.0129))
    assert reached == head.state()
    assert reached.pan == pytest.approx(head.steps[0] * 0.0129) and reached.tilt == pytest.approx(head.steps[1] * 0.0129)
    assert abs(reached.pan - 10.0) <= 0.0129 / 2 and reached.pan != 10.0
    at_limits = head.move_to(90.0, -47.0)
    assert at_limits.pan <= 90.0 and at_limits.tilt >= -47.0 and 90.0 - at_limits.pan < 0.0129
    from_numpy = head.move_to(np.float64(1.5), np.float32(2.0))  # type: ignore[arg-type]
    assert from_numpy.pan == pytest.approx(1.5, abs=0.0065) and from_numpy.tilt == pytest.approx(2.0, abs=0.0065)


def test_clock_instant_and_speed_limited(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    instant = SimulatedHead(rig, lab, renderer=lab_renderer)
    instant.move_to(40.0, 10.0)
    assert instant.clock == 0.0
    timed = SimulatedHead(rig, lab, renderer=lab_renderer, speed_limited=True)
    timed.move_to(40.0, 10.0)
    reached = timed.state()
    assert timed.clock == pytest.approx(rig.ptu.move_duration((0.0, 0.0), (reached.pan, reached.tilt)))
    assert timed.clock == pytest.approx(reached.pan / 60.0 + 60.0 / 300.0 + rig.ptu.settle_time_s, rel=1e-6)
    before = timed.clock
    timed.move_to(reached.pan, reached.tilt)  # already there: no time passes
    assert timed.clock == before


def test_capture_stamps_state_and_frames(head: SimulatedHead) -> None:
    head.move_to(-20.0, 12.0)
    first = head.capture()
    second = head.capture()
    assert isinstance(first, StereoPair)
    assert first.image_size == (640, 480) and first.left.dtype == np.uint8 and first.right.shape == (480, 640)
    assert first.state == head.state()
    assert first.stamp == 0.0 and second.stamp == pytest.approx(1.0 / head.rig.imaging.frame_rate_hz)
    assert head.frame_index == 2
    assert not np.array_equal(first.left, second.left)  # fresh sensor noise every frame
    assert np.abs(first.left.astype(int) - second.left.astype(int)).mean() < 5.0


def test_same_seed_same_bytes_other_seed_other_noise(rig: Rig, lab: Scene, lab_renderer: Renderer) -> None:
    def run(seed: int) -> list[StereoPair]:
        head = SimulatedHead(rig, lab, seed=seed, renderer=lab_renderer, speed_limited=True)
        pairs = []
        for pan, tilt in ((0.0, 0.0), (20.0, -10.0)):
            head.move_to(pan, tilt)
            pairs.append(head.capture())
        return pairs

    first, again, other = run(1), run(1), run(2)
    for a, b, c in zip(first, again, other, strict=True):
        assert np.array_equal(a.left, b.left) and np.array_equal(a.right, b.right) and a.stamp == b.stamp
        assert not np.array_equal(a.left, c.left)


def test_constructor_validation(rig: Rig, lab: Scene, lab_near: Scene, lab_renderer: Renderer) -> None:
    with pytest.raises(ValueError, match="seed must be an integer >= 0, got -1"):
        SimulatedHead(rig, lab, seed=-1, renderer=lab_renderer)
    with pytest.raises(ValueError, match="renderer was built for another rig or scene"):
        SimulatedHead(rig, lab_near, renderer=lab_renderer)
    with pytest.raises(ValueError, match="tilt 40"):
        SimulatedHead(rig, lab, renderer=lab_renderer, initial_state=(0.0, 40.0))
    assert SimulatedHead(rig, lab, renderer=lab_renderer, initial_state=(12.0, 3.0)).state().pan == pytest.approx(12.0, abs=0.0065)
    assert math.isclose(SimulatedHead(rig, lab, renderer=lab_renderer).clock, 0.0)
