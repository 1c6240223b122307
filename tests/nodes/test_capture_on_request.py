"""Pairs on request and compressed images: what a slow link between robot and workstation needs, over real DDS.

The sim in ``capture_mode:=on_request`` publishes nothing until asked on ``stereo/trigger``; a
:class:`RosHead` with ``trigger=True`` and ``image_transport="compressed"`` asks once per capture and
gets the pair exposed after it, as PNG that decodes to exactly the raw pixels of the same exposure.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import cv2
import numpy as np
import pytest
import rclpy
from node_helpers import Collector, stamp_ns
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosproc import node_process
from sensor_msgs.msg import CompressedImage, Image, JointState
from std_msgs.msg import Header

from saccade_ros.head_ros import RosHead
from saccade_ros.image_transport_ros import TRIGGER_QOS, TRIGGER_TOPIC, compress
from saccade_ros.messages import image_from_message
from saccade_ros.node import QueuedTaskAwareExecutor
from saccade_sim.rig import load_rig

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


@contextmanager
def _head_graph(ros_domain_id: int) -> Iterator[tuple[Context, QueuedTaskAwareExecutor, Node, Node]]:
    """A context spun on its own thread with a ``client`` node that publishes the head's joint states (no driver here)
    and a ``head`` node for a :class:`RosHead`; shut down at the end."""
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    executor = QueuedTaskAwareExecutor(num_threads=4, context=context)
    client = rclpy.create_node("client", context=context)
    head_node = rclpy.create_node("head", context=context)
    for n in (client, head_node):
        executor.add_node(n)
    joints = client.create_publisher(JointState, "joint_states", 10)
    client.create_timer(0.05, lambda: joints.publish(JointState(name=["ptu_pan", "ptu_tilt"], position=[0.0, 0.0])))
    threading.Thread(target=executor.spin, daemon=True).start()
    try:
        yield context, executor, client, head_node
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=context)


@pytest.mark.ros
@pytest.mark.slow
def test_on_request_the_sim_sends_one_pair_per_capture_and_png_is_lossless(tmp_path, ros_domain_id: int) -> None:  # type: ignore[no-untyped-def]
    sim = [
        "-m",
        "saccade_sim.sim_node",
        "--ros-args",
        "-p",
        f"pty_link:={tmp_path / 'ptu'}",
        "-p",
        "capture_mode:=on_request",
        "-p",
        "compressed_format:=png",
        "-p",
        "rate_hz:=10.0",
    ]
    with _head_graph(ros_domain_id) as (_, _, client, head_node):
        raw, compressed = Collector(), {side: Collector() for side in ("left", "right")}
        client.create_subscription(Image, "stereo/left/image_raw", raw, RELIABLE)
        for side in ("left", "right"):
            client.create_subscription(CompressedImage, f"stereo/{side}/image_raw/compressed", compressed[side], RELIABLE)
        with node_process(sim, ros_domain_id) as proc:
            head = RosHead(head_node, trigger=True, image_transport="compressed", frame_timeout=20.0)
            deadline = time.monotonic() + 40.0
            while client.count_publishers("stereo/left/image_raw/compressed") == 0 and time.monotonic() < deadline:
                time.sleep(0.1)
            assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
            time.sleep(2.0)
            assert raw.messages == [] and compressed["left"].messages == [], "pairs published without being asked for"

            pairs, asked = [], []
            for _ in range(3):
                asked.append(head_node.get_clock().now().nanoseconds * 1e-9)
                pairs.append(head.capture())
            time.sleep(1.0)
            counts = head.image_counts

    # One exposure per capture (a re-sent request after a second without a pair may add one), each after its request.
    n = len(raw.messages)
    assert 3 <= n <= 6 and len(compressed["left"].messages) == n and len(compressed["right"].messages) == n
    width, height = load_rig("bumblebee_ptu_d46").image_size
    for pair, t in zip(pairs, asked, strict=True):
        assert pair.stamp >= t - 1e-3
        assert pair.left.shape == pair.right.shape == (height, width)
    assert len({p.stamp for p in pairs}) == 3
    assert counts["left"] == counts["right"] == counts["pairs"] == n and counts["asked_again"] == n - 3 and counts["missing"] == 0
    # PNG is lossless: the compressed image is the raw image of the same exposure, and the head decoded it so.
    raw_by_stamp = {stamp_ns(m): image_from_message(m, "sensor_msgs/msg/Image") for m in raw.messages}
    for m in compressed["left"].messages:
        assert m.format == "mono8; png compressed mono8"
        decoded = cv2.imdecode(np.frombuffer(bytes(m.data), np.uint8), cv2.IMREAD_UNCHANGED)
        assert np.array_equal(decoded, raw_by_stamp[stamp_ns(m)])
        assert len(m.data) < 0.9 * decoded.nbytes
    for pair in pairs:
        key = min(raw_by_stamp, key=lambda s: abs(s * 1e-9 - pair.stamp))
        assert abs(key * 1e-9 - pair.stamp) < 1e-6 and np.array_equal(pair.left, raw_by_stamp[key])


@pytest.mark.ros
@pytest.mark.slow
def test_streaming_a_triggered_pair_takes_the_place_of_the_streams_next_one(tmp_path, ros_domain_id: int) -> None:  # type: ignore[no-untyped-def]
    """``stream_and_request``: the stream goes on one frame period after a triggered pair, never a frame right after it."""
    period = 0.5
    sim = [
        "-m",
        "saccade_sim.sim_node",
        "--ros-args",
        "-p",
        f"pty_link:={tmp_path / 'ptu'}",
        "-p",
        "capture_mode:=stream_and_request",
        "-p",
        f"rate_hz:={1.0 / period}",
        "-p",
        "noise:=false",
    ]
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    executor = QueuedTaskAwareExecutor(num_threads=2, context=context)
    client = rclpy.create_node("client", context=context)
    executor.add_node(client)
    frames = Collector()
    client.create_subscription(Image, "stereo/left/image_raw", frames, RELIABLE)
    trigger = client.create_publisher(Header, TRIGGER_TOPIC, TRIGGER_QOS)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        with node_process(sim, ros_domain_id) as proc:
            deadline = time.monotonic() + 40.0
            while len(frames.messages) < 2 and time.monotonic() < deadline:
                time.sleep(0.05)
            assert proc.poll() is None and len(frames.messages) >= 2, "no stream"
            asked = []
            for _ in range(3):  # each trigger half a period after a stream frame, the next one 1.5 periods later
                seen = len(frames.messages)
                while len(frames.messages) == seen and time.monotonic() < deadline:
                    time.sleep(0.005)
                time.sleep(0.5 * period)
                asked.append(client.get_clock().now().nanoseconds * 1e-9)
                trigger.publish(Header(stamp=client.get_clock().now().to_msg()))
                time.sleep(1.5 * period)
    finally:
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    stamps = sorted(stamp_ns(m) * 1e-9 for m in frames.messages)
    for t in asked:
        triggered = min(s for s in stamps if s >= t - 1e-3)
        assert triggered - t < 0.4 * period, "the triggered pair was not exposed at once"
        following = min(s for s in stamps if s > triggered)
        assert following - triggered >= 0.9 * period, (t, triggered, following)  # without the reset: about half a period


def test_compress_png_round_trips_and_jpeg_is_smaller_and_close() -> None:
    rng = np.random.default_rng(0)
    image = cv2.GaussianBlur(rng.integers(0, 256, (120, 160), dtype=np.uint8), (0, 0), 3) + rng.integers(0, 4, (120, 160), dtype=np.uint8)
    png, fmt = compress(image, "mono8", "png")
    assert fmt == "mono8; png compressed mono8"
    assert np.array_equal(cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED), image)
    jpeg, fmt = compress(image, "mono8", "jpeg", 90)
    assert fmt == "mono8; jpeg compressed mono8" and len(jpeg) < len(png)
    decoded = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_UNCHANGED).astype(int)
    assert np.abs(decoded - image).mean() < 3.0
    colour = np.dstack([image, image // 2, image // 3])  # rgb8 is stored as BGR, as OpenCV writes it
    data, fmt = compress(colour, "rgb8", "png")
    assert fmt == "rgb8; png compressed bgr8"
    assert np.array_equal(cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED), colour[:, :, ::-1])
    with pytest.raises(ValueError, match="'webp'"):
        compress(image, "mono8", "webp")
    with pytest.raises(ValueError, match="101"):
        compress(image, "mono8", "jpeg", 101)


def _jittered_sim(link: str, offset_s: float, std_s: float) -> list[str]:
    overrides = f"{{stamp_jitter: {{offset_s: {offset_s}, std_s: {std_s}}}}}"
    return ["-m", "saccade_sim.sim_node", "--ros-args", "-p", f"pty_link:={link}", "-p", "capture_mode:=on_request", "-p", "world:=stamp_jitter"] + [
        "-p",
        f"world_overrides:='{overrides}'",
    ]


@pytest.mark.ros
@pytest.mark.slow
def test_a_triggered_pair_stamped_before_its_request_is_asked_for_again_at_once(tmp_path, ros_domain_id: int) -> None:  # type: ignore[no-untyped-def]
    """A camera whose stamps jitter around its exposure start answers some requests with a pair stamped a few ms before
    the request: never taken (it could be a pair exposed before the call), asked for again at once, not after the
    second a lost request waits; so is one whose every stamp precedes its exposures, until a pair's stamp follows the call."""
    with _head_graph(ros_domain_id) as (context, executor, _, head_node):
        # stamps 6 ms before the true exposure start, +-1.5 ms: most pairs are stamped before their request
        with node_process(_jittered_sim(str(tmp_path / "ptu"), -0.006, 0.0015), ros_domain_id):
            head = RosHead(head_node, trigger=True, frame_timeout=20.0)
            warm_up = []
            for _ in range(4):  # discovery done, and the pairing's tolerance learned from the frame intervals
                warm_up.append(time.monotonic())
                head.capture()
                warm_up[-1] = time.monotonic() - warm_up[-1]
            before = head.image_counts["asked_again"]
            asked, took, pairs = [], [], []
            for _ in range(6):
                asked.append(head_node.get_clock().now().nanoseconds * 1e-9)
                pairs.append(head.capture())
                took.append(head_node.get_clock().now().nanoseconds * 1e-9 - asked[-1])
            again = head.image_counts["asked_again"] - before
        with node_process(_jittered_sim(str(tmp_path / "ptu2"), -0.05, 0.0), ros_domain_id):  # every stamp 50 ms early
            late_node = rclpy.create_node("late_head", context=context)
            executor.add_node(late_node)
            late_head = RosHead(late_node, trigger=True, frame_timeout=20.0)
            for _ in range(4):
                late_head.capture()
            late_asked = late_node.get_clock().now().nanoseconds * 1e-9
            late = late_head.capture()
            late_took = late_node.get_clock().now().nanoseconds * 1e-9 - late_asked
    assert again >= 2, "no pair was stamped before its request: the test's jitter does not test the rule"
    for pair, t in zip(pairs, asked, strict=True):
        assert pair.stamp >= t  # the rule stands: nothing stamped before the call
    assert max(took) < 1.0, took  # asked again at once (waiting for a lost request takes a second)
    # before the frame interval is known, images stamped on their own (jitter) pair within 0.1 s, not 1 ms
    assert max(warm_up[1:]) < 1.0, warm_up
    # every pair stamped 50 ms before its exposure: asked for again until one is stamped after the call (exposed 50 ms
    # after it), in a fraction of a second
    assert late.stamp >= late_asked and late_took < 1.0, (late.stamp - late_asked, late_took)
