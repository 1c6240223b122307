"""``geometry_msgs/TransformStamped`` and ``tf2_msgs/TFMessage`` from the pure :class:`~saccade_description.robot_tree.Transform`,
and the QoS tf2 uses (``/tf``: reliable, volatile, depth 100; ``/tf_static``: reliable, transient local, depth 1)."""

from __future__ import annotations

from collections.abc import Iterable

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from saccade_description.robot_tree import Transform

__all__ = ["LATCHED_QOS", "TF_QOS", "TF_STATIC_QOS", "tf_message"]

TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
TF_STATIC_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED_QOS = TF_STATIC_QOS  # robot_description, as robot_state_publisher publishes it


def tf_message(transforms: Iterable[Transform], stamp: Time, prefix: str = "") -> TFMessage:
    """One ``TFMessage`` of ``transforms``, each stamped ``stamp``, ``prefix`` before every frame id."""
    out = TFMessage()
    for t in transforms:
        msg = TransformStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = prefix + t.parent
        msg.child_frame_id = prefix + t.child
        msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = t.translation
        q = msg.transform.rotation
        q.x, q.y, q.z, q.w = t.quaternion
        out.transforms.append(msg)
    return out
