"""The ROS boundary of the PTU driver: its state as ``sensor_msgs/JointState``, and ``ptu/cmd`` as a command.

:func:`joint_state_from_state` (measured state -> message, through
:func:`saccade_ros.joint_states_ros.joint_state_message`) and :func:`command_from_joint_state`
(``ptu/cmd`` message -> :class:`~saccade_ptu_driver.supervisor.PtuCommand`, degrees).
"""

from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from saccade_ros.joint_states_ros import joint_state_message
from saccade_ros.messages import command_deg

from .state import PtuState
from .supervisor import PtuCommand

__all__ = ["command_from_joint_state", "joint_state_from_state"]


def joint_state_from_state(state: PtuState, joint_names: Sequence[str], stamp: Time | None = None) -> JointState:
    """``JointState`` (radians, rad/s; velocity from measured positions) of ``state`` (degrees)."""
    return joint_state_message(joint_names, (state.pan, state.tilt), (state.pan_velocity, state.tilt_velocity), stamp)


def command_from_joint_state(msg: JointState, joint_names: Sequence[str]) -> PtuCommand:
    """The command a ``ptu/cmd`` message asks for, in degrees and deg/s (:func:`saccade_ros.messages.command_deg`:
    by name, a joint left out keeps its position; ``ValueError`` naming the problem if the message does not fit)."""
    command = command_deg(msg, joint_names)
    return PtuCommand(command.pan, command.tilt, command.pan_speed, command.tilt_speed)
