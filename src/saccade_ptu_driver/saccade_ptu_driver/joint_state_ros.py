"""The ROS boundary of the PTU driver: its state as ``sensor_msgs/JointState``, and ``ptu/cmd`` as a command.

:func:`joint_state_from_state` (measured state -> message, through
:func:`saccade_ros.joint_states_ros.joint_state_message`) and :func:`command_from_joint_state`
(``ptu/cmd`` message -> :class:`~saccade_ptu_driver.supervisor.PtuCommand`, degrees).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from saccade_ros.joint_states_ros import joint_state_message

from .state import PtuState
from .supervisor import PtuCommand

__all__ = ["command_from_joint_state", "joint_state_from_state"]


def joint_state_from_state(state: PtuState, joint_names: Sequence[str], stamp: Time | None = None) -> JointState:
    """``JointState`` (radians, rad/s; velocity from measured positions) of ``state`` (degrees)."""
    return joint_state_message(joint_names, (state.pan, state.tilt), (state.pan_velocity, state.tilt_velocity), stamp)


def command_from_joint_state(msg: JointState, joint_names: Sequence[str]) -> PtuCommand:
    """The command a ``ptu/cmd`` message asks for, in degrees and deg/s.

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
    target = dict(zip(names, (math.degrees(p) for p in positions), strict=True))
    speed = dict(zip(names, (math.degrees(v) for v in velocities), strict=False)) if velocities else {}
    return PtuCommand(target.get(pan_name), target.get(tilt_name), speed.get(pan_name), speed.get(tilt_name))
