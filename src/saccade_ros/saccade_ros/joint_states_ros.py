"""``sensor_msgs/JointState`` for a pan-tilt head: radians (REP 103) on the wire, degrees in the core.

:func:`joint_state_message` (a measured state, degrees -> message) and :func:`joint_state_command`
(a ``ptu/cmd`` message). Reading them back: :func:`saccade_ros.messages.joint_positions_deg` (a state)
and :func:`saccade_ros.messages.command_deg` (the one reading of ``ptu/cmd``). With those two modules,
every pan/tilt angle crossing the ROS boundary converts here.
"""

from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from saccade_core.units import radians

__all__ = ["joint_state_command", "joint_state_message"]


def joint_state_message(
    joint_names: Sequence[str],
    position_deg: Sequence[float],
    velocity_deg: Sequence[float] | None = None,
    stamp: Time | None = None,
) -> JointState:
    """``JointState`` of a measured state: ``position_deg`` (pan, tilt) degrees and ``velocity_deg`` deg/s, in radians."""
    msg = JointState()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.name = list(joint_names)
    msg.position = [radians(float(v)) for v in position_deg]
    if velocity_deg is not None:
        msg.velocity = [radians(float(v)) for v in velocity_deg]
    return msg


def joint_state_command(
    pan: float | None,
    tilt: float | None,
    joint_names: Sequence[str] = ("ptu_pan", "ptu_tilt"),
    *,
    pan_speed: float | None = None,
    tilt_speed: float | None = None,
) -> JointState:
    """A ``ptu/cmd`` message: targets in radians, optional speeds in rad/s (``None``: axis left out)."""
    msg = JointState()
    for name, target, speed in zip(joint_names, (pan, tilt), (pan_speed, tilt_speed), strict=True):
        if target is not None:
            msg.name.append(name)
            msg.position.append(float(target))
            msg.velocity.append(float(speed) if speed is not None else 0.0)
    if pan_speed is None and tilt_speed is None:
        msg.velocity = []
    return msg
