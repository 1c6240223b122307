"""The sim node in a messy world, over real DDS: lost images not published (a triggered pair exposed again),
stamps with their jitter beside the true ones, JPEG'd pixels, the world's epoch, sim/change_scene; and the
emulator's motion profile the exposure windows follow."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosclient import client_node, spin_until
from rosproc import node_process, ros_env
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from world_helpers import block_energy_ratio

from saccade_ros.messages import image_from_message
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
WORLD = "frame_drops,stamp_jitter,compression,scene_change"


def _ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _sim(link: Path, *extra: str, overrides: str = "{frame_drops: {probability: 0.3}}") -> list[str]:
    return [
        "-m",
        "saccade_sim.sim_node",
        "--ros-args",
        "-p",
        f"pty_link:={link}",
        "-p",
        "publish_ground_truth:=true",
        "-p",
        f"world:={WORLD}",
        "-p",
        f"world_overrides:='{overrides}'",
        *extra,
    ]


@pytest.mark.ros
@pytest.mark.slow
def test_the_stream_loses_images_and_stamps_them_off_the_truth(tmp_path: Path, ros_domain_id: int) -> None:
    with node_process(_sim(tmp_path / "ptu", "-p", "rate_hz:=20.0"), ros_domain_id), client_node("world_test", ros_domain_id) as (node, executor):
        got: dict[str, list[Any]] = {"left": [], "right": [], "truth": [], "epoch": []}
        for side in ("left", "right"):
            node.create_subscription(Image, f"stereo/{side}/image_raw", got[side].append, RELIABLE)
        node.create_subscription(JointState, "sim/ground_truth_joint_states", got["truth"].append, 50)
        node.create_subscription(Header, "sim/world_epoch", got["epoch"].append, LATCHED)
        assert spin_until(executor, lambda: len(got["left"]) >= 3 and got["epoch"], 40.0), "no images or no epoch"
        first = len(got["truth"])
        assert spin_until(executor, lambda: len(got["truth"]) >= first + 60, 20.0)
        client = node.create_client(Trigger, "sim/change_scene")
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(Trigger.Request())
        assert spin_until(executor, future.done, 10.0)
        answer = future.result()
    assert got["epoch"][0].frame_id == WORLD
    assert answer.success and answer.message.startswith("moved ") and "light x0.7" in answer.message
    truth = sorted(_ns(m) for m in got["truth"][first:])
    span = (truth[0], truth[-1])
    for side in ("left", "right"):
        stamps = [_ns(m) for m in got[side] if span[0] + 50_000_000 <= _ns(m) <= span[1] - 50_000_000]
        share = len(stamps) / (len(truth) - 2 * 50_000_000 / np.median(np.diff(truth)))
        assert 0.5 < share < 0.9, (side, share)  # 30 % of each camera's images are lost
        offsets = np.array([min(abs(s - t) for t in truth) for s in stamps]) * 1e-9  # the stamp against the true exposure start
        assert 0.0005 < offsets.mean() < 0.012 and offsets.min() > 0.0
    assert {_ns(m) for m in got["left"]} != {_ns(m) for m in got["right"]}  # each camera's own losses and stamps
    image = image_from_message(got["left"][-1], "sensor_msgs/msg/Image")
    assert block_energy_ratio(image) > 1.1  # the pixels came through JPEG


@pytest.mark.ros
@pytest.mark.slow
def test_a_triggered_pair_is_exposed_again_until_it_arrives_and_exposed_after_it_was_asked_for(tmp_path: Path, ros_domain_id: int) -> None:
    # a 20 ms exposure and stamps within 0.5 ms of the true exposure start: a pair exposed over a window that ended
    # when the trigger arrived would be stamped about 20 ms before it was asked for
    overrides = "{frame_drops: {probability: 0.3}, exposure_s: 0.02, stamp_jitter: {std_s: 0.0005, offset_s: 0.0}}"
    args = _sim(tmp_path / "ptu", "-p", "capture_mode:=on_request", "-p", "rate_hz:=5.0", overrides=overrides)
    asked: list[int] = []
    with node_process(args, ros_domain_id), client_node("trigger_test", ros_domain_id) as (node, executor):
        got: dict[str, list[Any]] = {"left": [], "right": []}
        arrived: list[int] = []  # when each left image came

        def on_left(msg: Any) -> None:
            arrived.append(node.get_clock().now().nanoseconds)
            got["left"].append(msg)

        node.create_subscription(Image, "stereo/left/image_raw", on_left, RELIABLE)
        node.create_subscription(Image, "stereo/right/image_raw", got["right"].append, RELIABLE)
        trigger = node.create_publisher(Header, "stereo/trigger", QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        assert spin_until(executor, lambda: trigger.get_subscription_count() > 0 and node.count_publishers("stereo/left/image_raw") > 0, 40.0)
        time.sleep(1.0)  # the image subscriptions matched
        for count in range(1, 9):
            asked.append(node.get_clock().now().nanoseconds)
            trigger.publish(Header())
            assert spin_until(executor, lambda c=count: len(got["left"]) >= c and len(got["right"]) >= c, 10.0), f"pair {count} never came"
            spin_until(executor, lambda: False, 0.15)
    assert len(got["left"]) == len(got["right"]) == 8  # every request answered by one whole pair, lost images exposed again
    for side in ("left", "right"):
        early = [(_ns(m) - sent) * 1e-9 for m, sent in zip(got[side], asked, strict=True)]
        assert min(early) > -0.002, (side, early)  # exposed after it was asked for, as a triggered camera exposes
    # and delivered once its 20 ms exposure has passed, as a camera delivers a frame once it is read out
    delivered = [(a - sent) * 1e-9 for a, sent in zip(arrived, asked, strict=True)]
    assert min(delivered) >= 0.019, delivered


def test_the_emulators_motion_profile_is_known_through_the_window() -> None:
    """The node's exposure windows read the emulated unit's plan at any instant, ahead of now too."""
    now = [100.0]
    emulator = PtuEmulator(EmulatorConfig(baudrate=None), clock=lambda: now[0])
    emulator.unit.receive("PP2000 ", now[0])
    ahead = [emulator.state_at(100.0 + dt).pan_positions for dt in (0.0, 0.1, 0.2, 0.4, 5.0)]
    assert ahead[0] == 0.0 and ahead[1] < ahead[2] < ahead[3] < ahead[4] == 2000.0
    now[0] = 100.2
    assert emulator.state().pan_positions == pytest.approx(ahead[2])
    assert emulator.now() == 100.2


@pytest.mark.ros
@pytest.mark.parametrize(
    ("setting", "words"),
    [
        ("world:=sparkles", "unknown world 'sparkles'"),
        ("world_overrides:='{compression: {quality: 500}}'", "key 'compression.quality' (JPEG quality) must be an integer in [1, 100], got 500"),
    ],
)
def test_a_bad_world_stops_the_node_naming_it(tmp_path: Path, ros_domain_id: int, setting: str, words: str) -> None:
    args = [sys.executable, "-m", "saccade_sim.sim_node", "--ros-args", "-p", f"pty_link:={tmp_path / 'ptu'}", "-p", setting]
    done = subprocess.run(args, env=ros_env(ros_domain_id), capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 2, done.stdout + done.stderr
    assert words in done.stdout + done.stderr
