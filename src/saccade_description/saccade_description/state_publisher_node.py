"""The ``state_publisher`` node: the head's robot model and TF, and the self-calibrated (learned) camera frames.

The same tree as ``robot_state_publisher`` makes from the same URDF (docs/robot.md):
``robot_description`` (std_msgs/String, transient local) holds the URDF, generated from ``rig``
(:func:`saccade_description.urdf.head_urdf`) or read from ``urdf_file``; ``/tf_static`` (transient
local, as tf2's static broadcaster) the fixed joints; ``/tf`` the moving joints of every
``joint_states`` message, stamped with its stamp. ``frame_prefix`` goes before every frame id, as
``robot_state_publisher``'s parameter of that name.

The learned frames: the head geometry of the forward model in ``model_path`` (the controller's
model file; checked for a newer one every 2 s) as ``learned/left_camera_optical_frame`` and
``learned/right_camera_optical_frame`` under the tilt link, on ``/tf_static`` with the fixed joints,
scaled to metres by ``baseline_m`` (0: the robot model's baseline)
(:func:`saccade_description.learned_frames.learned_frames_in_tree`). With ``publish_robot`` false the
node publishes only those, beside a ``robot_state_publisher`` that publishes the model.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from saccade_description.frames import check_prefix
from saccade_description.learned_frames import learned_frames_in_tree
from saccade_description.robot_tree import RobotTree, Transform, UrdfError
from saccade_description.tf_ros import LATCHED_QOS, TF_QOS, TF_STATIC_QOS, tf_message
from saccade_description.urdf import head_urdf
from saccade_model.forward_model import ForwardModel, ModelFileError
from saccade_ros.endpoints import LATCHED, RELIABLE, EndpointTable, publishes, subscribes
from saccade_ros.node import spin_node
from saccade_ros.parameters import ParameterTable, declare, floats, text
from saccade_sim.config_io import ConfigError
from saccade_sim.rig import load_rig

__all__ = ["ENDPOINTS", "PARAMETERS", "StatePublisherNode", "main"]

NODE_NAME = "state_publisher"
_MODEL_POLL_S = 2.0

PARAMETERS: ParameterTable = (
    ("rig", "bumblebee_ptu_d46", text("rig file (config/rigs name or path) the robot model is generated from")),
    ("urdf_file", "", text("a URDF file to publish instead of the one generated from rig (e.g. xacro's output)")),
    ("frame_prefix", "", text("put before every frame id, e.g. 'left_head/' (as robot_state_publisher's frame_prefix)")),
    (
        "joint_names",
        ["ptu_pan", "ptu_tilt"],
        text("the pan and tilt joints, as joint_states names them: the generated model's joint names, and the joints the learned frames are placed by"),
    ),
    ("publish_robot", True, text("publish robot_description and the model's TF; false: only the learned frames (beside robot_state_publisher)")),
    (
        "model_path",
        "data/forward.model",
        text("forward-model file whose head geometry gives the learned camera frames (the controller's; '' for none); reloaded when it changes"),
    ),
    (
        "baseline_m",
        0.0,
        floats(
            "the known length that scales the learned frames to metres; 0: the robot model's baseline (for a camera_info: -P[3] / P[0] of the right camera)",
            0.0,
            10.0,
        ),
    ),
)

ENDPOINTS: EndpointTable = (
    publishes("/tf_static", "tf2_msgs/msg/TFMessage", LATCHED, "the fixed joints, and the learned camera frames under the tilt link"),
    publishes("robot_description", "std_msgs/msg/String", LATCHED, "the URDF generated from the rig", "publish_robot true"),
    publishes("/tf", "tf2_msgs/msg/TFMessage", RELIABLE.format(depth=100), "the pan and tilt joints, stamped as their joint_states", "publish_robot true"),
    subscribes("joint_states", "sensor_msgs/msg/JointState", RELIABLE.format(depth=10), "the head's measured joints, rad", "publish_robot true"),
)


class StatePublisherNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)  # type: ignore[arg-type]
        declare(self, PARAMETERS)
        p = self.get_parameter
        self.prefix = check_prefix(str(p("frame_prefix").value))
        names = [str(n) for n in p("joint_names").value]
        if len(names) != 2:
            raise ValueError(f"joint_names must name the pan and the tilt joint, got {names!r}")
        self.joint_names = (names[0], names[1])
        urdf_file = str(p("urdf_file").value)
        description = Path(os.path.expanduser(urdf_file)).read_text() if urdf_file else head_urdf(load_rig(str(p("rig").value)), joint_names=self.joint_names)
        self.tree = RobotTree.from_urdf(description)
        for name in self.joint_names:
            self.tree.joint(name)  # KeyError naming the joints the model has
        self.publish_robot = bool(p("publish_robot").value)
        self._learned: list[Transform] = []
        self._model_mtime: float | None = None
        self._last_stamp: tuple[int, int] | None = None
        self._static = self.create_publisher(TFMessage, "/tf_static", TF_STATIC_QOS)
        if self.publish_robot:
            self._description = self.create_publisher(String, "robot_description", LATCHED_QOS)
            self._description.publish(String(data=description))
            self._tf = self.create_publisher(TFMessage, "/tf", TF_QOS)
            self.create_subscription(JointState, "joint_states", self._on_joint_states, 10)
        self._load_model_if_changed()
        self._publish_static()
        self.create_timer(_MODEL_POLL_S, self._load_model_if_changed)
        moving = [j.name for j in self.tree.moving_joints]
        self.get_logger().info(
            f"ready: robot {self.tree.name!r}, root {self.prefix}{self.tree.root}, moving joints {moving}"
            f"{'' if self.publish_robot else ' (learned frames only)'}"
        )

    def _publish_static(self) -> None:
        fixed = self.tree.fixed_transforms() if self.publish_robot else []
        self._static.publish(tf_message([*fixed, *self._learned], self.get_clock().now().to_msg(), self.prefix))

    def _on_joint_states(self, msg: JointState) -> None:
        stamp = (int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
        if stamp == self._last_stamp:  # tf2 warns of repeated data for the same stamp
            return
        positions = {str(n): float(v) for n, v in zip(msg.name, msg.position)}
        transforms = self.tree.moving_transforms(positions)
        if transforms:
            self._last_stamp = stamp
            self._tf.publish(tf_message(transforms, msg.header.stamp, self.prefix))

    def _load_model_if_changed(self) -> None:
        setting = str(self.get_parameter("model_path").value)
        if not setting:
            return
        path = Path(os.path.expanduser(setting)).absolute()
        try:
            mtime = path.stat().st_mtime
        except FileNotFoundError:
            return
        if mtime == self._model_mtime:
            return
        self._model_mtime = mtime
        try:
            geometry = ForwardModel.load(path).geometry_
        except ModelFileError as error:
            self.get_logger().error(f"cannot load the model for the learned frames: {error}")
            return
        if geometry is None:
            self.get_logger().warning(f"{path} holds no head geometry (trained without one): no learned frames")
            return
        try:
            poses, self._learned = learned_frames_in_tree(self.tree, geometry, *self.joint_names, float(self.get_parameter("baseline_m").value))
        except ValueError as error:
            self.get_logger().error(f"cannot place the learned frames: {error}")
            return
        self._publish_static()
        self.get_logger().info(
            f"learned frames from {path}: baseline {poses.baseline_m:.4f} m, left camera at "
            f"{[round(float(v), 4) for v in poses.left.translation]} m in the tilt link"
        )


def main(args: Sequence[str] | None = None) -> int:
    """Entry point: spin the node until Ctrl-C."""
    return spin_node(StatePublisherNode, NODE_NAME, args, threads=1, errors=(ConfigError, UrdfError, KeyError, OSError))


if __name__ == "__main__":
    raise SystemExit(main())
