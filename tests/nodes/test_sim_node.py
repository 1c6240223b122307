"""The sim node with the ptu_driver node on its pty: stereo topics, camera_info, rendering that follows the PTU."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from node_helpers import LATCHED, Collector, stamp_ns
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosclient import client_node, spin_until
from rosproc import node_process
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Bool, String

from saccade_ros.joint_states_ros import joint_state_command
from saccade_ros.messages import image_from_message
from saccade_sim.render import Renderer
from saccade_sim.rig import load_rig
from saccade_sim.scene import load_scene

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SCENE = "lab"
RELIABLE_IMAGES = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)


def test_sim_publishes_stereo_pairs_that_follow_the_ptu_commanded_through_the_driver(tmp_path: Path, ros_domain_id: int) -> None:
    link = tmp_path / "ptu"
    sim = [
        "-m",
        "saccade_sim.sim_node",
        "--ros-args",
        "-p",
        f"pty_link:={link}",
        "-p",
        f"scene:={SCENE}",
        "-p",
        "rate_hz:=10.0",
        "-p",
        "noise:=false",
        "-p",
        "publish_ground_truth:=true",
    ]
    driver = ["-m", "saccade_ptu_driver.ptu_driver_node", "--ros-args", "-p", f"port:={link}", "-p", "default_speed_deg_s:=60.0"]
    rig = load_rig("bumblebee_ptu_d46")
    received: dict[str, list[Image]] = {}
    with node_process(sim, ros_domain_id), node_process(driver, ros_domain_id), client_node("sim_test", ros_domain_id) as (node, executor):
        images = {side: Collector() for side in ("left", "right")}
        infos = {side: Collector() for side in ("left", "right")}
        sensor_data = Collector()  # a best-effort (sensor-data QoS) subscriber is served too
        node.create_subscription(Image, "stereo/left/image_raw", sensor_data, qos_profile_sensor_data)
        for side in ("left", "right"):
            node.create_subscription(Image, f"stereo/{side}/image_raw", images[side], RELIABLE_IMAGES)
            node.create_subscription(CameraInfo, f"stereo/{side}/camera_info", infos[side], 10)
        port, moving, joints, truth = Collector(), Collector(), Collector(), Collector()
        node.create_subscription(String, "sim/ptu_port", port, LATCHED)
        node.create_subscription(Bool, "ptu/moving", moving, LATCHED)
        node.create_subscription(JointState, "joint_states", joints, 10)
        node.create_subscription(JointState, "sim/ground_truth_joint_states", truth, 10)
        cmd = node.create_publisher(JointState, "ptu/cmd", 1)

        def at_rest() -> bool:
            return moving.last is not None and not moving.last.data and joints.last is not None

        assert spin_until(executor, lambda: len(images["left"].messages) >= 3 and at_rest(), 40.0), "no images or driver"
        assert spin_until(executor, lambda: len(sensor_data.messages) >= 1, 5.0), "no image for a sensor-data subscriber"
        assert spin_until(executor, lambda: port.last is not None, 10.0), "sim/ptu_port never latched"  # its own match
        assert port.last.data == str(link)
        before = images["left"].last
        rest_pose = tuple(joints.last.position)
        t = time.monotonic()
        assert spin_until(executor, lambda: cmd.get_subscription_count() > 0, 10.0)
        cmd.publish(joint_state_command(math.radians(12.0), math.radians(-4.0)))
        assert spin_until(executor, lambda: any(m.data for m in moving.since(t)), 10.0), "never moved"
        assert spin_until(executor, at_rest, 10.0), "never stopped"
        stopped = time.monotonic()
        assert spin_until(executor, lambda: len(images["left"].since(stopped)) >= 2 and len(images["right"].since(stopped)) >= 2, 10.0)
        after = images["left"].since(stopped)[-1]
        after_pose = tuple(joints.last.position)
        same_tick = lambda: [m for m in truth.messages if stamp_ns(m) == stamp_ns(after)]
        assert spin_until(executor, same_tick, 5.0), "no ground truth with the image's stamp"
        true_pose = tuple(same_tick()[0].position)
        received = {side: images[side].messages for side in images}
        info_msgs = {side: infos[side].messages for side in infos}

    # Both images of a pair carry one stamp, their camera_info too; a reliable subscriber gets every
    # pair (the first and last may be cut off by the subscription's start and end).
    left_stamps = [stamp_ns(m) for m in received["left"]]
    right_stamps = {stamp_ns(m) for m in received["right"]}
    common = [s for s in left_stamps if s in right_stamps]
    assert len(common) >= 5 and len(set(left_stamps) ^ right_stamps) <= 2, (len(left_stamps), len(right_stamps), len(common))
    assert len(set(left_stamps)) == len(left_stamps) and left_stamps == sorted(left_stamps)
    for side in ("left", "right"):
        assert {stamp_ns(m) for m in info_msgs[side]} >= set(common[:-1])  # the last may still be on its way
        assert all(m.encoding == "mono8" and m.header.frame_id == f"{side}_camera_optical_frame" for m in received[side])

    # camera_info is the rig's intrinsics.
    for index, side in enumerate(("left", "right")):
        k = rig.cameras[index].intrinsics
        info = info_msgs[side][-1]
        assert (info.width, info.height) == k.image_size and info.distortion_model == "plumb_bob"
        assert list(info.k) == pytest.approx([k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1])
        assert list(info.d) == pytest.approx(list(k.distortion))
        assert info.p[3] == pytest.approx(-k.fx * rig.baseline_m if index else 0.0)

    # The driver reached the target; the sim's truth agrees; the images changed with the move and
    # are exactly what the renderer draws at the reached position, not at the old one.
    assert after_pose == pytest.approx((math.radians(12.0), math.radians(-4.0)), abs=math.radians(0.013))
    assert true_pose == pytest.approx(after_pose, abs=1e-6)  # the image's own state: the truth at its stamp
    first, last = image_from_message(before, "sensor_msgs/msg/Image").astype(np.int16), image_from_message(after, "sensor_msgs/msg/Image").astype(np.int16)
    assert np.abs(first - last).mean() > 10.0
    renderer = Renderer(rig, load_scene(SCENE))
    pan, tilt = (math.degrees(v) for v in after_pose)
    expected = renderer.render(0, pan, tilt, noise=False).astype(np.int16)
    old = renderer.render(0, *(math.degrees(v) for v in rest_pose), noise=False).astype(np.int16)
    assert np.abs(expected - last).mean() < 0.5
    assert np.abs(old - first).mean() < 0.5
