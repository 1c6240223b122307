"""The one reading of ``ptu/cmd`` (saccade_ros.messages.command_deg): the rules, the same for the driver and the observer."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from saccade_ptu_driver.joint_state_ros import command_from_joint_state
from saccade_ptu_driver.supervisor import PtuCommand
from saccade_ros.joint_states_ros import joint_state_command
from saccade_ros.messages import JointCommand, command_deg, command_target_deg

NAMES = ("ptu_pan", "ptu_tilt")


def test_by_order_by_name_and_with_speeds_in_degrees() -> None:
    by_order = JointState(position=[math.radians(10.0), math.radians(-5.0)], velocity=[math.radians(20.0), 0.0])
    assert command_deg(by_order, NAMES) == pytest.approx(JointCommand(10.0, -5.0, 20.0, 0.0))
    tilt_only = JointState(name=["ptu_tilt"], position=[math.radians(3.0)])
    assert command_deg(tilt_only, NAMES) == JointCommand(None, pytest.approx(3.0), None, None)
    reversed_names = JointState(name=["ptu_tilt", "ptu_pan"], position=[0.2, 0.1])
    assert command_deg(reversed_names, NAMES) == pytest.approx(JointCommand(math.degrees(0.1), math.degrees(0.2)))
    built = joint_state_command(0.1, None, NAMES, pan_speed=0.2)
    assert command_deg(built, NAMES) == JointCommand(pytest.approx(math.degrees(0.1)), None, pytest.approx(math.degrees(0.2)), None)


@pytest.mark.parametrize(
    ("msg", "words"),
    [
        (JointState(position=[0.1]), r"without joint names position must be \[pan, tilt\] \(2 values\), got 1"),
        (JointState(position=[0.1, 0.2, 0.3]), r"\(2 values\), got 3"),
        (JointState(name=["elbow"], position=[0.1]), "'elbow'"),
        (JointState(name=["ptu_pan", "elbow"], position=[0.1, 0.2]), "'elbow'"),  # another group: refused, not half-read
        (JointState(name=["ptu_pan", "ptu_pan"], position=[0.1, 0.2]), "distinct"),
        (JointState(name=["ptu_pan"], position=[0.1, 0.2]), "1 joint names but 2 positions"),
        (JointState(position=[0.1, 0.2], velocity=[1.0]), "one value per position"),
        (JointState(position=[math.nan, 0.2]), r"ptu_pan position \(rad\) must be finite, got nan"),
        (JointState(name=["ptu_tilt"], position=[math.inf]), r"ptu_tilt position \(rad\) must be finite, got inf"),
        (JointState(position=[0.1, 0.2], velocity=[0.0, -math.inf]), r"ptu_tilt velocity \(rad/s\) must be finite, got -inf"),
    ],
)
def test_a_message_that_does_not_fit_is_refused_naming_the_problem(msg: JointState, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        command_deg(msg, NAMES)
    with pytest.raises(ValueError, match=words):  # the driver refuses it ...
        command_from_joint_state(msg, NAMES)
    with pytest.raises(ValueError, match=words):  # ... and the observer does not take it for a saccade's target
        command_target_deg(msg, NAMES)


def test_driver_and_observer_read_the_same_targets_from_live_and_bag_messages() -> None:
    live = JointState(name=["ptu_tilt"], position=[math.radians(-7.5)])
    decoded = SimpleNamespace(name=["ptu_tilt"], position=np.array([math.radians(-7.5)]), velocity=np.array([]))  # a bag's
    for msg in (live, decoded):
        pan, tilt = command_target_deg(msg, NAMES)
        assert math.isnan(pan) and tilt == pytest.approx(-7.5)
        assert command_from_joint_state(msg, NAMES) == PtuCommand(None, pytest.approx(-7.5), None, None)
