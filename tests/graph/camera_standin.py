"""A stand-in for a third-party camera driver: one process per camera, each stamping its own frames.

    python -m camera_standin --ros-args -p side:=left -p clock_offset_s:=-1000.0

Republishes ``sim/SIDE/image_raw`` (the simulator's mono8 images) on ``stereo/SIDE/image_raw`` as
``rgb8``, stamped with this process' own clock when the frame arrives plus ``clock_offset_s`` (a
camera's hardware clock): left and right stamps then differ by the two processes' delivery jitter,
as with two USB cameras, and lie in another clock than the nodes' when an offset is given. With
``restamp`` false each frame keeps the simulator's stamp (the pair's halves then pair exactly).
While the file ``cover_file`` exists (parameter; empty: never) the lens is capped: each frame goes out
blank instead, in ``cover_encoding``: ``mono8`` uniform grey, or ``yuv422`` all zeros.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Image


def main() -> None:
    rclpy.init(args=sys.argv)
    node = Node("camera_standin")
    side = str(node.declare_parameter("side", "left").value)
    offset = float(node.declare_parameter("clock_offset_s", 0.0).value)
    cover_file = str(node.declare_parameter("cover_file", "").value)
    cover_encoding = str(node.declare_parameter("cover_encoding", "mono8").value)
    restamp = bool(node.declare_parameter("restamp", True).value)
    reliable = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)  # what the learner subscribes by default
    pub = node.create_publisher(Image, f"stereo/{side}/image_raw", reliable)

    def relay(msg: Image) -> None:
        grey = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.step)[:, : msg.width]
        out = Image(height=msg.height, width=msg.width, encoding="rgb8", is_bigendian=0, step=3 * msg.width)
        out.data = np.repeat(grey[:, :, None], 3, axis=2).tobytes()
        if cover_file and os.path.exists(cover_file):
            blank = {"mono8": (1, 128), "yuv422": (2, 0)}[cover_encoding]
            out.encoding, out.step = cover_encoding, blank[0] * msg.width
            out.data = bytes([blank[1]]) * (out.step * msg.height)
        out.header.frame_id = f"{side}_camera"
        out.header.stamp = (node.get_clock().now() + Duration(seconds=offset)).to_msg() if restamp else msg.header.stamp
        pub.publish(out)

    node.create_subscription(Image, f"sim/{side}/image_raw", relay, qos_profile_sensor_data)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
