"""The head's parameters, shared by every node that drives the head (the learner, the controller), and its RosHead.

Each node lists its parameters once in a :data:`saccade_ros.parameters.ParameterTable` and declares them
with :func:`saccade_ros.parameters.declare`: an out-of-range number or a value that is not allowed is
refused, with the range or the allowed values in the message, at start-up and at run time.
"""

from __future__ import annotations

from rclpy.node import Node

from saccade_ros.head_ros import RosHead
from saccade_ros.parameters import Choice, ParameterTable, choice, floats, text

__all__ = ["HEAD_PARAMETERS", "log_outcome", "ros_head"]


# The head's reachable states come from the unit (our driver's latched ptu/limits), else from a URDF's joint limits; these
# narrow them, and are the range itself with a driver that publishes no ptu/limits and no URDF (saccade_ros.limit_sources).
_WHOLE = [-360.0, 360.0]
HEAD_PARAMETERS: ParameterTable = (
    ("joint_names", ["ptu_pan", "ptu_tilt"], text("pan and tilt joint names in joint_states, ptu/cmd and the URDF")),
    (
        "base_frame_id",
        "base_link",
        text("frame id of the saccades messages: the PTU's base link in the robot model (saccade_description; e.g. 'left_head/base_link' with a frame prefix)"),
    ),
    (
        "pan_limits_deg",
        _WHOLE,
        text(
            "pan range [min, max], deg: narrows the unit's (ptu/limits) or the URDF's joint limits; "
            "with a driver that publishes neither, the range itself; [-360, 360]: not given"
        ),
    ),
    ("tilt_limits_deg", _WHOLE, text("tilt range [min, max], deg, as pan_limits_deg; [-360, 360]: not given")),
    ("resolution_deg", 0.0, floats("PTU step, deg; 0: the unit's (ptu/limits), else learned from the joint_states positions", 0.0, 1.0)),
    (
        "urdf_path",
        "",
        text(
            "URDF file whose joint limits (joint_names) are the range when the driver publishes no ptu/limits; '': the robot_description topic's, if one comes"
        ),
    ),
    (
        "limits_timeout_s",
        5.0,
        floats("wait this long after the driver's first joint_states for its ptu/limits before taking the URDF's or the parameters' range, s", 0.0, 120.0),
    ),
    (
        "stereo_tolerance_s",
        0.0,
        floats("largest stamp difference of a left and a right image that make a pair, s; 0: half the measured frame interval", 0.0, 1.0),
    ),
    ("settle_time_s", 0.1, floats("the state must stay at the target this long to count as settled, s", 0.0, 5.0)),
    ("move_timeout_s", 15.0, floats("longest wait for a move to settle, s", 0.5, 120.0)),
    ("frame_timeout_s", 5.0, floats("longest wait for a fresh stereo pair, s", 0.1, 60.0)),
    ("image_reliability", "reliable", Choice("QoS reliability of the image subscriptions", ("reliable", "best_effort"))),
    (
        "image_transport",
        "raw",
        Choice(
            "images subscribed: 'raw' (stereo/*/image_raw) or 'compressed' (.../compressed, PNG or JPEG: for links slower than the raw stream)",
            ("raw", "compressed"),
        ),
    ),
    (
        "capture_trigger",
        True,
        text(
            "ask the camera for each captured pair on stereo/trigger (a camera in capture_mode "
            "on_request or stream_and_request exposes one at once; on a slow link only those cross "
            "it); harmless with a camera that does not listen: the stream's next pair is taken"
        ),
    ),
)


def ros_head(node: Node) -> RosHead:
    """The :class:`~saccade_ros.head_ros.RosHead` configured by the ``HEAD_PARAMETERS`` of ``node``."""

    p = node.get_parameter
    pan, tilt = _pair(node, "pan_limits_deg"), _pair(node, "tilt_limits_deg")
    resolution = float(p("resolution_deg").value)
    tolerance = float(p("stereo_tolerance_s").value)
    return RosHead(
        node,
        narrow_pan=None if pan == tuple(_WHOLE) else pan,
        narrow_tilt=None if tilt == tuple(_WHOLE) else tilt,
        resolution=resolution if resolution > 0 else None,
        urdf_path=str(p("urdf_path").value),
        limits_timeout=float(p("limits_timeout_s").value),
        stereo_tolerance=tolerance if tolerance > 0 else None,
        joint_names=list(p("joint_names").value),
        settle_time=p("settle_time_s").value,
        move_timeout=p("move_timeout_s").value,
        frame_timeout=p("frame_timeout_s").value,
        image_reliability=choice(node, "image_reliability"),
        image_transport=choice(node, "image_transport"),
        trigger=bool(p("capture_trigger").value),
    )


def _pair(node: Node, name: str) -> tuple[float, float]:
    """A ``[min, max]`` parameter of ``node`` (``ValueError`` naming it when it is not one)."""
    pair = [float(v) for v in node.get_parameter(name).value]
    if len(pair) != 2 or not pair[0] < pair[1]:
        raise ValueError(f"{name} must be [min, max] with min < max, got {pair!r}")
    return pair[0], pair[1]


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
