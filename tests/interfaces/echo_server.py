"""A node offering every saccade_interfaces type, answering with values derived from the request.

Used by test_roundtrip.py as the far end of a real DDS link (a separate process).
"""

from __future__ import annotations

import math

import rclpy
from rclpy.action import ActionServer
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

from saccade_interfaces.action import Explore
from saccade_interfaces.msg import Saccade
from saccade_interfaces.srv import CenterFeature, Train


class EchoServer(Node):
    def __init__(self) -> None:
        super().__init__("interfaces_echo_server")
        self.create_service(CenterFeature, "center_feature", self.on_center)
        self.create_service(Train, "train", self.on_train)
        self._action = ActionServer(self, Explore, "explore", self.on_explore)
        self._pub = self.create_publisher(Saccade, "saccades_out", 10)
        self.create_subscription(Saccade, "saccades_in", self._pub.publish, 10)
        self.get_logger().info("echo server ready")

    def on_center(self, req: CenterFeature.Request, res: CenterFeature.Response) -> CenterFeature.Response:
        res.target_pan = math.radians(req.left_pixel.x / 10.0)
        res.target_tilt = math.radians(req.left_pixel.y / 10.0)
        res.predicted_error = float(req.right_pixel.x) if req.has_right_pixel else -1.0
        res.achieved_error = float("nan") if not req.verify else 0.5
        res.iterations = 17
        res.evaluations = 17 * 9
        res.success = req.execute
        res.message = f"random={req.random_feature}"
        return res

    def on_train(self, req: Train.Request, res: Train.Response) -> Train.Response:
        res.model_path = req.dataset + ".model"
        res.train_rms = req.kernel_scale * 2.0
        res.heldout_rms = float("nan")
        res.samples = req.prototypes + req.neighbours
        res.success = True
        res.message = "trained"
        return res

    def on_explore(self, goal_handle):  # type: ignore[no-untyped-def]
        n = goal_handle.request.saccades
        for i in range(n):
            fb = Explore.Feedback(saccades_done=i + 1, samples=100 * (i + 1), last_saccade_samples=100, pan=0.1 * i, tilt=-0.1 * i)
            goal_handle.publish_feedback(fb)
        goal_handle.succeed()
        return Explore.Result(saccades_done=n, samples=100 * n, dataset=goal_handle.request.dataset, success=True, message="explored")


def main() -> None:
    rclpy.init()
    node = EchoServer()
    executor = MultiThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
