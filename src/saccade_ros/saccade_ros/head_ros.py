"""The :class:`~saccade_core.head.Head` seam over the live ROS 2 graph.

:class:`RosHead` commands the PTU on ``ptu/cmd`` (``sensor_msgs/JointState``, radians), follows
``joint_states`` and the latched ``ptu/moving`` and ``ptu/limits`` of the driver node, and pairs
``stereo/left/image_raw`` with ``stereo/right/image_raw`` by their stamps. The images are
subscribed raw (serialised CDR bytes): pairing reads only the header stamps, and only the pair a
:meth:`RosHead.capture` returns is deserialised (any encoding of
:data:`~saccade_ros.messages.IMAGE_ENCODINGS`), so an idle node costs little CPU.

Any camera driver: left and right may be stamped separately (two USB cameras, each stamping its own
frames): a pair is the two images whose stamps lie within ``stereo_tolerance`` s, by default half
the frame interval measured on the stream. Stamps may come from another clock (hardware time
stamps): the offset of the camera's clock from the node's is learned from the arrivals (the
smallest arrival-minus-stamp of recent images), and a capture takes the first pair exposed after
the call in the node's clock.

Slow links: ``image_transport="compressed"`` subscribes ``.../image_raw/compressed`` (PNG or JPEG,
``sensor_msgs/CompressedImage``) instead of the raw images, and ``trigger=True`` makes each capture
ask the camera for a pair on ``stereo/trigger`` (``std_msgs/Header``, stamped when asked; sent again
every ``_RETRIGGER_S`` while none comes) for a camera node in ``capture_mode`` ``on_request`` (one
pair crosses the link per capture) or ``stream_and_request`` (no wait for the stream's next frame).

Limits: the driver publishes what the unit reported (``saccade_interfaces/HeadLimits``, latched);
:attr:`RosHead.limits` waits for it and narrows it to ``narrow_pan``/``narrow_tilt`` when given. A
head given explicit ``limits`` (or a driver that publishes none, with the narrowing and the
resolution given) uses those. Its blocking
calls (:meth:`RosHead.move_to`, :meth:`RosHead.capture`) wait on condition variables that the
subscription callbacks signal, so the node must be spun by a multi-threaded executor and the
blocking calls made from another callback (an action or service) or thread. Units: degrees at
this interface, radians on the wire (the conversion: :func:`saccade_ros.messages.pan_tilt_rad` and ``pan_tilt_deg``).
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections import deque
from collections.abc import Sequence

import cv2
import numpy as np
import numpy.typing as npt
from rclpy._rclpy_pybind11 import RMWError
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CompressedImage, Image, JointState
from std_msgs.msg import Bool, Header

from saccade_core.head import HeadError, HeadLimits, HeadState, HeadTimeout, StereoPair
from saccade_core.pairing import StampPairer
from saccade_core.validation import finite_number
from saccade_interfaces.msg import HeadLimits as HeadLimitsMsg
from saccade_ros.endpoints import LATCHED, RELIABLE, EndpointTable, publishes, subscribes
from saccade_ros.image_transport_ros import TRIGGER_QOS, TRIGGER_TOPIC
from saccade_ros.images_ros import image_publisher_qos
from saccade_ros.joint_states_ros import joint_state_command
from saccade_ros.limits_ros import head_limits_from_message
from saccade_ros.messages import cdr_header_stamp, image_from_message, joint_positions_deg, pan_tilt_rad

__all__ = ["HEAD_ENDPOINTS", "HeadError", "HeadTimeout", "RosHead"]

_LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
_IMAGE_READER = "keep last 5, volatile; reliable (image_reliability: best_effort)"

HEAD_ENDPOINTS: EndpointTable = (
    publishes("ptu/cmd", "sensor_msgs/msg/JointState", RELIABLE.format(depth=1), "each move's target [pan, tilt], rad (REP 103)"),
    publishes(TRIGGER_TOPIC, "std_msgs/msg/Header", RELIABLE.format(depth=1), "asks the camera for the pair to capture",
              "capture_trigger true"),
    subscribes("joint_states", "sensor_msgs/msg/JointState", RELIABLE.format(depth=10), "the head's measured state, rad"),
    subscribes("ptu/moving", "std_msgs/msg/Bool", LATCHED, "the driver's motion flag (false: motion done)"),
    subscribes("ptu/arrived", "std_msgs/msg/Header", LATCHED, "when the latest move ended (the driver's clock)"),
    subscribes("ptu/limits", "saccade_interfaces/msg/HeadLimits", LATCHED, "the unit's limits and step, read from it by the driver"),
    subscribes("stereo/left/image_raw", "sensor_msgs/msg/Image", _IMAGE_READER, "left images, paired with the right by stamp",
               "image_transport raw"),
    subscribes("stereo/right/image_raw", "sensor_msgs/msg/Image", _IMAGE_READER, "right images", "image_transport raw"),
    subscribes("stereo/left/image_raw/compressed", "sensor_msgs/msg/CompressedImage", _IMAGE_READER, "left images, PNG or JPEG",
               "image_transport compressed"),
    subscribes("stereo/right/image_raw/compressed", "sensor_msgs/msg/CompressedImage", _IMAGE_READER, "right images, PNG or JPEG",
               "image_transport compressed"),
)  # fmt: skip
"""The endpoints of :class:`RosHead`, shared by the learner and the controller (``saccade_ros.endpoints``)."""
_SAME_CLOCK_S = 1.0  # a smaller offset of camera stamps from the node clock is transport latency: the same clock
_MIN_IMAGE_SIDE = 16  # px: SIFT finds nothing in less
_RESEND_AFTER_S = 1.0  # a move that shows no motion this long after its command is sent again (same target)
_MAX_RESENDS = 3
_MAX_STATE_AGE_S = 0.05  # a joint state measured longer ago than this (by its stamp) counts as measured this long ago
_STARTUP_S = 15.0  # a node just started may wait this long (from its creation) for the driver's and camera's first data
_RETRIGGER_S = 1.0  # a capture asked for on stereo/trigger that brings no pair this long is asked for again
IMAGE_TRANSPORTS = {"raw": ("", Image), "compressed": ("/compressed", CompressedImage)}


class RosHead:
    """A stereo pan-tilt head reached through topics (implements :class:`saccade_core.head.Head`).

    Parameters
    ----------
    node:
        The node that owns the subscriptions and the publisher.
    limits:
        Reachable states [deg]; targets outside them are refused before anything is sent. ``None``
        (default): the unit's, from ``ptu/limits``, narrowed to ``narrow_pan``/``narrow_tilt``.
    narrow_pan, narrow_tilt:
        ``(min, max)`` [deg] to keep the head within, inside the unit's limits (``None``: the unit's).
    resolution:
        The unit's step [deg] (``None``: from ``ptu/limits``, the coarser axis).
    stereo_tolerance:
        Largest stamp difference of a left and a right image that make a pair [s]; ``None``: half
        the frame interval measured on the stream (1 ms until measured).
    joint_names:
        ``(pan, tilt)`` joint names in ``joint_states`` and ``ptu/cmd``.
    settle_time:
        The state must stay within ``tolerance`` of the target this long [s] to count as settled,
        counted from when the driver measured it there: its ``joint_states`` stamp when the driver
        shares the node's clock (the smallest recent arrival-minus-stamp is under a second), else the
        stamp moved by that smallest lag (never earlier than measured); at most
        50 ms before the arrival, which bounds the error of a clock a little behind. A driver that
        publishes ``ptu/arrived`` (the move's end by the unit's motion profile, confirmed by the sample
        after it) moves that start back to the end it reports for this move, placed by its distance
        from the ``joint_states`` stamp (one clock: no offset to learn) and never before the command.
    tolerance:
        Distance from the target that counts as reached [deg] (default: two PTU steps).
    move_timeout, frame_timeout:
        How long a move may take to settle, and a fresh stereo pair to arrive [s].
    image_reliability:
        ``"reliable"`` (default: every pair of a reliable camera arrives) or ``"best_effort"`` (needed
        for a best-effort camera driver), with otherwise sensor-data QoS.
    image_transport:
        ``"raw"`` (``sensor_msgs/Image``) or ``"compressed"`` (``.../compressed``, ``CompressedImage``).
    trigger:
        Ask the camera for each captured pair on ``stereo/trigger`` (see the module docstring).
    """

    def __init__(
        self,
        node: Node,
        limits: HeadLimits | None = None,
        *,
        narrow_pan: tuple[float, float] | None = None,
        narrow_tilt: tuple[float, float] | None = None,
        resolution: float | None = None,
        stereo_tolerance: float | None = None,
        joint_names: Sequence[str] = ("ptu_pan", "ptu_tilt"),
        settle_time: float = 0.1,
        tolerance: float | None = None,
        move_timeout: float = 15.0,
        frame_timeout: float = 5.0,
        image_reliability: str = "reliable",
        image_transport: str = "raw",
        trigger: bool = False,
    ) -> None:
        if len(joint_names) != 2:
            raise ValueError(f"joint_names must be (pan, tilt), got {list(joint_names)!r}")
        if image_transport not in IMAGE_TRANSPORTS:
            raise ValueError(f"image_transport must be one of {sorted(IMAGE_TRANSPORTS)}, got {image_transport!r}")
        self._node = node
        self._limits = limits
        for name, pair in (("narrow_pan", narrow_pan), ("narrow_tilt", narrow_tilt)):
            if pair is not None and not (len(pair) == 2 and math.isfinite(pair[0]) and math.isfinite(pair[1]) and pair[0] < pair[1]):
                raise ValueError(f"{name} must be (min, max) with min < max, got {pair!r}")
        if resolution is not None and not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be > 0 deg, got {resolution!r}")
        if stereo_tolerance is not None and not (math.isfinite(stereo_tolerance) and stereo_tolerance >= 0):
            raise ValueError(f"stereo_tolerance must be >= 0 s, got {stereo_tolerance!r}")
        self._narrow = (narrow_pan, narrow_tilt)
        self._resolution = resolution
        self._unit_limits: HeadLimits | None = None
        self._names = (str(joint_names[0]), str(joint_names[1]))
        self._settle = float(settle_time)
        self._tolerance_arg = tolerance
        self._stereo_tolerance = stereo_tolerance
        self._move_timeout = float(move_timeout)
        self._frame_timeout = float(frame_timeout)
        self._created = time.monotonic()
        self._cond = threading.Condition()
        self.last_command_stamp = float("nan")  # ROS time of the latest move command [s]
        self._closed = False
        self._state: HeadState | None = None
        self._state_time = 0.0  # monotonic time of the latest joint state
        self._state_measured = 0.0  # ... and when it was measured, in monotonic time (see settle_time)
        self._state_lags: deque[float] = deque(maxlen=64)  # node clock at arrival minus stamp of joint_states [s]
        self._state_stamp = -math.inf  # the latest joint_states stamp, in the driver's clock [s]
        self._arrived_stamp = -math.inf  # the latest ptu/arrived stamp (a move's end), in the driver's clock [s]
        self._moving = False
        self._pairer: StampPairer[bytes] = StampPairer(tolerance=1e-3)
        self._last_stamp = [math.nan, math.nan]  # per side, to measure the frame interval
        self._intervals: deque[float] = deque(maxlen=32)
        self._offsets: deque[float] = deque(maxlen=64)  # node clock at arrival minus stamp [s]
        self._pair: tuple[bytes, bytes, float] | None = None  # latest complete pair (serialised), its later stamp [s]
        self._counts = {"left": 0, "right": 0, "pairs": 0, "missing": 0, "asked_again": 0}  # see image_counts
        self._image_size: tuple[int, int] | None = None
        self._trigger = node.create_publisher(Header, TRIGGER_TOPIC, TRIGGER_QOS) if trigger else None
        group = ReentrantCallbackGroup()
        self._cmd = node.create_publisher(JointState, "ptu/cmd", 1)
        node.create_subscription(JointState, "joint_states", self._on_joint_state, 10, callback_group=group)
        node.create_subscription(Bool, "ptu/moving", self._on_moving, _LATCHED, callback_group=group)
        node.create_subscription(Header, "ptu/arrived", self._on_arrived, _LATCHED, callback_group=group)
        node.create_subscription(HeadLimitsMsg, "ptu/limits", self._on_limits, _LATCHED, callback_group=group)
        suffix, self._image_class = IMAGE_TRANSPORTS[image_transport]
        self.image_topics = (f"stereo/left/image_raw{suffix}", f"stereo/right/image_raw{suffix}")
        for side, topic in enumerate(self.image_topics):
            node.create_subscription(self._image_class, topic, functools.partial(self._on_image, side=side),
                                     image_publisher_qos(image_reliability), callback_group=group, raw=True)  # fmt: skip

    # --- callbacks ----------------------------------------------------------------------------

    def close(self) -> None:
        """End every wait: a move or capture in progress (or called later) raises :class:`HeadTimeout` at once."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def _check_open(self) -> None:
        if self._closed:
            raise HeadTimeout("the node is stopping")

    def _on_joint_state(self, msg: JointState) -> None:
        position = joint_positions_deg(msg, self._names)
        if position is None:
            return
        state = HeadState(*position)
        arrival = self._node.get_clock().now().nanoseconds * 1e-9
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        lag = arrival - stamp
        with self._cond:
            self._state_stamp = stamp
            self._state_lags.append(lag)
            now = time.monotonic()
            # how long ago it was measured: by its stamp when the driver shares our clock (the smallest recent lag
            # is under a second: latency), else the lag beyond the smallest (clock offset + least latency); capped
            least = min(self._state_lags)
            age = min(max(lag - (0.0 if 0.0 <= least < _SAME_CLOCK_S else least), 0.0), _MAX_STATE_AGE_S)
            self._state, self._state_time, self._state_measured = state, now, now - age
            self._cond.notify_all()

    def _on_moving(self, msg: Bool) -> None:
        with self._cond:
            self._moving = bool(msg.data)
            self._cond.notify_all()

    def _on_arrived(self, msg: Header) -> None:
        with self._cond:
            self._arrived_stamp = msg.stamp.sec + 1e-9 * msg.stamp.nanosec
            self._cond.notify_all()

    def _at_target_since(self, origin_stamp: float, commanded: float) -> float:
        """When the head was last measured reaching the target (monotonic): the move's end the driver reported
        for this move (a ``ptu/arrived`` newer than the last joint state before the command) if earlier."""
        since = min(self._state_measured, time.monotonic())
        if self._arrived_stamp > origin_stamp:
            ended = self._state_measured - (self._state_stamp - self._arrived_stamp)  # its distance in the driver's clock
            since = min(since, max(ended, commanded))
        return since

    def _on_limits(self, msg: HeadLimitsMsg) -> None:
        try:
            unit = head_limits_from_message(msg)
        except ValueError as error:
            self._node.get_logger().warning(f"ptu/limits ignored: {error}")
            return
        with self._cond:
            self._unit_limits = unit
            self._cond.notify_all()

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
            pair = self._pairer.add(side, stamp, raw)
            if pair is not None:
                self._counts["pairs"] += 1
                self._pair = (pair[1], pair[2], pair[0])  # the pair's own stamp, not the other side's latest image's
                self._cond.notify_all()

    # --- the Head interface --------------------------------------------------------------------

    @property
    def limits(self) -> HeadLimits:
        """Pan/tilt limits and resolution [deg] (waits up to ``frame_timeout`` for the unit's ``ptu/limits``)."""
        if self._limits is None:
            self._limits = self._resolve_limits()
        return self._limits

    def _resolve_limits(self) -> HeadLimits:
        narrow_pan, narrow_tilt = self._narrow
        with self._cond:
            self._cond.wait_for(lambda: self._unit_limits is not None or self._closed, timeout=self._patience())
            self._check_open()
            unit = self._unit_limits
        if unit is None:
            if narrow_pan is None or narrow_tilt is None or self._resolution is None:
                raise HeadTimeout(f"no ptu/limits from the PTU driver within {self._frame_timeout} s; with a driver that "
                                  "publishes none, give the pan and tilt limits and the resolution")  # fmt: skip
            return HeadLimits(narrow_pan[0], narrow_pan[1], narrow_tilt[0], narrow_tilt[1], self._resolution)
        pan = (max(unit.pan_min, narrow_pan[0]), min(unit.pan_max, narrow_pan[1])) if narrow_pan else (unit.pan_min, unit.pan_max)
        tilt = (max(unit.tilt_min, narrow_tilt[0]), min(unit.tilt_max, narrow_tilt[1])) if narrow_tilt else (unit.tilt_min, unit.tilt_max)
        if not (pan[0] < pan[1] and tilt[0] < tilt[1]):
            raise ValueError(f"the narrowing pan {narrow_pan}, tilt {narrow_tilt} deg leaves nothing of the unit's limits "
                             f"pan [{unit.pan_min:.3f}, {unit.pan_max:.3f}], tilt [{unit.tilt_min:.3f}, {unit.tilt_max:.3f}] deg")  # fmt: skip
        return HeadLimits(pan[0], pan[1], tilt[0], tilt[1], self._resolution or unit.resolution)

    @property
    def image_counts(self) -> dict[str, int]:
        """Images received per side, stereo pairs made of them, stream frames missing (gaps in the left stamps of
        a stream: lost on the way or dropped by a full queue; counted only without ``trigger``, whose exposures
        break the stream's rhythm) and captures asked for again (``trigger``)."""
        with self._cond:
            return dict(self._counts)

    def _patience(self) -> float:
        """How long a wait for data may take: ``frame_timeout``, longer in the node's first seconds (its discovery of the
        driver and camera may still be under way when the first request arrives, e.g. right after a restart)."""
        return max(self._frame_timeout, self._created + _STARTUP_S - time.monotonic())

    @property
    def _tolerance(self) -> float:
        return float(self._tolerance_arg) if self._tolerance_arg is not None else 2.0 * self.limits.resolution

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the camera images (waits for the first pair)."""
        if self._image_size is None:
            self.capture()
        assert self._image_size is not None
        return self._image_size

    @property
    def silence_s(self) -> float:
        """Seconds since the latest ``joint_states`` (infinite before the first): a dead driver shows here."""
        return time.monotonic() - self._state_time if self._state is not None else math.inf

    def state(self) -> HeadState:
        """The latest measured state [deg] (waits for the first ``joint_states``)."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._state is not None or self._closed, timeout=self._patience()):
                raise HeadTimeout(f"no joint_states with joints {list(self._names)} within {self._frame_timeout} s")
            self._check_open()
            assert self._state is not None
            return self._state

    def move_to(self, pan: float, tilt: float) -> HeadState:
        """Command ``(pan, tilt)`` [deg] and block until the state has settled there; return it."""
        pan, tilt = finite_number("pan target", pan), finite_number("tilt target", tilt)
        if not self.limits.contains(pan, tilt):
            raise ValueError(f"target (pan {pan:.4f}, tilt {tilt:.4f}) deg lies outside the limits {self.limits}")
        command = joint_state_command(*pan_tilt_rad((pan, tilt)), self._names)
        commanded = self._node.get_clock().now()
        command.header.stamp = commanded.to_msg()  # when it was commanded: bags and observers use it
        with self._cond:
            origin, origin_stamp = self._state, self._state_stamp
        commanded_at = time.monotonic()
        self._cmd.publish(command)
        self.last_command_stamp = commanded.nanoseconds * 1e-9
        deadline = time.monotonic() + self._move_timeout
        sent_at, resent = commanded_at, 0  # the latest send (again after a resend)
        since: float | None = None
        with self._cond:
            while True:
                self._check_open()
                now = time.monotonic()
                s = self._state
                near = s is not None and abs(s.pan - pan) <= self._tolerance and abs(s.tilt - tilt) <= self._tolerance
                if not near and not self._moving and now - sent_at >= _RESEND_AFTER_S and resent < _MAX_RESENDS and (
                        s is None or origin is None or max(abs(s.pan - origin.pan), abs(s.tilt - origin.tilt)) <= self._tolerance):
                    # the move is not happening (a driver restarted, its command lost): send it again, same target
                    resent += 1
                    self._node.get_logger().warning(f"no motion {now - sent_at:.1f} s after the command to (pan {pan:.4f}, "
                                                    f"tilt {tilt:.4f}) deg: sending it again ({resent}/{_MAX_RESENDS})")  # fmt: skip
                    self._cmd.publish(command)
                    sent_at = now
                # settled counts from when the driver measured the head there (or says the move ended), not from when
                # that reached us
                if near and not self._moving:
                    at = self._at_target_since(origin_stamp, commanded_at)
                    since = at if since is None else min(since, at)
                else:
                    since = None
                if since is not None and now - since >= self._settle:
                    assert s is not None
                    return s
                if now >= deadline:
                    raise HeadTimeout(f"PTU did not settle at (pan {pan:.4f}, tilt {tilt:.4f}) deg within "
                                      f"{self._move_timeout} s; last state {s}, moving={self._moving}")  # fmt: skip
                wake = since + self._settle if since is not None else now + 0.02  # to the end of the settling, exactly
                self._cond.wait(timeout=max(min(wake, deadline) - now, 0.0))

    def capture(self) -> StereoPair:
        """The first stereo pair exposed at or after this call (see the module docstring for the pairing).

        A pair exposed before the call (e.g. during the last move) is never returned: its later stamp,
        moved into the node's clock by the learned offset, must not precede the node clock's time of the call.
        """
        now = self._node.get_clock().now()
        start = now.nanoseconds * 1e-9
        if self._trigger is not None:
            self._trigger.publish(Header(stamp=now.to_msg()))

        def fresh() -> bool:
            if self._pair is None:
                return False
            offset = min(self._offsets) if self._offsets else 0.0
            if abs(offset) < _SAME_CLOCK_S:  # stamped in the node's clock: the stamp itself must not precede the call
                offset = 0.0
            return self._pair[2] + offset >= start

        deadline = time.monotonic() + self._patience()
        with self._cond:
            while True:
                ok = self._cond.wait_for(lambda: fresh() or self._closed, timeout=min(deadline - time.monotonic(), _RETRIGGER_S))
                self._check_open()
                if ok or time.monotonic() >= deadline:
                    break
                if self._trigger is not None:  # the request or its pair was lost: ask again
                    self._counts["asked_again"] += 1
                    self._trigger.publish(Header(stamp=self._node.get_clock().now().to_msg()))
            if not ok:
                asked = f" (asked on {TRIGGER_TOPIC})" if self._trigger is not None else ""
                raise HeadTimeout(f"no stereo pair with matching stamps on {' | '.join(self.image_topics)}{asked} "
                                  f"within {self._frame_timeout} s")  # fmt: skip
            assert self._pair is not None
            left_raw, right_raw, stamp = self._pair
            state = self._state
        if state is None:
            state = self.state()
        left, right = (_mono(raw, side, self._image_class) for raw, side in ((left_raw, "left"), (right_raw, "right")))
        if left.shape != right.shape:
            raise HeadError(f"the stereo pair's images differ in size: left {left.shape[1]}x{left.shape[0]}, right "
                            f"{right.shape[1]}x{right.shape[0]} px")  # fmt: skip
        self._image_size = (int(left.shape[1]), int(left.shape[0]))
        return StereoPair(left, right, stamp, state)


def _mono(raw: bytes, side: str, message_class: type = Image) -> npt.NDArray[np.uint8]:
    """The grey pixels of a serialised ``Image`` (any supported encoding) or ``CompressedImage``; :class:`HeadError`
    naming what cannot be used."""
    type_name = f"sensor_msgs/msg/{message_class.__name__}"
    try:
        msg = deserialize_message(raw, message_class)
    except RMWError as error:  # bytes that are no Image (a hostile or broken publisher)
        raise HeadError(f"the {side} image does not deserialise as sensor_msgs/{message_class.__name__} ({len(raw)} bytes): "
                        f"{error}") from error
    try:
        image = image_from_message(msg, type_name)
    except ValueError as error:
        raise HeadError(f"the {side} image cannot be used: {error}") from error
    if min(image.shape[:2]) < _MIN_IMAGE_SIDE:
        raise HeadError(f"the {side} image of {image.shape[1]}x{image.shape[0]} px is too small to find features in")
    return np.ascontiguousarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image)
