"""When a triggered capture asks the camera again: fed images in one process (a real rclpy node, its trigger publisher
counted), so which pair comes when is exact."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.context import Context
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image

from saccade_core.head import HeadState
from saccade_ros.stereo_capture_ros import StereoCapture

pytestmark = pytest.mark.ros


@pytest.fixture
def capture(ros_domain_id: int) -> Iterator[StereoCapture]:
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    node = rclpy.create_node("capture_test", context=context)
    stereo = StereoCapture(
        node,
        threading.Condition(),
        lambda: False,
        stereo_tolerance=1e-3,
        image_reliability="reliable",
        image_transport="raw",
        trigger=True,
        frame_timeout=5.0,
        callback_group=ReentrantCallbackGroup(),
    )
    try:
        yield stereo
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _feed(capture: StereoCapture, stamp_s: float) -> None:
    """A stereo pair stamped ``stamp_s`` (node clock) arriving now."""
    msg = Image(height=16, width=16, encoding="mono8", step=16, data=np.zeros(256, np.uint8).tobytes())
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int(round((stamp_s % 1.0) * 1e9)) % 1_000_000_000
    raw = serialize_message(msg)
    for side in (0, 1):
        capture._on_image(raw, side)


def _now(capture: StereoCapture) -> float:
    return capture._node.get_clock().now().nanoseconds * 1e-9


def _capture_with(capture: StereoCapture, answers: list[float]) -> tuple[float, int]:
    """Start a capture, then feed a pair stamped ``start + a`` for each ``a`` (0.05 s apart); its stamp and the
    captures asked again."""
    result: list[float] = []
    before = capture.counts["asked_again"]
    start = _now(capture)
    worker = threading.Thread(target=lambda: result.append(capture.capture(5.0, lambda: HeadState(0.0, 0.0), lambda: HeadState(0.0, 0.0)).stamp))
    worker.start()
    for offset in answers:
        time.sleep(0.05)
        _feed(capture, start + offset)
    worker.join(timeout=10.0)
    assert result, "the capture never returned"
    return result[0] - start, capture.counts["asked_again"] - before


def test_a_camera_that_answers_only_requests_is_asked_again_at_once_for_a_pair_stamped_before_the_call(capture: StereoCapture) -> None:
    stamp, again = _capture_with(capture, [-0.004, 0.06])  # the first answer stamped 4 ms before the call
    assert stamp == pytest.approx(0.06, abs=1e-6) and again == 1


def test_a_streaming_cameras_pair_stamped_before_the_call_is_passed_over_without_asking_again(capture: StereoCapture) -> None:
    for k in range(3):  # the stream: pairs that no capture asked for
        _feed(capture, _now(capture) - 0.01 * k)
        time.sleep(0.02)
    stamp, again = _capture_with(capture, [-0.004, 0.06])  # the stream's pair in flight, then the next one
    assert stamp == pytest.approx(0.06, abs=1e-6) and again == 0
