"""Saccades someone else makes, seen on the live topics: the learner node's ``observe`` mode.

:class:`RosObserver` subscribes ``joint_states``, ``ptu/cmd`` and the two image topics (raw CDR
bytes: ``sensor_msgs/Image``, or ``sensor_msgs/CompressedImage`` for topics ending in
``/compressed``), pairs the images by stamp (:class:`~saccade_core.pairing.StampPairer`) and
feeds a :class:`~saccade_learner.segmentation.SaccadeSegmenter`: the same rules, and so the same
saccades, as learning offline from a bag of the same stream (``learn_from_bag`` with
``segmentation="joint_states"``). Only the views' images are ever deserialised and decoded
(:meth:`RawPair.decode`). A command without a header stamp counts as stamped at the latest joint
state seen (the stream's own time base, also when a bag is played with its old stamps).
"""

from __future__ import annotations

import functools
import math
import threading
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CompressedImage, Image, JointState

from saccade_core.pairing import StampPairer
from saccade_learner.segmentation import ObservedSaccade, SaccadeSegmenter, SettleCriteria
from saccade_ros.messages import cdr_header_stamp, command_target_deg, image_from_message, joint_positions_deg, stamp_seconds

__all__ = ["RawPair", "RosObserver"]

_TYPES = {Image: "sensor_msgs/msg/Image", CompressedImage: "sensor_msgs/msg/CompressedImage"}


@dataclass(frozen=True)
class RawPair:
    """A stereo pair as it came off the wire (serialised messages of type ``cls``)."""

    left: bytes
    right: bytes
    cls: type

    def decode(self) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
        """``(left, right)`` pixels; ``ValueError`` naming what cannot be decoded."""
        name = _TYPES[self.cls]
        return (image_from_message(deserialize_message(self.left, self.cls), name), image_from_message(deserialize_message(self.right, self.cls), name))


class RosObserver:
    """Segments the head's joint states, commands and stereo pairs into saccades as they arrive.

    ``on_saccades`` gets every completed :class:`~saccade_learner.segmentation.ObservedSaccade`
    (payload :class:`RawPair`), in order, one caller at a time, outside the subscription lock.
    """

    def __init__(
        self,
        node: Node,
        on_saccade: Callable[[ObservedSaccade[RawPair]], None],
        *,
        criteria: SettleCriteria | None = None,
        joint_names: Sequence[str] = ("ptu_pan", "ptu_tilt"),
        left_topic: str = "stereo/left/image_raw",
        right_topic: str = "stereo/right/image_raw",
    ) -> None:
        self.criteria = criteria if criteria is not None else SettleCriteria()
        self._names = (str(joint_names[0]), str(joint_names[1]))
        self._on_saccade = on_saccade
        self._segmenter: SaccadeSegmenter[RawPair] = SaccadeSegmenter(self.criteria)
        self._pairer: StampPairer[bytes] = StampPairer(self.criteria.pair_tolerance_s)
        self._lock = threading.Lock()  # the segmenter and the pairer
        self._deliver = threading.Lock()  # one caller of on_saccade at a time, in order
        self._ready: deque[ObservedSaccade[RawPair]] = deque()
        self._last_joint_stamp = math.nan
        self._node = node
        group = ReentrantCallbackGroup()
        reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        images = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE)  # a reliable writer's burst is kept
        classes = {CompressedImage if t.rstrip("/").endswith("/compressed") else Image for t in (left_topic, right_topic)}
        if len(classes) != 1:
            raise ValueError(f"left and right image topics must both be raw or both compressed, got {left_topic!r} and {right_topic!r}")
        self._cls = classes.pop()
        self._subscriptions = [
            node.create_subscription(JointState, "joint_states", self._on_joint_state, reliable, callback_group=group),
            node.create_subscription(JointState, "ptu/cmd", self._on_command, reliable, callback_group=group),
            *(
                node.create_subscription(self._cls, topic, functools.partial(self._on_image, side), images, callback_group=group, raw=True)
                for side, topic in enumerate((left_topic, right_topic))
            ),
        ]

    @property
    def segmenter(self) -> SaccadeSegmenter[RawPair]:
        """The segmenter (its counters: ``n_joint_states``, ``n_pairs``, ``n_views``)."""
        return self._segmenter

    def _on_joint_state(self, msg: JointState) -> None:
        position = joint_positions_deg(msg, self._names)
        if position is None:
            return
        stamp = stamp_seconds(msg.header.stamp)
        with self._lock:
            self._last_joint_stamp = stamp
            self._ready.extend(self._segmenter.joint_state(stamp, *position))
        self._flush()

    def _on_command(self, msg: JointState) -> None:
        try:
            target = command_target_deg(msg, self._names)
        except ValueError as error:  # the driver refuses it too: the head does not move
            self._node.get_logger().warning(f"observe: ptu/cmd not taken: {error}", throttle_duration_sec=5.0)
            return
        with self._lock:
            stamp = stamp_seconds(msg.header.stamp) or self._last_joint_stamp
            if math.isfinite(stamp):
                self._segmenter.command(stamp, *target)

    def _on_image(self, side: int, raw: bytes) -> None:
        try:
            sec, nanosec = cdr_header_stamp(raw)
        except ValueError as error:
            self._node.get_logger().warning(f"observe: image dropped: {error}", throttle_duration_sec=5.0)
            return
        with self._lock:
            paired = self._pairer.add(side, sec + 1e-9 * nanosec, raw)
            if paired is not None:
                self._ready.extend(self._segmenter.pair(paired[0], RawPair(paired[1], paired[2], self._cls)))
        self._flush()

    def _flush(self) -> None:
        with self._deliver:
            while True:
                with self._lock:
                    if not self._ready:
                        return
                    saccade = self._ready.popleft()
                self._on_saccade(saccade)

    def finish(self) -> None:
        """Stop listening; the last view is final (the stream has ended) and its saccade delivered."""
        for subscription in self._subscriptions:
            self._node.destroy_subscription(subscription)
        self._subscriptions = []
        with self._lock:
            self._ready.extend(self._segmenter.finish())
        self._flush()
