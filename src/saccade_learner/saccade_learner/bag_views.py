"""Reading an exploration out of a bag: joint states, commands, stereo pairs and Saccade records.

How :func:`saccade_learner.bag_learning.learn_from_bag` finds the saccades (``segmentation=``):

* ``"saccades"``: the ``saccades`` records (``saccade_interfaces/Saccade``, written by the learner
  and the controller) name each saccade's start and end stereo pairs by their stamps and carry the
  measured states and the commanded target;
* ``"joint_states"``: without records, the bag's joint states, ``ptu/cmd`` commands and stereo pairs
  go, in log-time order, through the :class:`~saccade_learner.segmentation.SaccadeSegmenter` (its
  documentation gives the rules: stationary runs, settled pairs, views, targets), the same one the
  learner node's ``observe`` mode runs on a live or played stream;
* ``"auto"`` (default): ``"saccades"`` when the bag has such records, else ``"joint_states"``.

Times are header stamps (acquisition times), not arrival times. Left and right images pair up by equal
stamps (within ``pair_tolerance_s``). Pure: reads the bag with :mod:`saccade_bag.reader`, no ROS.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from saccade_bag.reader import BagError, BagReader
from saccade_core.pairing import StampPairer
from saccade_learner.segmentation import SettleCriteria, StationaryRun, stationary_runs
from saccade_ros.messages import (
    SaccadeMessage,
    command_target_deg,
    image_from_message,
    joint_positions_deg,
    saccade_from_message,
    stamp_seconds,
)

__all__ = [
    "SACCADE_TYPE",
    "BagTopics",
    "Frame",
    "SettleCriteria",
    "StationaryRun",
    "exploration_stream",
    "frame_pixels",
    "read_saccade_records",
    "stationary_runs",
]

SACCADE_TYPE = "saccade_interfaces/msg/Saccade"


@dataclass(frozen=True)
class BagTopics:
    """Where the exploration is in the bag; a missing image topic ``X`` falls back to ``X/compressed``."""

    left: str = "/stereo/left/image_raw"
    right: str = "/stereo/right/image_raw"
    joint_states: str = "/joint_states"
    command: str = "/ptu/cmd"
    saccades: str = "/saccades"
    joint_names: tuple[str, str] = ("ptu_pan", "ptu_tilt")

    def resolve(self, reader: BagReader) -> BagTopics:
        """These topics with image topics switched to their ``/compressed`` variants where only those exist."""
        have = reader.topics

        def pick(topic: str, side: str) -> str:
            if topic in have:
                return topic
            if f"{topic}/compressed" in have:
                return f"{topic}/compressed"
            raise BagError(f"{', '.join(map(str, reader.paths))}: no {side} image topic {topic!r} (nor {topic}/compressed); topics: {sorted(have)}")

        if self.joint_states not in have:
            raise BagError(f"{', '.join(map(str, reader.paths))}: no joint state topic {self.joint_states!r}; topics: {sorted(have)}")
        return replace(self, left=pick(self.left, "left"), right=pick(self.right, "right"))


def read_saccade_records(reader: BagReader, topics: BagTopics) -> list[SaccadeMessage]:
    """The bag's Saccade records (:func:`saccade_ros.messages.saccade_from_message`, without points), by start stamp.

    A record with an unknown (zero) start stamp sorts last.
    """
    if topics.saccades not in reader.topics:
        return []
    records = [saccade_from_message(reader.decode(message)) for message in reader.messages([topics.saccades])]
    records.sort(key=lambda r: r.start_stamp if math.isfinite(r.start_stamp) else math.inf)
    return records


@dataclass(frozen=True)
class Frame:
    stamp: float
    msg: Any  # decoded image message (pixels are decoded only for the views used)
    type: str
    topic: str


def exploration_stream(reader: BagReader, topics: BagTopics, tolerance: float, counter: list[int], states: bool = True) -> Iterator[tuple[str, float, Any]]:
    """The bag in log-time order as ``(kind, stamp, value)`` events for a segmenter.

    Kinds: ``"joint_state"`` (value ``(pan, tilt)`` deg), ``"command"`` (``(pan, tilt)`` deg, NaN
    for an axis left out; stamped by its header, or its log time when the header has none),
    ``"pair"`` (``(left, right)`` :class:`Frame` with equal stamps, in order of completion).
    ``states=False``: the pairs only (joint states and commands are not read). ``counter[0]`` counts
    the image messages.
    """
    images = (topics.left, topics.right)
    wanted = [*images] + ([topics.joint_states] + [t for t in (topics.command,) if t in reader.topics] if states else [])
    pairer: StampPairer[Frame] = StampPairer(tolerance)
    for message in reader.messages(wanted):
        if message.topic in images:
            counter[0] += 1
        try:
            msg = reader.decode(message)
        except BagError as err:
            warnings.warn(f"{message.topic}: message at log time {message.log_time_ns} ns skipped: {err}", stacklevel=2)
            continue
        if message.topic == topics.joint_states:
            position = joint_positions_deg(msg, topics.joint_names)
            if position is not None:
                yield "joint_state", stamp_seconds(msg.header.stamp), position
        elif message.topic in images:
            frame = Frame(stamp_seconds(msg.header.stamp), msg, message.type, message.topic)
            paired = pairer.add(images.index(message.topic), frame.stamp, frame)
            if paired is not None:
                yield "pair", paired[0], (paired[1], paired[2])
        else:
            try:
                target = command_target_deg(msg, topics.joint_names)
            except ValueError as err:  # the driver refused it too: the head did not move
                warnings.warn(f"{message.topic}: command at log time {message.log_time_ns} ns skipped: {err}", stacklevel=2)
                continue
            yield "command", stamp_seconds(msg.header.stamp) or message.log_time_ns / 1e9, target


def frame_pixels(frame: Frame) -> npt.NDArray[np.uint8]:
    """The pixels of an image message of the bag (:class:`~saccade_bag.reader.BagError` naming it when they cannot be decoded)."""
    try:
        return image_from_message(frame.msg, frame.type)
    except ValueError as err:
        raise BagError(f"{frame.topic}: image stamped {frame.stamp:.6f} s: {err}") from err
