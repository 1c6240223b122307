"""The Saccade message <-> SaccadeRecord conversion, both ways, through real CDR serialisation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from saccade_core.saccade_record import KIND_CENTER, KIND_EXPLORE, SaccadeRecord
from saccade_interfaces.msg import CentringSaccade, MotionVector, Saccade
from saccade_ros.messages import saccade_from_message, saccade_states_deg
from saccade_ros.saccade_msg_ros import saccade_msg, set_states_deg

SIZE = (640, 480)
RNG = np.random.default_rng(12)


def _through_cdr(msg: Saccade) -> Saccade:
    back = deserialize_message(serialize_message(msg), Saccade)
    assert isinstance(back, Saccade)
    return back


@pytest.mark.parametrize("kind", [KIND_EXPLORE, KIND_CENTER])
def test_record_survives_message_and_back(kind: int) -> None:
    points = RNG.uniform(-300, 300, (25, 8)).round(2)  # float32 in the message: two decimals survive exactly enough
    record = SaccadeRecord(start=[12.5, -3.25], end=[20.01, 4.5], target=[20.0, 4.5], points=points, stamp=105.25, kind=kind)
    msg = saccade_msg(
        record, SIZE, start_stamp=104.5, command_stamp=104.75, predicted_error=1.5, achieved_error=2.25, success=False, message="lost", frame_id="base"
    )
    got = saccade_from_message(_through_cdr(msg), SIZE)
    r = got.record
    assert r.kind == kind and r.n_samples == 25 and got.n_vectors == 25
    np.testing.assert_allclose(r.start, record.start, atol=1e-12)
    np.testing.assert_allclose(r.end, record.end, atol=1e-12)
    np.testing.assert_allclose(r.target, record.target, atol=1e-12)  # type: ignore[arg-type]
    np.testing.assert_allclose(r.points, record.points, atol=1e-4)  # float32 image coordinates
    assert got.end_stamp == pytest.approx(105.25, abs=1e-9) and r.stamp == got.end_stamp
    assert got.start_stamp == pytest.approx(104.5, abs=1e-9) and got.command_stamp == pytest.approx(104.75, abs=1e-9)
    assert (got.predicted_error, got.achieved_error, got.success, got.message, got.frame_id) == (1.5, 2.25, False, "lost", "base")


def test_unknown_stamps_unobserved_vectors_and_no_image_size() -> None:
    record = SaccadeRecord(start=[0, 0], end=[1, 1], points=np.zeros((2, 8)))
    msg = saccade_msg(record, SIZE)  # no stamps at all: zero in the message
    msg.motion_vectors.append(MotionVector(left_after_x=math.nan))  # a vector not seen after the move
    got = saccade_from_message(_through_cdr(msg), SIZE)
    assert math.isnan(got.start_stamp) and math.isnan(got.end_stamp) and math.isnan(got.command_stamp)
    assert got.n_vectors == 3 and got.record.n_samples == 2  # the unobserved one is left out, but counted
    np.testing.assert_allclose(got.record.points, 0.0, atol=1e-4)  # centred pixels round-trip through image ones
    bare = saccade_from_message(msg)
    assert bare.record.n_samples == 0 and bare.n_vectors == 3


def test_bad_messages_are_refused_naming_the_field() -> None:
    msg = saccade_msg(SaccadeRecord(start=[0, 0], end=[1, 1], points=np.empty((0, 8))), SIZE)
    msg.kind = 7
    with pytest.raises(ValueError, match="kind 7"):
        saccade_from_message(msg)
    msg.kind, msg.reached_pan = Saccade.KIND_EXPLORE, math.nan
    with pytest.raises(ValueError, match="end must be a finite"):
        saccade_from_message(msg)


def test_centring_items_use_the_same_state_conversion() -> None:
    item = CentringSaccade()
    set_states_deg(item, (10.0, -5.0), np.array([11.0, -4.0]))
    assert (item.reached_pan, item.reached_tilt) == (0.0, 0.0)  # reached left as is
    set_states_deg(item, (10.0, -5.0), (11.0, -4.0), (10.9, -4.1))
    assert item.start_pan == pytest.approx(math.radians(10.0)) and item.reached_tilt == pytest.approx(math.radians(-4.1))
    start, target, reached = saccade_states_deg(item)
    assert start == pytest.approx((10.0, -5.0)) and target == pytest.approx((11.0, -4.0)) and reached == pytest.approx((10.9, -4.1))
