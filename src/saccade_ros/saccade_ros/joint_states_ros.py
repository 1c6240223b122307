"""``sensor_msgs/JointState`` for a pan-tilt head: radians (REP 103) on the wire, degrees in the core.

:func:`joint_state_message` (a measured state, degrees -> message), :func:`joint_state_command`
(a ``ptu/cmd`` message) and :func:`command_deg` (what a ``ptu/cmd`` message asks for, in degrees: the
driver's reading). Reading a state back: :func:`saccade_ros.messages.joint_positions_deg`. With
those two modules, every pan/tilt angle crossing the ROS boundary converts here.
"""

from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from saccade_core.units import degrees, radians

__all__ = ["command_deg", "joint_state_command", "joint_state_message"]

Pair = tuple[float | None, float | None]


def joint_state_message(
    joint_names: Sequence[str], position_deg: Sequence[float], velocity_deg: Sequence[float] | None = None,
    stamp: Time | None = None,
) -> JointState:  # fmt: skip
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
    pan: float | None, tilt: float | None, joint_names: Sequence[str] = ("ptu_pan", "ptu_tilt"),
    *, pan_speed: float | None = None, tilt_speed: float | None = None,
) -> JointState:  # fmt: skip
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


def command_deg(msg: JointState, joint_names: Sequence[str]) -> tuple[Pair, Pair]:
    """What a ``ptu/cmd`` message asks for: ``((pan, tilt), (pan_speed, tilt_speed))`` in degrees and deg/s, ``None`` for
    a joint (or a speed) left out.

    With ``name`` set, positions (and velocities, if any) are matched to ``joint_names`` by name
    and a joint left out keeps its position; without names, ``position`` must be ``[pan, tilt]``.
    ``velocity`` is empty or one speed per position (0: the unit's current speed).
    ``ValueError`` naming the problem if the message does not fit.
    """
    pan_name, tilt_name = joint_names
    positions, velocities, names = list(msg.position), list(msg.velocity), list(msg.name)
    if names:
        unknown = [n for n in names if n not in (pan_name, tilt_name)]
        if unknown or len(set(names)) != len(names):
            raise ValueError(f"joint names {names!r} must be distinct and among {[pan_name, tilt_name]!r}")
        if len(positions) != len(names):
            raise ValueError(f"{len(names)} joint names but {len(positions)} positions")
    else:
        if len(positions) != 2:
            raise ValueError(f"without joint names position must be [pan, tilt] (2 values), got {len(positions)}")
        names = [pan_name, tilt_name]
    if velocities and len(velocities) != len(positions):
        raise ValueError(f"velocity must be empty or have one value per position ({len(positions)}), got {len(velocities)}")
    target = dict(zip(names, (degrees(p) for p in positions), strict=True))
    speed = dict(zip(names, (degrees(v) for v in velocities), strict=False)) if velocities else {}
    return (target.get(pan_name), target.get(tilt_name)), (speed.get(pan_name), speed.get(tilt_name))
