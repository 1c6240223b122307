"""The stereo side of :class:`saccade_ros.head_ros.RosHead`: two image topics paired by their stamps, and a capture.

:class:`StereoCapture` subscribes ``stereo/left/image_raw`` and ``stereo/right/image_raw`` (or their
``/compressed`` topics) raw (serialised CDR bytes): pairing reads only the header stamps, and only the
pair a :meth:`StereoCapture.capture` returns is deserialised (any encoding of
:data:`~saccade_ros.messages.IMAGE_ENCODINGS`), so an idle node costs little CPU. See the module
docstring of :mod:`saccade_ros.head_ros` for the pairing tolerance, other clocks and the capture
trigger. Shares the head's condition variable.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections import deque
from collections.abc import Callable

import cv2
import numpy as np
import numpy.typing as npt
from rclpy._rclpy_pybind11 import RMWError
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import Header

from saccade_core.head import HeadError, HeadState, HeadTimeout, ImageHeader, StereoPair
from saccade_core.pairing import StampPairer
from saccade_core.validation import non_negative_number, optional
from saccade_ros.image_transport_ros import TRIGGER_QOS, TRIGGER_TOPIC
from saccade_ros.images_ros import image_publisher_qos
from saccade_ros.messages import cdr_header_stamp, image_from_message

__all__ = ["IMAGE_TRANSPORTS", "StereoCapture"]

IMAGE_TRANSPORTS = {"raw": ("", Image), "compressed": ("/compressed", CompressedImage)}
_SAME_CLOCK_S = 1.0  # a smaller offset of camera stamps from the node clock is transport latency: the same clock
_MIN_IMAGE_SIDE = 16  # px: SIFT finds nothing in less
_RETRIGGER_S = 1.0  # a capture asked for on stereo/trigger that brings no pair this long is asked for again
# the pairing tolerance of triggered pairs while the frame interval is not known yet (three images): one pair answers a
# request, so two cameras exposed on their own clocks pair at once, not after the frames of three requests
_TRIGGERED_TOLERANCE_S = 0.1
_STREAM_WINDOW_S = 2.0  # pairs that came unasked this recently say the camera streams (see StereoCapture._streams)


class StereoCapture:
    """Stereo pairs from two image topics (see the module docstring); ``closed`` says the head is closed (a capture then
    raises :class:`HeadTimeout` at once)."""

    def __init__(
        self,
        node: Node,
        cond: threading.Condition,
        closed: Callable[[], bool],
        *,
        stereo_tolerance: float | None,
        image_reliability: str,
        image_transport: str,
        trigger: bool,
        frame_timeout: float,
        callback_group: CallbackGroup,
    ) -> None:
        if image_transport not in IMAGE_TRANSPORTS:
            raise ValueError(f"image_transport must be one of {sorted(IMAGE_TRANSPORTS)}, got {image_transport!r}")
        optional(non_negative_number, "stereo_tolerance", stereo_tolerance, unit="s")
        self._node, self._cond, self._closed = node, cond, closed
        self._stereo_tolerance = stereo_tolerance
        self._frame_timeout = float(frame_timeout)
        self._pairer: StampPairer[bytes] = StampPairer(tolerance=1e-3)
        self._last_stamp = [math.nan, math.nan]  # per side, to measure the frame interval
        self._intervals: deque[float] = deque(maxlen=32)
        self._offsets: deque[float] = deque(maxlen=64)  # node clock at arrival minus stamp [s]
        self._pair: tuple[bytes, bytes, float] | None = None  # latest complete pair (serialised), its later stamp [s]
        self._capturing = 0  # captures waiting for a pair
        self._unasked: deque[float] = deque(maxlen=8)  # when pairs came while no capture waited (monotonic) [s]
        self._counts = {"left": 0, "right": 0, "pairs": 0, "missing": 0, "asked_again": 0}  # see counts
        self.image_size: tuple[int, int] | None = None  # (width, height) of the last captured pair, px
        self._trigger = node.create_publisher(Header, TRIGGER_TOPIC, TRIGGER_QOS) if trigger else None
        suffix, self._image_class = IMAGE_TRANSPORTS[image_transport]
        self.image_topics = (f"stereo/left/image_raw{suffix}", f"stereo/right/image_raw{suffix}")
        for side, topic in enumerate(self.image_topics):
            node.create_subscription(
                self._image_class,
                topic,
                functools.partial(self._on_image, side=side),
                image_publisher_qos(image_reliability),
                callback_group=callback_group,
                raw=True,
            )

    @property
    def counts(self) -> dict[str, int]:
        """Images received per side, stereo pairs made of them, stream frames missing (gaps in the left stamps of
        a stream: lost on the way or dropped by a full queue; counted only without the trigger, whose exposures
        break the stream's rhythm) and captures asked for again (trigger). Call with the cond held."""
        return dict(self._counts)

    def _on_image(self, raw: bytes, side: int) -> None:
        arrival = self._node.get_clock().now().nanoseconds * 1e-9
        try:
            sec, nanosec = cdr_header_stamp(raw)
        except ValueError as error:
            self._node.get_logger().warning(f"image dropped: {error}", throttle_duration_sec=5.0)
            return
        stamp = sec + 1e-9 * nanosec
        with self._cond:
            self._counts["right" if side else "left"] += 1
            self._offsets.append(arrival - stamp)
            last, self._last_stamp[side] = self._last_stamp[side], stamp
            if side == 0 and stamp > last:
                if self._trigger is None and len(self._intervals) >= 8:  # a stream: a gap of k frame intervals lost k - 1
                    typical = sorted(self._intervals)[len(self._intervals) // 2]
                    self._counts["missing"] += max(round((stamp - last) / typical) - 1, 0) if typical > 0 else 0
                self._intervals.append(stamp - last)
            if self._stereo_tolerance is not None:
                self._pairer.tolerance = self._stereo_tolerance
            elif len(self._intervals) >= 3:
                self._pairer.tolerance = 0.5 * sorted(self._intervals)[len(self._intervals) // 2] * 0.99
            elif self._trigger is not None:
                self._pairer.tolerance = _TRIGGERED_TOLERANCE_S
            pair = self._pairer.add(side, stamp, raw)
            if pair is not None:
                self._counts["pairs"] += 1
                if self._capturing == 0:
                    self._unasked.append(time.monotonic())
                self._pair = (pair[1], pair[2], pair[0])  # the pair's own stamp, not the other side's latest image's
                self._cond.notify_all()

    def _streams(self) -> bool:
        """Whether the camera streams besides answering requests: two pairs or more came while no capture waited in the
        last ``_STREAM_WINDOW_S`` (one such pair is a late answer to a request asked again). Call with the cond held."""
        now = time.monotonic()
        return sum(1 for t in self._unasked if now - t < _STREAM_WINDOW_S) >= 2

    def capture(self, patience: float, latest_state: Callable[[], HeadState | None], wait_state: Callable[[], HeadState]) -> StereoPair:
        """The first stereo pair exposed at or after this call, waiting up to ``patience`` s, with the head's state
        then (``latest_state``, called with the cond held; ``wait_state`` waits for the first one).

        A pair exposed before the call (e.g. during the last move) is never returned: its later stamp,
        moved into the node's clock by the learned offset, must not precede the node clock's time of the call.
        With the trigger and a camera that sends pairs only when asked, a pair that completes after the request
        but is stamped before the call (a camera's stamp jitter) is asked for again at once; a streaming camera's
        such pair is the stream's, exposed before the call, and the next one follows without asking (asked at
        once, each of a loaded machine's late stream pairs would add an exposure). A request that brings no pair
        at all is asked for again after a second.
        """
        now = self._node.get_clock().now()
        start = now.nanoseconds * 1e-9
        if self._trigger is not None:
            self._trigger.publish(Header(stamp=now.to_msg()))
        pairs_when_asked = self._counts["pairs"]
        early: list[float] = []  # how long before the call the pairs that answered were stamped [s]

        def fresh() -> bool:
            if self._pair is None:
                return False
            offset = min(self._offsets) if self._offsets else 0.0
            if abs(offset) < _SAME_CLOCK_S:  # stamped in the node's clock: the stamp itself must not precede the call
                offset = 0.0
            return self._pair[2] + offset >= start

        def answered_early() -> bool:
            return self._trigger is not None and not self._streams() and self._counts["pairs"] > pairs_when_asked and not fresh()

        deadline = time.monotonic() + patience
        with self._cond:
            self._capturing += 1
            try:
                while True:
                    ok = self._cond.wait_for(lambda: fresh() or answered_early() or self._closed(), timeout=min(deadline - time.monotonic(), _RETRIGGER_S))
                    if self._closed():
                        raise HeadTimeout("the node is stopping")
                    ok = fresh()
                    if ok or time.monotonic() >= deadline:
                        break
                    if self._trigger is not None:  # the request or its pair was lost, or the pair stamped before the call: ask again
                        if answered_early():
                            assert self._pair is not None
                            early.append(start - self._pair[2])
                        self._counts["asked_again"] += 1
                        pairs_when_asked = self._counts["pairs"]
                        self._trigger.publish(Header(stamp=self._node.get_clock().now().to_msg()))
            finally:
                self._capturing -= 1
            if not ok:
                asked = f" (asked on {TRIGGER_TOPIC})" if self._trigger is not None else ""
                stamped = ""
                if early:
                    span = f"{1e3 * min(early):.1f}-{1e3 * max(early):.1f} ms"
                    stamped = f"; {len(early)} pairs came stamped {span} before the request (do the camera's stamps precede its exposures?)"
                raise HeadTimeout(f"no stereo pair with matching stamps on {' | '.join(self.image_topics)}{asked} within {self._frame_timeout} s{stamped}")
            assert self._pair is not None
            left_raw, right_raw, stamp = self._pair
            state = latest_state()
        if state is None:
            state = wait_state()
        (left, left_header), (right, right_header) = (_mono(raw, side, self._image_class) for raw, side in ((left_raw, "left"), (right_raw, "right")))
        if left.shape != right.shape:
            raise HeadError(f"the stereo pair's images differ in size: left {left.shape[1]}x{left.shape[0]}, right {right.shape[1]}x{right.shape[0]} px")
        self.image_size = (int(left.shape[1]), int(left.shape[0]))
        return StereoPair(left, right, stamp, state, (left_header, right_header))


def _mono(raw: bytes, side: str, message_class: type = Image) -> tuple[npt.NDArray[np.uint8], ImageHeader]:
    """The grey pixels and the header of a serialised ``Image`` (any supported encoding) or ``CompressedImage``;
    :class:`HeadError` naming what cannot be used."""
    type_name = f"sensor_msgs/msg/{message_class.__name__}"
    try:
        msg = deserialize_message(raw, message_class)
    except RMWError as error:  # bytes that are no Image (a hostile or broken publisher)
        raise HeadError(f"the {side} image does not deserialise as sensor_msgs/{message_class.__name__} ({len(raw)} bytes): {error}") from error
    try:
        image = image_from_message(msg, type_name)
    except ValueError as error:
        raise HeadError(f"the {side} image cannot be used: {error}") from error
    if min(image.shape[:2]) < _MIN_IMAGE_SIDE:
        raise HeadError(f"the {side} image of {image.shape[1]}x{image.shape[0]} px is too small to find features in")
    header = ImageHeader(str(msg.header.frame_id), int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
    return np.ascontiguousarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image), header
