"""Parameter declarations for the learner and controller nodes: one table per node, with ranges.

Each node lists its parameters once as ``(name, default, ParameterDescriptor)`` rows; rclpy then
refuses an override outside a declared range with a message that quotes the range.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from saccade_learner.head import HeadLimits
from saccade_learner.matching import MatchOptions

if TYPE_CHECKING:
    from saccade_learner.head_ros import RosHead

__all__ = ["HEAD_PARAMETERS", "MATCH_PARAMETERS", "Parameters", "match_options", "floats", "head_limits", "ints", "log_outcome", "ros_head", "text"]

Parameters = Sequence[tuple[str, object, ParameterDescriptor]]


def floats(description: str, low: float, high: float, *, read_only: bool = True) -> ParameterDescriptor:
    """A floating-point parameter within ``[low, high]``."""
    return ParameterDescriptor(description=description, read_only=read_only,
                               floating_point_range=[FloatingPointRange(from_value=low, to_value=high)])  # fmt: skip


def ints(description: str, low: int, high: int, *, read_only: bool = True) -> ParameterDescriptor:
    """An integer parameter within ``[low, high]``."""
    return ParameterDescriptor(description=description, read_only=read_only,
                               integer_range=[IntegerRange(from_value=low, to_value=high)])  # fmt: skip


def text(description: str, *, read_only: bool = True) -> ParameterDescriptor:
    """A string (or string-array) parameter."""
    return ParameterDescriptor(description=description, read_only=read_only)


# The head's reachable states; the PTU driver enforces the unit's own limits as well.
HEAD_PARAMETERS: Parameters = (
    ("joint_names", ["ptu_pan", "ptu_tilt"], text("pan and tilt joint names in joint_states and ptu/cmd")),
    ("pan_limits_deg", [-90.0, 90.0], text("reachable pan range [min, max], deg")),
    ("tilt_limits_deg", [-47.0, 31.0], text("reachable tilt range [min, max], deg")),
    ("resolution_deg", 0.0129, floats("PTU step, deg", 1e-5, 1.0)),
    ("settle_time_s", 0.1, floats("the state must stay at the target this long to count as settled, s", 0.0, 5.0)),
    ("move_timeout_s", 15.0, floats("longest wait for a move to settle, s", 0.5, 120.0)),
    ("frame_timeout_s", 5.0, floats("longest wait for a fresh stereo pair, s", 0.1, 60.0)),
    ("image_reliability", "reliable", text("QoS reliability of the image subscriptions: reliable or best_effort")),
)  # fmt: skip


MATCH_PARAMETERS: Parameters = (
    ("ratio", 0.6, floats("matching: Lowe's ratio test on top of the mutual checks; 0 = the paper's checks alone", 0.0, 1.0)),
)  # fmt: skip


def match_options(node: Node) -> MatchOptions:
    """The :class:`MatchOptions` given by the ``MATCH_PARAMETERS`` of ``node`` (ratio 0: none)."""
    ratio = float(node.get_parameter("ratio").value)
    return MatchOptions(ratio=ratio if ratio > 0 else None)


def ros_head(node: Node) -> "RosHead":
    """The :class:`~saccade_learner.head_ros.RosHead` configured by the ``HEAD_PARAMETERS`` of ``node``."""
    from saccade_learner.head_ros import RosHead  # noqa: PLC0415 (keeps this module light)

    p = node.get_parameter
    return RosHead(node, head_limits(node), joint_names=list(p("joint_names").value), settle_time=p("settle_time_s").value,
                   move_timeout=p("move_timeout_s").value, frame_timeout=p("frame_timeout_s").value,
                   image_reliability=str(p("image_reliability").value))  # fmt: skip


def head_limits(node: Node) -> HeadLimits:
    """The :class:`HeadLimits` given by the ``HEAD_PARAMETERS`` of ``node`` (``ValueError`` naming a bad one)."""
    pan = [float(v) for v in node.get_parameter("pan_limits_deg").value]
    tilt = [float(v) for v in node.get_parameter("tilt_limits_deg").value]
    for name, pair in (("pan_limits_deg", pan), ("tilt_limits_deg", tilt)):
        if len(pair) != 2 or not pair[0] < pair[1]:
            raise ValueError(f"{name} must be [min, max] with min < max, got {pair!r}")
    return HeadLimits(pan[0], pan[1], tilt[0], tilt[1], float(node.get_parameter("resolution_deg").value))


def log_outcome(logger: object, ok: bool, message: str, failure: str = "warning") -> None:
    """Log a request's outcome: info on success, else ``failure`` ("warning" or "error").

    Each severity has its own call site: rclpy refuses one call site logging at changing severities.
    """
    if ok:
        logger.info(message)  # type: ignore[attr-defined]
    elif failure == "error":
        logger.error(message)  # type: ignore[attr-defined]
    else:
        logger.warning(message)  # type: ignore[attr-defined]
