"""``saccade_interfaces/Saccade`` messages from the core's saccade records (units change here only).

Core: degrees and centred pixels. Message: radians and image coordinates (origin top-left). The
writing half of the conversion; the reading half, pure so that the bag tools use it without ROS,
is :func:`saccade_ros.messages.saccade_from_message`.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy.typing as npt
from builtin_interfaces.msg import Time

from saccade_core.pixels import to_image
from saccade_core.saccade_record import KIND_CENTER, SaccadeRecord
from saccade_interfaces.msg import MotionVector, Saccade
from saccade_ros.messages import pan_tilt_rad

__all__ = ["SaccadeStates", "saccade_msg", "set_states_deg", "stamp_msg"]


class SaccadeStates(Protocol):
    """The six state fields that ``Saccade`` and ``CentringSaccade`` share (radians)."""

    start_pan: float
    start_tilt: float
    target_pan: float
    target_tilt: float
    reached_pan: float
    reached_tilt: float


def stamp_msg(seconds: float) -> Time:
    """A ``builtin_interfaces/Time`` for ``seconds`` (NaN or negative: zero)."""
    if not math.isfinite(seconds) or seconds < 0:
        return Time()
    sec = int(seconds)
    return Time(sec=sec, nanosec=int(round((seconds - sec) * 1e9)) % 1_000_000_000)


def set_states_deg(msg: SaccadeStates, start: npt.ArrayLike, target: npt.ArrayLike, reached: npt.ArrayLike | None = None) -> None:
    """Fill a ``Saccade``'s or ``CentringSaccade``'s states from ``(pan, tilt)`` degrees (``reached`` None: left as is)."""
    msg.start_pan, msg.start_tilt = pan_tilt_rad(start)
    msg.target_pan, msg.target_tilt = pan_tilt_rad(target)
    if reached is not None:
        msg.reached_pan, msg.reached_tilt = pan_tilt_rad(reached)


def saccade_msg(
    record: SaccadeRecord,
    image_size: tuple[int, int],
    *,
    start_stamp: float = float("nan"),
    end_stamp: float = float("nan"),
    command_stamp: float = float("nan"),
    predicted_error: float = float("nan"),
    achieved_error: float = float("nan"),
    success: bool = True,
    message: str = "",
    frame_id: str = "base_link",
) -> Saccade:
    """The ``Saccade`` message of one saccade record.

    ``header.stamp`` is when the move was commanded (``command_stamp``; unknown: the stamp of the pair
    before the move, the latest instant the command can have followed), as the message defines it.
    """
    msg = Saccade()
    msg.header.stamp = stamp_msg(command_stamp if math.isfinite(command_stamp) else start_stamp)
    msg.header.frame_id = frame_id
    msg.kind = Saccade.KIND_CENTER if record.kind == KIND_CENTER else Saccade.KIND_EXPLORE
    msg.start_stamp, msg.end_stamp = stamp_msg(start_stamp), stamp_msg(end_stamp if math.isfinite(end_stamp) else record.stamp)
    assert record.target is not None  # set by SaccadeRecord.__post_init__
    set_states_deg(msg, record.start, record.target, record.end)
    points = to_image(record.points.reshape(-1, 4, 2), image_size).reshape(-1, 8)
    msg.motion_vectors = [
        MotionVector(
            left_before_x=p[0],
            left_before_y=p[1],
            right_before_x=p[2],
            right_before_y=p[3],
            left_after_x=p[4],
            left_after_y=p[5],
            right_after_x=p[6],
            right_after_y=p[7],
        )
        for p in points.tolist()
    ]
    msg.rejected_vectors = int(record.n_rejected)
    msg.predicted_error, msg.achieved_error = float(predicted_error), float(achieved_error)
    msg.success, msg.message = bool(success), message
    return msg
