"""What :class:`~saccade_ros.head_ros.RosHead` knows of the PTU's motion: ``joint_states``, ``ptu/moving``, ``ptu/arrived``.

:class:`JointStateTracker` keeps the latest measured state with when it was measured in the node's
monotonic clock (by its stamp where the driver shares our clock, else by its lag beyond the least
recent lag: the clock offset plus the least latency), the sample period, and the driver's motion
reports. Its callbacks run under the head's condition variable and notify it.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence

from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Header

from saccade_core.head import HeadState
from saccade_ros.head_limits_ros import HeadLimitsSource
from saccade_ros.messages import joint_positions_deg

__all__ = ["JointStateTracker"]

_LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
_SAME_CLOCK_S = 1.0  # a smaller offset of joint_states stamps from the node clock is transport latency: the same clock
_MAX_STATE_AGE_S = 0.05  # a joint state measured longer ago than this (by its stamp) counts as measured this long ago


class JointStateTracker:
    """The head's measured state and the driver's motion reports, under ``cond`` (``on_sample(measured, position)``
    is called with each state, the lock held)."""

    def __init__(
        self,
        node: Node,
        cond: threading.Condition,
        joint_names: Sequence[str],
        source: HeadLimitsSource,
        on_sample: Callable[[float, tuple[float, float]], None],
        callback_group: CallbackGroup,
    ) -> None:
        self._node, self._cond, self._names, self._source, self._on_sample = node, cond, tuple(joint_names), source, on_sample
        self.state: HeadState | None = None
        self.state_time = 0.0  # monotonic time of the latest joint state
        self.measured = 0.0  # ... and when it was measured, in monotonic time
        self.stamp = -math.inf  # the latest joint_states stamp, in the driver's clock [s]
        self.moving = False  # the driver's latest ptu/moving
        self._lags: deque[float] = deque(maxlen=64)  # node clock at arrival minus stamp of joint_states [s]
        self._intervals: deque[float] = deque(maxlen=16)  # between joint_states arrivals [s]: the sample period
        self._arrived_stamp = -math.inf  # the latest ptu/arrived stamp (a move's end), in the driver's clock [s]
        node.create_subscription(JointState, "joint_states", self._on_joint_state, 10, callback_group=callback_group)
        node.create_subscription(Bool, "ptu/moving", self._on_moving, _LATCHED, callback_group=callback_group)
        node.create_subscription(Header, "ptu/arrived", self._on_arrived, _LATCHED, callback_group=callback_group)

    def _on_joint_state(self, msg: JointState) -> None:
        position = joint_positions_deg(msg, self._names)
        if position is None:
            return
        arrival = self._node.get_clock().now().nanoseconds * 1e-9
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        lag = arrival - stamp
        with self._cond:
            self.stamp = stamp
            self._lags.append(lag)
            now = time.monotonic()
            least = min(self._lags)
            age = min(max(lag - (0.0 if 0.0 <= least < _SAME_CLOCK_S else least), 0.0), _MAX_STATE_AGE_S)
            if self.state is not None:
                self._intervals.append(now - self.state_time)
            self.state, self.state_time, self.measured = HeadState(*position), now, now - age
            self._source.observe(position, now)
            self._on_sample(self.measured, position)
            self._cond.notify_all()

    def _on_moving(self, msg: Bool) -> None:
        with self._cond:
            self.moving = bool(msg.data)
            self._source.motion_reports = True
            self._cond.notify_all()

    def _on_arrived(self, msg: Header) -> None:
        with self._cond:
            self._arrived_stamp = msg.stamp.sec + 1e-9 * msg.stamp.nanosec
            self._source.motion_reports = True
            self._cond.notify_all()

    def at_target_since(self, origin_stamp: float, commanded: float) -> float:
        """When the head was last measured reaching the target (monotonic): the move's end the driver reported
        for this move (a ``ptu/arrived`` newer than the last joint state before the command) if earlier."""
        since = min(self.measured, time.monotonic())
        if self._arrived_stamp > origin_stamp:
            ended = self.measured - (self.stamp - self._arrived_stamp)  # its distance in the driver's clock
            since = min(since, max(ended, commanded))
        return since

    @property
    def period(self) -> float:
        """The median interval between recent joint states [s] (0.1 before two have come)."""
        return sorted(self._intervals)[len(self._intervals) // 2] if self._intervals else 0.1
