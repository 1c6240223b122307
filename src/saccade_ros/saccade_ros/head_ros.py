"""The :class:`~saccade_core.head.Head` seam over the live ROS 2 graph.

:class:`RosHead` commands the PTU on ``ptu/cmd`` (``sensor_msgs/JointState``, radians), follows
``joint_states`` and the latched ``ptu/moving`` and ``ptu/limits`` of the driver node, and pairs
``stereo/left/image_raw`` with ``stereo/right/image_raw`` by their stamps
(:class:`saccade_ros.stereo_capture_ros.StereoCapture`). The images are
subscribed raw (serialised CDR bytes): pairing reads only the header stamps, and only the pair a
:meth:`RosHead.capture` returns is deserialised (any encoding of
:data:`~saccade_ros.messages.IMAGE_ENCODINGS`), so an idle node costs little CPU.

Any camera driver: left and right may be stamped separately (two USB cameras, each stamping its own
frames): a pair is the two images whose stamps lie within ``stereo_tolerance`` s, by default half
the frame interval measured on the stream (0.1 s for triggered pairs until it is measured). Stamps may come from another clock (hardware time
stamps): the offset of the camera's clock from the node's is learned from the arrivals (the
smallest arrival-minus-stamp of recent images), and a capture takes the first pair exposed after
the call in the node's clock.

Slow links: ``image_transport="compressed"`` subscribes ``.../image_raw/compressed`` (PNG or JPEG,
``sensor_msgs/CompressedImage``) instead of the raw images, and ``trigger=True`` makes each capture
ask the camera for a pair on ``stereo/trigger`` (``std_msgs/Header``, stamped when asked; sent again
every ``_RETRIGGER_S`` while none comes, and at once when a camera that sends pairs only when asked
answers with one stamped before the capture began: its stamp jitter) for a camera node in ``capture_mode`` ``on_request`` (one
pair crosses the link per capture) or ``stream_and_request`` (no wait for the stream's next frame).

Limits: our driver publishes what the unit reported (``saccade_interfaces/HeadLimits``, latched);
:attr:`RosHead.limits` waits for it and narrows it to ``narrow_pan``/``narrow_tilt`` when given. Any
other driver (one that publishes only ``joint_states`` and takes ``ptu/cmd``, e.g. flir_ptu): the
range comes from a URDF's joint limits or from ``narrow_pan``/``narrow_tilt``, the step is learned
from the positions, and one line in the log says so (:mod:`saccade_ros.head_limits_ros`); without
``ptu/moving`` and ``ptu/arrived`` the settling is judged from the positions alone
(:mod:`saccade_ros.position_settling`). A head given explicit ``limits`` uses those. Its blocking
calls (:meth:`RosHead.move_to`, :meth:`RosHead.capture`) wait on condition variables that the
subscription callbacks signal, so the node must be spun by a multi-threaded executor and the
blocking calls made from another callback (an action or service) or thread. Units: degrees at
this interface, radians on the wire (the conversion: :func:`saccade_ros.messages.pan_tilt_rad` and ``pan_tilt_deg``).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState

from saccade_core.head import HeadError, HeadLimits, HeadState, HeadTimeout, StereoPair
from saccade_core.validation import finite_number, interval, non_negative_number, optional, positive_number
from saccade_ros.endpoints import LATCHED, RELIABLE, EndpointTable, publishes, subscribes
from saccade_ros.head_limits_ros import HeadLimitsSource
from saccade_ros.image_transport_ros import TRIGGER_TOPIC
from saccade_ros.joint_states_ros import joint_state_command
from saccade_ros.joint_tracker_ros import JointStateTracker
from saccade_ros.messages import pan_tilt_rad
from saccade_ros.move_settling_ros import MoveSettler
from saccade_ros.position_settling import PositionSettling
from saccade_ros.stereo_capture_ros import StereoCapture

__all__ = ["HEAD_ENDPOINTS", "HeadError", "HeadTimeout", "RosHead"]

_IMAGE_READER = "keep last 5, volatile; reliable (image_reliability: best_effort)"

HEAD_ENDPOINTS: EndpointTable = (
    publishes("ptu/cmd", "sensor_msgs/msg/JointState", RELIABLE.format(depth=1), "each move's target [pan, tilt], rad (REP 103)"),
    publishes(TRIGGER_TOPIC, "std_msgs/msg/Header", RELIABLE.format(depth=1), "asks the camera for the pair to capture", "capture_trigger true"),
    subscribes("joint_states", "sensor_msgs/msg/JointState", RELIABLE.format(depth=10), "the head's measured state, rad"),
    subscribes("ptu/moving", "std_msgs/msg/Bool", LATCHED, "the driver's motion flag (false: motion done)"),
    subscribes("ptu/arrived", "std_msgs/msg/Header", LATCHED, "when the latest move ended (the driver's clock)"),
    subscribes("ptu/limits", "saccade_interfaces/msg/HeadLimits", LATCHED, "the unit's limits and step, read from it by the driver"),
    subscribes(
        "robot_description", "std_msgs/msg/String", LATCHED, "a URDF whose joint limits are the range when the driver publishes no ptu/limits (urdf_path empty)"
    ),
    subscribes("stereo/left/image_raw", "sensor_msgs/msg/Image", _IMAGE_READER, "left images, paired with the right by stamp", "image_transport raw"),
    subscribes("stereo/right/image_raw", "sensor_msgs/msg/Image", _IMAGE_READER, "right images", "image_transport raw"),
    subscribes("stereo/left/image_raw/compressed", "sensor_msgs/msg/CompressedImage", _IMAGE_READER, "left images, PNG or JPEG", "image_transport compressed"),
    subscribes(
        "stereo/right/image_raw/compressed", "sensor_msgs/msg/CompressedImage", _IMAGE_READER, "right images, PNG or JPEG", "image_transport compressed"
    ),
)
"""The endpoints of :class:`RosHead`, shared by the learner and the controller (``saccade_ros.endpoints``)."""
_STARTUP_S = 15.0  # a node just started may wait this long (from its creation) for the driver's and camera's first data
_EXACT_DEG = 1e-6  # positions this close are the same (the step unknown yet): a stepper reports whole steps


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
        The unit's step [deg] (``None``: from ``ptu/limits``, the coarser axis; without them learned from the
        ``joint_states`` positions).
    urdf_path:
        A URDF file whose joint limits (``joint_names``) are the range when the driver publishes no
        ``ptu/limits`` (``""``: the ``robot_description`` topic's, if one comes).
    limits_timeout:
        How long after the driver's first ``joint_states`` to wait for its ``ptu/limits`` before the URDF's
        or the parameters' range is used [s].
    stereo_tolerance:
        Largest stamp difference of a left and a right image that make a pair [s]; ``None``: half
        the frame interval measured on the stream (until measured, 1 ms, and 0.1 s for triggered pairs).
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
        Distance from the target that counts as reached [deg] (default: two PTU steps; while the step of a driver
        without ``ptu/limits`` is not learned yet, a move counts as reached when the head has come to rest).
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

    def __init__(  # long only by the keywords it hands on: it wires the limits source, joint tracker, settler and stereo capture
        self,
        node: Node,
        limits: HeadLimits | None = None,
        *,
        narrow_pan: tuple[float, float] | None = None,
        narrow_tilt: tuple[float, float] | None = None,
        resolution: float | None = None,
        urdf_path: str = "",
        limits_timeout: float = 5.0,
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
        self._node = node
        self._limits = limits
        for name, pair in (("narrow_pan", narrow_pan), ("narrow_tilt", narrow_tilt)):
            optional(interval, name, pair, unit="deg")
        optional(positive_number, "resolution", resolution, unit="deg")
        non_negative_number("limits_timeout", limits_timeout, unit="s")
        self._names = (str(joint_names[0]), str(joint_names[1]))
        self._tolerance_arg = tolerance
        self._frame_timeout = float(frame_timeout)
        self._created = time.monotonic()
        self._cond = threading.Condition()
        self.last_command_stamp = float("nan")  # ROS time of the latest move command [s]
        self._closed = False
        self._settling: PositionSettling | None = None  # the move in progress, judged from positions (no motion reports)
        group = ReentrantCallbackGroup()
        self._source = HeadLimitsSource(
            node,
            self._cond,
            narrow_pan=narrow_pan,
            narrow_tilt=narrow_tilt,
            resolution=resolution,
            joint_names=self._names,
            urdf_path=urdf_path,
            limits_timeout=limits_timeout,
            callback_group=group,
        )
        self._cmd = node.create_publisher(JointState, "ptu/cmd", 1)
        self._joints = JointStateTracker(node, self._cond, self._names, self._source, self._on_sample, group)
        self._settler = MoveSettler(self._cond, self._joints, self._cmd, node.get_logger(), self._check_open, settle_time, move_timeout)
        if limits is None:  # settle the limits (and log where they came from) as soon as they can be, not at the first request
            self._limits_timer = node.create_timer(0.5, self._settle_limits_early, callback_group=group)
        self._stereo = StereoCapture(
            node,
            self._cond,
            lambda: self._closed,
            stereo_tolerance=stereo_tolerance,
            image_reliability=image_reliability,
            image_transport=image_transport,
            trigger=trigger,
            frame_timeout=self._frame_timeout,
            callback_group=group,
        )
        self.image_topics = self._stereo.image_topics

    # --- callbacks ----------------------------------------------------------------------------

    def close(self) -> None:
        """End every wait: a move or capture in progress (or called later) raises :class:`HeadTimeout` at once."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def _check_open(self) -> None:
        if self._closed:
            raise HeadTimeout("the node is stopping")

    def _on_sample(self, measured: float, position: tuple[float, float]) -> None:
        if self._settling is not None:
            self._settling.add(measured, position)

    # --- the Head interface --------------------------------------------------------------------

    @property
    def limits(self) -> HeadLimits:
        """Pan/tilt limits and step [deg]: given, or the unit's ``ptu/limits`` (waited for up to ``limits_timeout`` s after
        the driver's first ``joint_states``), else the URDF's or the parameters' range (:mod:`saccade_ros.head_limits_ros`);
        :class:`HeadTimeout` without joint states, ``ValueError`` naming what to give when nothing gives a range."""
        if self._limits is not None:
            return self._limits
        with self._cond:
            self._cond.wait_for(lambda: self._joints.state is not None or self._closed, timeout=self._patience())
            self._check_open()
            if self._joints.state is None:
                raise HeadTimeout(f"no joint_states with joints {list(self._names)} from the PTU driver within {self._frame_timeout} s: cannot tell its limits")
            self._cond.wait_for(
                lambda: self._source.ready(time.monotonic()) or self._closed, timeout=max(self._source.deadline() - time.monotonic(), 0.0) + 0.05
            )
            self._check_open()
            return self._source.limits()

    def _settle_limits_early(self) -> None:
        """Timer: settle the limits once they can be without waiting, so the node logs where they came from at start-up."""
        with self._cond:
            if not self._source.ready(time.monotonic()):
                return
            self._limits_timer.cancel()
            try:
                self._source.limits()
            except ValueError as error:  # a request will refuse with the same words
                self._node.get_logger().error(str(error))

    @property
    def image_counts(self) -> dict[str, int]:
        """Images received per side, pairs made and stream frames missing (see :attr:`StereoCapture.counts`)."""
        with self._cond:
            return self._stereo.counts

    def _patience(self) -> float:
        """How long a wait for data may take: ``frame_timeout``, longer in the node's first seconds (its discovery of the
        driver and camera may still be under way when the first request arrives, e.g. right after a restart)."""
        return max(self._frame_timeout, self._created + _STARTUP_S - time.monotonic())

    @property
    def _tolerance(self) -> float | None:
        """Distance from a target that counts as reached [deg]; ``None`` while the step is not known (see ``tolerance``)."""
        if self._tolerance_arg is not None:
            return float(self._tolerance_arg)
        if self._limits is not None:
            return 2.0 * self._limits.resolution
        step = self._source.step
        return 2.0 * step if step is not None else None

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the camera images (waits for the first pair)."""
        if self._stereo.image_size is None:
            self.capture()
        assert self._stereo.image_size is not None
        return self._stereo.image_size

    @property
    def silence_s(self) -> float:
        """Seconds since the latest ``joint_states`` (infinite before the first): a dead driver shows here."""
        return time.monotonic() - self._joints.state_time if self._joints.state is not None else math.inf

    def state(self) -> HeadState:
        """The latest measured state [deg] (waits for the first ``joint_states``)."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._joints.state is not None or self._closed, timeout=self._patience()):
                raise HeadTimeout(f"no joint_states with joints {list(self._names)} within {self._frame_timeout} s")
            self._check_open()
            assert self._joints.state is not None
            return self._joints.state

    def move_to(self, pan: float, tilt: float) -> HeadState:
        """Command ``(pan, tilt)`` [deg] and block until the state has settled there; return it.

        Settled: from the driver's motion reports (``ptu/moving``, ``ptu/arrived``) where it publishes them, else
        from the positions alone (:class:`saccade_ros.position_settling.PositionSettling`).
        """
        pan, tilt = finite_number("pan target", pan), finite_number("tilt target", tilt)
        if not self.limits.contains(pan, tilt):
            raise ValueError(f"target (pan {pan:.4f}, tilt {tilt:.4f}) deg lies outside the limits {self.limits}")
        command = joint_state_command(*pan_tilt_rad((pan, tilt)), self._names)
        commanded = self._node.get_clock().now()
        command.header.stamp = commanded.to_msg()  # when it was commanded: bags and observers use it
        with self._cond:
            origin, origin_stamp = self._joints.state, self._joints.stamp
            commanded_at = time.monotonic()
            if not self._source.motion_reports or self._tolerance is None:  # motion reports, no step: not ours
                step = self._source.step if self._limits is None else self._limits.resolution
                self._settling = PositionSettling(
                    None if origin is None else (origin.pan, origin.tilt),
                    (pan, tilt),
                    commanded_at,
                    self._tolerance,
                    0.5 * step if step is not None else _EXACT_DEG,
                )
        self._cmd.publish(command)
        self.last_command_stamp = commanded.nanoseconds * 1e-9
        with self._cond:
            try:
                if self._settling is not None:
                    return self._settler.by_positions(self._settling, command, commanded_at)
                tolerance = self._tolerance
                assert tolerance is not None  # else judged by the positions
                return self._settler.by_reports((pan, tilt), tolerance, command, origin, origin_stamp, commanded_at)
            finally:
                self._settling = None

    def capture(self) -> StereoPair:
        """The first stereo pair exposed at or after this call (:class:`saccade_ros.stereo_capture_ros.StereoCapture`),
        with the head's latest state."""
        return self._stereo.capture(self._patience(), lambda: self._joints.state, self.state)
