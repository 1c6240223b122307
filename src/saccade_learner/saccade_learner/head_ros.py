"""The :class:`~saccade_learner.head.Head` seam over the live ROS 2 graph.

:class:`RosHead` commands the PTU on ``ptu/cmd`` (``sensor_msgs/JointState``, radians), follows
``joint_states`` and the latched ``ptu/moving`` of the driver node, and pairs
``stereo/left/image_raw`` with ``stereo/right/image_raw`` by their identical stamps. The images are
subscribed raw (serialised CDR bytes): pairing reads only the header stamps, and only the pair a
:meth:`RosHead.capture` returns is deserialised, so an idle node costs little CPU. Its blocking
calls (:meth:`RosHead.move_to`, :meth:`RosHead.capture`) wait on condition variables that the
subscription callbacks signal, so the node must be spun by a multi-threaded executor and the
blocking calls made from another callback (an action or service) or thread. Units: degrees at
this interface, radians on the wire (the conversion lives in ``saccade_ptu_driver.joint_state_ros``).
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from collections.abc import Sequence

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Bool

from saccade_learner.head import HeadLimits, HeadState, StereoPair
from saccade_ptu_driver.joint_state_ros import joint_state_command
from saccade_stereo_camera.image_conversion_ros import cdr_header_stamp, image_publisher_qos, msg_to_image

__all__ = ["HeadTimeout", "RosHead"]

_LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class HeadTimeout(TimeoutError):
    """The PTU did not settle, or no fresh stereo pair arrived, within the allowed time."""


class RosHead:
    """A stereo pan-tilt head reached through topics (implements :class:`saccade_learner.head.Head`).

    Parameters
    ----------
    node:
        The node that owns the subscriptions and the publisher.
    limits:
        Reachable states [deg]; targets outside them are refused before anything is sent.
    joint_names:
        ``(pan, tilt)`` joint names in ``joint_states`` and ``ptu/cmd``.
    settle_time:
        The state must stay within ``tolerance`` of the target this long [s] to count as settled.
    tolerance:
        Distance from the target that counts as reached [deg] (default: two PTU steps).
    move_timeout, frame_timeout:
        How long a move may take to settle, and a fresh stereo pair to arrive [s].
    image_reliability:
        ``"reliable"`` (default: every pair of a reliable camera arrives) or ``"best_effort"`` (needed
        for a best-effort camera driver), with otherwise sensor-data QoS.
    """

    def __init__(
        self,
        node: Node,
        limits: HeadLimits,
        *,
        joint_names: Sequence[str] = ("ptu_pan", "ptu_tilt"),
        settle_time: float = 0.1,
        tolerance: float | None = None,
        move_timeout: float = 15.0,
        frame_timeout: float = 5.0,
        image_reliability: str = "reliable",
    ) -> None:
        if len(joint_names) != 2:
            raise ValueError(f"joint_names must be (pan, tilt), got {list(joint_names)!r}")
        self._node = node
        self._limits = limits
        self._names = (str(joint_names[0]), str(joint_names[1]))
        self._settle = float(settle_time)
        self._tolerance = float(tolerance) if tolerance is not None else 2.0 * limits.resolution
        self._move_timeout = float(move_timeout)
        self._frame_timeout = float(frame_timeout)
        self._cond = threading.Condition()
        self.last_command_stamp = float("nan")  # ROS time of the latest move command [s]
        self._closed = False
        self._state: HeadState | None = None
        self._state_time = 0.0  # monotonic time of the latest joint state
        self._moving = False
        self._left: OrderedDict[tuple[int, int], bytes] = OrderedDict()  # serialised images by stamp
        self._right: OrderedDict[tuple[int, int], bytes] = OrderedDict()
        self._pair: tuple[bytes, bytes, float] | None = None  # latest complete pair (serialised) and its stamp [s]
        self._image_size: tuple[int, int] | None = None
        group = ReentrantCallbackGroup()
        self._cmd = node.create_publisher(JointState, "ptu/cmd", 1)
        node.create_subscription(JointState, "joint_states", self._on_joint_state, 10, callback_group=group)
        node.create_subscription(Bool, "ptu/moving", self._on_moving, _LATCHED, callback_group=group)
        for topic, side in (("stereo/left/image_raw", self._left), ("stereo/right/image_raw", self._right)):
            node.create_subscription(Image, topic, lambda m, s=side: self._on_image(m, s), image_publisher_qos(image_reliability),
                                     callback_group=group, raw=True)  # fmt: skip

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
        positions = dict(zip(msg.name, msg.position, strict=False))
        if self._names[0] not in positions or self._names[1] not in positions:
            return
        state = HeadState(math.degrees(positions[self._names[0]]), math.degrees(positions[self._names[1]]))
        with self._cond:
            self._state, self._state_time = state, time.monotonic()
            self._cond.notify_all()

    def _on_moving(self, msg: Bool) -> None:
        with self._cond:
            self._moving = bool(msg.data)
            self._cond.notify_all()

    def _on_image(self, raw: bytes, side: OrderedDict[tuple[int, int], bytes]) -> None:
        try:
            key = cdr_header_stamp(raw)
        except ValueError as error:
            self._node.get_logger().warning(f"image dropped: {error}", throttle_duration_sec=5.0)
            return
        with self._cond:
            side[key] = raw
            while len(side) > 8:
                side.popitem(last=False)
            if key in self._left and key in self._right:
                self._pair = (self._left.pop(key), self._right.pop(key), key[0] + 1e-9 * key[1])
                self._cond.notify_all()

    # --- the Head interface --------------------------------------------------------------------

    @property
    def limits(self) -> HeadLimits:
        """Pan/tilt limits and resolution [deg]."""
        return self._limits

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the camera images (waits for the first pair)."""
        if self._image_size is None:
            self.capture()
        assert self._image_size is not None
        return self._image_size

    def state(self) -> HeadState:
        """The latest measured state [deg] (waits for the first ``joint_states``)."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._state is not None or self._closed, timeout=self._frame_timeout):
                raise HeadTimeout(f"no joint_states with joints {list(self._names)} within {self._frame_timeout} s")
            self._check_open()
            assert self._state is not None
            return self._state

    def move_to(self, pan: float, tilt: float) -> HeadState:
        """Command ``(pan, tilt)`` [deg] and block until the state has settled there; return it."""
        for name, value in (("pan", pan), ("tilt", tilt)):
            if not math.isfinite(value):
                raise ValueError(f"{name} target must be finite, got {value!r}")
        if not self._limits.contains(pan, tilt):
            raise ValueError(f"target (pan {pan:.4f}, tilt {tilt:.4f}) deg lies outside the limits {self._limits}")
        command = joint_state_command(math.radians(pan), math.radians(tilt), self._names)
        now = self._node.get_clock().now()
        command.header.stamp = now.to_msg()  # when it was commanded: bags and observers use it
        self._cmd.publish(command)
        self.last_command_stamp = now.nanoseconds * 1e-9
        deadline = time.monotonic() + self._move_timeout
        since: float | None = None
        with self._cond:
            while True:
                self._check_open()
                now = time.monotonic()
                s = self._state
                near = s is not None and abs(s.pan - pan) <= self._tolerance and abs(s.tilt - tilt) <= self._tolerance
                since = (since or now) if near and not self._moving else None
                if since is not None and now - since >= self._settle:
                    assert s is not None
                    return s
                if now >= deadline:
                    raise HeadTimeout(f"PTU did not settle at (pan {pan:.4f}, tilt {tilt:.4f}) deg within "
                                      f"{self._move_timeout} s; last state {s}, moving={self._moving}")  # fmt: skip
                self._cond.wait(timeout=min(0.02, max(deadline - now, 0.0)))

    def capture(self) -> StereoPair:
        """The first stereo pair stamped at or after this call (both images with the same stamp).

        A pair exposed before the call (e.g. during the last move) is never returned: its stamp,
        the exposure time, must not precede the node clock's time of the call.
        """
        start = self._node.get_clock().now().nanoseconds * 1e-9
        with self._cond:
            ok = self._cond.wait_for(lambda: (self._pair is not None and self._pair[2] >= start) or self._closed, timeout=self._frame_timeout)
            self._check_open()
            if not ok:
                raise HeadTimeout(f"no stereo pair with matching stamps on stereo/left|right/image_raw within {self._frame_timeout} s")
            assert self._pair is not None
            left_raw, right_raw, stamp = self._pair
            state = self._state
        if state is None:
            state = self.state()
        left, right = deserialize_message(left_raw, Image), deserialize_message(right_raw, Image)
        self._image_size = (int(left.width), int(left.height))
        return StereoPair(msg_to_image(left, "mono8").copy(), msg_to_image(right, "mono8").copy(), stamp, state)
