"""Every saccade_interfaces type round-trips through a real service/action/topic between two processes."""

from __future__ import annotations

import math
import pathlib

import pytest
from rclpy.action import ActionClient
from rosclient import client_node, spin_until
from rosproc import node_process

from saccade_interfaces.action import Explore
from saccade_interfaces.msg import MotionVector, Saccade
from saccade_interfaces.srv import CenterFeature, Train

pytestmark = pytest.mark.ros
SERVER = str(pathlib.Path(__file__).with_name("echo_server.py"))


@pytest.fixture
def server(ros_domain_id: int):  # type: ignore[no-untyped-def]
    with node_process([SERVER], ros_domain_id) as proc:
        yield proc


def _call(node, executor, srv_type, name, request):  # type: ignore[no-untyped-def]
    client = node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=15.0), f"service {name} did not appear"
    future = client.call_async(request)
    assert spin_until(executor, future.done, 10.0), f"no answer from {name}"
    return future.result()


def test_center_feature_and_train_services(server, ros_domain_id: int) -> None:  # type: ignore[no-untyped-def]
    with client_node("roundtrip_client", ros_domain_id) as (node, executor):
        req = CenterFeature.Request()
        assert req.execute and req.verify and not req.has_right_pixel  # documented defaults
        req.left_pixel.x, req.left_pixel.y = 123.0, -45.0
        req.has_right_pixel = True
        req.right_pixel.x = 99.5
        req.random_feature = True
        res = _call(node, executor, CenterFeature, "center_feature", req)
        assert res.target_pan == pytest.approx(math.radians(12.3))
        assert res.target_tilt == pytest.approx(math.radians(-4.5))
        assert res.predicted_error == pytest.approx(99.5)
        assert res.achieved_error == pytest.approx(0.5)
        assert (res.iterations, res.evaluations, res.success) == (17, 153, True)
        assert res.message == "random=True"

        treq = Train.Request()
        assert (treq.prototypes, treq.neighbours, treq.kernel_scale) == (16000, 40, 1.0)
        treq.dataset = "/tmp/ds1"
        treq.kernel_scale = 0.8
        tres = _call(node, executor, Train, "train", treq)
        assert tres.model_path == "/tmp/ds1.model"
        assert tres.train_rms == pytest.approx(1.6)
        assert math.isnan(tres.heldout_rms)
        assert tres.samples == 16040 and tres.success and tres.message == "trained"


def test_explore_action_feedback_and_result(server, ros_domain_id: int) -> None:  # type: ignore[no-untyped-def]
    with client_node("roundtrip_action_client", ros_domain_id) as (node, executor):
        client = ActionClient(node, Explore, "explore")
        assert client.wait_for_server(timeout_sec=15.0)
        feedback: list[Explore.Feedback] = []
        goal = Explore.Goal(saccades=5, dataset="/tmp/explore.samples")
        send = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback))
        assert spin_until(executor, send.done, 10.0)
        handle = send.result()
        assert handle.accepted
        result_future = handle.get_result_async()
        assert spin_until(executor, result_future.done, 10.0)
        result = result_future.result().result
        assert (result.saccades_done, result.samples, result.success) == (5, 500, True)
        assert result.dataset == "/tmp/explore.samples"
        assert feedback, "no feedback arrived"
        assert feedback[-1].saccades_done <= 5 and feedback[-1].last_saccade_samples == 100
        assert all(f.samples == 100 * f.saccades_done for f in feedback)


def test_saccade_message_roundtrip(server, ros_domain_id: int) -> None:  # type: ignore[no-untyped-def]
    with client_node("roundtrip_topic_client", ros_domain_id) as (node, executor):
        got: list[Saccade] = []
        node.create_subscription(Saccade, "saccades_out", got.append, 10)
        pub = node.create_publisher(Saccade, "saccades_in", 10)
        msg = Saccade()
        msg.header.frame_id = "base_link"
        msg.kind = Saccade.KIND_CENTER
        msg.start_stamp.sec, msg.end_stamp.sec = 10, 11
        msg.start_pan, msg.start_tilt, msg.target_pan, msg.target_tilt = 0.1, -0.2, 0.3, 0.05
        msg.reached_pan, msg.reached_tilt = 0.2999, 0.0501
        msg.motion_vectors = [MotionVector(left_before_x=float(i), right_after_y=-float(i)) for i in range(3)]
        msg.predicted_error, msg.achieved_error, msg.success, msg.message = 1.5, 2.5, True, "ok"
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0, 15.0)
        assert spin_until(executor, lambda: node.count_publishers("saccades_out") > 0, 15.0)

        def published_and_got() -> bool:
            if not got:
                pub.publish(msg)
            return bool(got)

        assert spin_until(executor, published_and_got, 15.0), "echoed Saccade never arrived"
        back = got[0]
        assert back == msg
