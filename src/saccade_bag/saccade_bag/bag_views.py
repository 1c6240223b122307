"""Reading an exploration out of a bag: joint-state runs, settled stereo pairs, commands and Saccade records.

How :func:`saccade_bag.bag_learning.learn_from_bag` finds the saccades (``segmentation=``):

* ``"saccades"``: the ``saccades`` records (``saccade_interfaces/Saccade``, written by the learner
  and the controller) name each saccade's start and end stereo pairs by their stamps and carry the
  measured states and the commanded target;
* ``"joint_states"``: without records, the joint states are cut into *stationary runs* (positions
  within ``tolerance_deg`` of each other); a stereo pair is *settled* when its stamp lies in a run at
  least ``settle_s`` after the run began and no later than the run's last joint state (a bag's last
  run may end ``end_margin_s`` after its last joint state). The first settled pair of each run is the
  view at that state; consecutive views make the saccades; the target is the last ``ptu/cmd``
  between them (the reached state when there is none);
* ``"auto"`` (default): ``"saccades"`` when the bag has such records, else ``"joint_states"``.

Times are header stamps (acquisition times), not arrival times. Left and right images pair up by equal
stamps (within ``pair_tolerance_s``). Pure: reads the bag with :mod:`saccade_bag.reader`, no ROS.
"""

from __future__ import annotations

import bisect
import math
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from saccade_bag.images import image_from_message, joint_positions_deg, stamp_seconds
from saccade_bag.reader import BagError, BagReader
from saccade_learner.head import HeadState

__all__ = [
    "SACCADE_TYPE",
    "BagTopics",
    "ExplorationTrack",
    "Frame",
    "SettleCriteria",
    "StationaryRun",
    "frame_pixels",
    "read_exploration",
    "stationary_runs",
    "stereo_pairs",
    "target_between",
    "view_chooser",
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


@dataclass(frozen=True)
class SettleCriteria:
    """When the head counts as settled (see the module documentation); degrees and seconds."""

    tolerance_deg: float = 1e-3
    settle_s: float = 0.1
    end_margin_s: float = 0.5
    pair_tolerance_s: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("tolerance_deg", "settle_s", "end_margin_s", "pair_tolerance_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class StationaryRun:
    """Joint states constant (within tolerance) from ``start`` to ``end`` [s] at ``state`` [deg]."""

    start: float
    end: float
    state: HeadState


def stationary_runs(stamps: npt.ArrayLike, states: npt.ArrayLike, tolerance_deg: float) -> list[StationaryRun]:
    """Maximal runs of consecutive joint states within ``tolerance_deg`` of the run's first state.

    ``stamps (n,)`` seconds ascending, ``states (n, 2)`` degrees. A run's state is its last sample.
    """
    t = np.asarray(stamps, dtype=np.float64).reshape(-1)
    q = np.asarray(states, dtype=np.float64).reshape(-1, 2)
    if t.shape[0] != q.shape[0]:
        raise ValueError(f"stamps {t.shape} and states {q.shape} differ in length")
    runs: list[StationaryRun] = []
    first = 0
    for k in range(1, t.shape[0] + 1):
        if k == t.shape[0] or np.max(np.abs(q[k] - q[first])) > tolerance_deg:
            runs.append(StationaryRun(float(t[first]), float(t[k - 1]), HeadState(float(q[k - 1, 0]), float(q[k - 1, 1]))))
            first = k
    return runs


@dataclass
class ExplorationTrack:
    """Everything of an exploration bag but its images: stationary runs, commands, Saccade records (degrees, seconds)."""

    runs: list[StationaryRun] = field(default_factory=list)
    commands: list[tuple[float, float, float]] = field(default_factory=list)  # (stamp s, pan deg, tilt deg)
    saccades: list[dict[str, Any]] = field(default_factory=list)


def read_exploration(reader: BagReader, topics: BagTopics, criteria: SettleCriteria, use_records: bool) -> ExplorationTrack:
    """Joint states, commands and Saccade records (everything but the images)."""
    wanted = [topics.joint_states] + [t for t in (topics.command, topics.saccades) if t in reader.topics]
    stamps: list[float] = []
    states: list[tuple[float, float]] = []
    out = ExplorationTrack()
    for message in reader.messages(wanted):
        msg = reader.decode(message)
        if message.topic == topics.joint_states:
            position = joint_positions_deg(msg, topics.joint_names)
            if position is not None:
                stamps.append(stamp_seconds(msg.header.stamp))
                states.append(position)
        elif message.topic == topics.command:
            target = joint_positions_deg(msg, topics.joint_names, partial=True)
            stamp = stamp_seconds(msg.header.stamp) or message.log_time_ns / 1e9
            if target is not None:
                out.commands.append((stamp, *target))
        elif use_records and message.topic == topics.saccades:
            out.saccades.append({
                "start_stamp": stamp_seconds(msg.start_stamp), "end_stamp": stamp_seconds(msg.end_stamp),
                "start": (math.degrees(msg.start_pan), math.degrees(msg.start_tilt)),
                "target": (math.degrees(msg.target_pan), math.degrees(msg.target_tilt)),
                "end": (math.degrees(msg.reached_pan), math.degrees(msg.reached_tilt)), "kind": int(msg.kind),
            })  # fmt: skip
    if not stamps:
        raise BagError(f"{topics.joint_states}: no joint states of joints {list(topics.joint_names)} in the bag")
    order = np.argsort(stamps, kind="stable")
    runs = stationary_runs(np.asarray(stamps)[order], np.asarray(states)[order], criteria.tolerance_deg)
    # runs too short to hold a settled view (the samples of a move) are no states the head rested at
    out.runs = [r for k, r in enumerate(runs) if r.end - r.start + (criteria.end_margin_s if k == len(runs) - 1 else 0.0) >= criteria.settle_s]
    out.commands.sort()
    out.saccades.sort(key=lambda s: s["start_stamp"])
    return out


@dataclass(frozen=True)
class Frame:
    stamp: float
    msg: Any  # decoded image message (pixels are decoded only for the views used)
    type: str
    topic: str


def stereo_pairs(reader: BagReader, topics: BagTopics, tolerance: float, counter: list[int]) -> Iterator[tuple[float, Frame, Frame]]:
    """``(stamp, left, right)`` image messages with equal stamps, in order of completion."""
    pending: dict[str, list[Frame]] = {topics.left: [], topics.right: []}
    for message in reader.messages([topics.left, topics.right]):
        counter[0] += 1
        try:
            decoded = reader.decode(message)
            frame = Frame(stamp_seconds(decoded.header.stamp), decoded, message.type, message.topic)
        except BagError as err:
            warnings.warn(f"{message.topic}: image at log time {message.log_time_ns} ns skipped: {err}", stacklevel=2)
            continue
        other = topics.right if message.topic == topics.left else topics.left
        match = next((k for k, f in enumerate(pending[other]) if abs(f.stamp - frame.stamp) <= tolerance), None)
        if match is None:
            pending[message.topic].append(frame)
            del pending[message.topic][:-8]  # a partner arrives within a few frames or never
            continue
        partner = pending[other].pop(match)
        del pending[other][:match]  # older unpaired frames of the other side will never pair
        yield (frame.stamp, frame, partner) if message.topic == topics.left else (frame.stamp, partner, frame)


def frame_pixels(frame: Frame) -> npt.NDArray[np.uint8]:
    try:
        return image_from_message(frame.msg, frame.type)
    except ValueError as err:
        raise BagError(f"{frame.topic}: image stamped {frame.stamp:.6f} s: {err}") from err


def view_chooser(runs: list[StationaryRun], criteria: SettleCriteria) -> Callable[[float], int | None]:
    starts = [r.start for r in runs]

    def choose(stamp: float) -> int | None:
        k = bisect.bisect_right(starts, stamp) - 1
        if k < 0:
            return None
        run = runs[k]
        end = run.end + (criteria.end_margin_s if k == len(runs) - 1 else 0.0)
        return k if run.start + criteria.settle_s <= stamp <= end + 1e-9 else None

    return choose


def target_between(commands: list[tuple[float, float, float]], t0: float, t1: float, reached: HeadState) -> tuple[float, float]:
    keys = [c[0] for c in commands]
    lo, hi = bisect.bisect_right(keys, t0), bisect.bisect_right(keys, t1)
    if hi <= lo:
        return reached.pan, reached.tilt
    _, pan, tilt = commands[hi - 1]
    return (pan if math.isfinite(pan) else reached.pan, tilt if math.isfinite(tilt) else reached.tilt)
