"""``record`` and ``play`` over real DDS: a talker process -> the recorder -> independent readers; bags -> the player -> a subscriber."""

from __future__ import annotations

import os
import pathlib
import signal
import statistics
import time

import cv2
import numpy as np
import pytest
import yaml
from bagutil import IMAGE, JOINTS, SAMPLE_BAG, encoder, image_msg, joint_msg
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosclient import client_node, spin_until
from rosgraph_msgs.msg import Clock
from rosproc import node_process
from sensor_msgs.msg import CompressedImage, Image, JointState
from std_msgs.msg import String
from talker import expected_image, expected_joint_positions, expected_saccade_fields

from saccade_bag.reader import BagReader, TruncatedBagError, TruncatedBagWarning, recover_bag
from saccade_bag.writer import BagWriter

pytestmark = pytest.mark.ros
TALKER = str(pathlib.Path(__file__).with_name("talker.py"))
RECORD = ["-m", "saccade_bag.record_node", "--discovery-period", "0.2"]
PLAY = ["-m", "saccade_bag.play_node"]


def finish(proc, timeout: float = 20.0) -> str:  # type: ignore[no-untyped-def]
    """SIGINT the node's group, wait for it, return its output."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    out, _ = proc.communicate(timeout=timeout)
    return str(out)


def test_record_round_trip_read_by_rosbags_and_mcap_ros2(tmp_path: pathlib.Path, ros_domain_id: int) -> None:
    bag = tmp_path / "run.mcap"
    topics = ["/stereo/left/image_raw", "/joint_states", "/saccades", "/feedback", "/never_published"]
    with node_process([*RECORD, "-o", str(bag), *topics], ros_domain_id) as recorder:
        with node_process([TALKER, "--count", "20", "--rate", "20", "--unknown", "/feedback"], ros_domain_id) as talker:
            talker.wait(timeout=60)
        output = finish(recorder)
    assert recorder.returncode == 0, output
    assert "skipping /feedback" in output and "Explore_FeedbackMessage" in output, output  # unknown type: warning, no crash
    assert "record: wrote 60 messages" in output, output

    ours = BagReader(bag)
    assert {t.name: (t.type, t.message_count) for t in ours.topics.values()} == {
        "/stereo/left/image_raw": (IMAGE, 20),
        "/joint_states": (JOINTS, 20),
        "/saccades": ("saccade_interfaces/msg/Saccade", 20),
    }
    qos = yaml.safe_load(ours.topics["/joint_states"].offered_qos_profiles)
    assert (qos[0]["reliability"], qos[0]["durability"]) == ("reliable", "volatile")  # the talker's reliable, volatile publisher (discovery carries no depth)

    seen: dict[str, list[int]] = {}
    with AnyReader([bag]) as reader:  # independent reader, types from the bag's own schemas
        for connection, log_ns, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            i = msg.header.stamp.sec - 1000
            assert msg.header.stamp.nanosec == i
            seen.setdefault(connection.topic, []).append(log_ns)
            if connection.topic == "/stereo/left/image_raw":
                assert (msg.width, msg.height, msg.encoding) == (640, 480, "mono8")
                assert np.array_equal(np.asarray(msg.data), expected_image(i).reshape(-1))
            elif connection.topic == "/joint_states":
                assert list(msg.name) == ["ptu_pan", "ptu_tilt"] and np.allclose(msg.position, expected_joint_positions(i))
            else:
                fields = expected_saccade_fields(i)
                assert (msg.start_pan, msg.target_tilt, msg.message) == (fields["start_pan"], fields["target_tilt"], fields["message"])
                assert len(msg.motion_vectors) == fields["n_vectors"]
    for topic, stamps in seen.items():
        assert stamps == sorted(stamps) and len(stamps) == 20
        assert 0.03 < statistics.median(np.diff(stamps) / 1e9) < 0.1, topic  # published at 20 Hz
    with open(bag, "rb") as f:
        decoded = [(c.topic, m) for _, c, _, m in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    images = [m for t, m in decoded if t == "/stereo/left/image_raw"]
    assert [m.header.stamp.sec for m in images] == list(range(1000, 1020))
    assert all(m.data == expected_image(k).tobytes() for k, m in enumerate(images))


def test_recorder_killed_hard_leaves_a_recoverable_bag(tmp_path: pathlib.Path, ros_domain_id: int) -> None:
    bag = tmp_path / "killed.mcap"
    with node_process([*RECORD, "-o", str(bag), "--chunk-size", "0.5", "/stereo/left/image_raw", "/joint_states"], ros_domain_id) as recorder:
        with node_process([TALKER, "--count", "0", "--rate", "30", "--saccades", ""], ros_domain_id):
            deadline = time.monotonic() + 40
            while time.monotonic() < deadline and (not bag.exists() or bag.stat().st_size < 2_500_000):
                time.sleep(0.05)
            os.killpg(recorder.pid, signal.SIGKILL)
            recorder.wait(timeout=10)
    assert bag.stat().st_size >= 2_500_000
    with pytest.raises(TruncatedBagError, match="recover"):
        BagReader(bag)
    with pytest.warns(TruncatedBagWarning):
        reader = BagReader(bag, recover=True)
    assert reader.topics["/stereo/left/image_raw"].message_count >= 5
    indices: dict[str, list[int]] = {}
    for message in reader.messages():
        msg = reader.decode(message)
        i = msg.header.stamp.sec - 1000
        indices.setdefault(message.topic, []).append(i)
        if message.topic == "/stereo/left/image_raw":
            assert msg.data == expected_image(i).tobytes()
    for topic, got in indices.items():
        assert got == list(range(len(got))), topic  # every message up to the torn chunk, none lost in between
    fixed = tmp_path / "fixed.mcap"
    report = recover_bag(bag, fixed)
    assert report.messages == reader.message_count and report.lost_bytes < 600_000
    with AnyReader([fixed]) as independent:
        assert sum(c.msgcount for c in independent.connections) == reader.message_count


def test_play_with_rate_clock_remap_and_an_unknown_type(tmp_path: pathlib.Path, ros_domain_id: int) -> None:
    bag = tmp_path / "play.mcap"
    enc_image, enc_joint = encoder(IMAGE), encoder(JOINTS)
    start = 1_700_000_000 * 10**9
    with BagWriter(bag) as writer:
        writer.add_topic("/cam", IMAGE)
        writer.add_topic("/js", JOINTS)
        writer.add_topic("/thing", "unknown_pkg/msg/Thing", schema_text="int32 x\n")
        for i in range(15):
            writer.write("/js", enc_joint(joint_msg(i)), start + i * 100_000_000)
            writer.write("/cam", enc_image(image_msg(i)), start + i * 100_000_000 + 1000)
            if i % 5 == 0:
                writer.write("/thing", b"\x00\x01\x00\x00\x2a\x00\x00\x00", start + i * 100_000_000 + 2000)
    with client_node("bag_play_client", ros_domain_id) as (node, executor):
        joints: list[tuple[float, JointState]] = []
        images: list[Image] = []
        clock: list[int] = []
        node.create_subscription(JointState, "/js_played", lambda m: joints.append((time.monotonic(), m)), 50)
        node.create_subscription(Image, "/cam", images.append, 50)
        node.create_subscription(
            Clock, "/clock", lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec), QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        )
        args = [*PLAY, str(bag), "--rate", "2", "--clock", "50", "--remap", "/js:=/js_played", "--wait-for-subscribers", "20", "--delay", "0.3"]
        with node_process(args, ros_domain_id) as player:
            assert spin_until(executor, lambda: len(joints) == 15 and len(images) == 15, 40.0), (len(joints), len(images))
            output = finish(player)
    assert "skipping /thing" in output and "unknown_pkg/msg/Thing" in output, output
    assert [m.position.tolist() for _, m in joints] == [joint_msg(i)["position"] for i in range(15)]  # content and order
    assert all(bytes(m.data) == image_msg(i)["data"] for i, m in enumerate(images))
    gaps = np.diff([t for t, _ in joints])
    assert 0.03 < float(np.median(gaps)) < 0.08  # recorded 0.1 s apart, played at rate 2
    assert 0.5 < joints[-1][0] - joints[0][0] < 1.2  # 1.4 s of bag at rate 2: 0.7 s
    assert len(clock) >= 10 and clock == sorted(clock)
    assert start <= clock[0] and clock[-1] <= start + 2 * 10**9


def test_play_a_bag_written_by_rosbags_with_offset_and_loop(tmp_path: pathlib.Path, ros_domain_id: int) -> None:
    typestore = get_typestore(Stores.ROS2_JAZZY)
    string_type = typestore.types["std_msgs/msg/String"]
    bag = tmp_path / "rosbags_bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=typestore)
        for i in range(10):
            writer.write(connection, 2_000_000_000 + i * 100_000_000, typestore.serialize_cdr(string_type(data=f"msg {i}"), "std_msgs/msg/String"))
    with client_node("bag_play_rosbags_client", ros_domain_id) as (node, executor):
        got: list[str] = []
        node.create_subscription(String, "/chatter", lambda m: got.append(m.data), 50)
        args = [*PLAY, str(bag), "--start-offset", "0.25", "--loop", "--rate", "4", "--wait-for-subscribers", "20", "--delay", "0.3"]
        with node_process(args, ros_domain_id) as player:
            assert spin_until(executor, lambda: len(got) >= 10, 40.0), got
            finish(player)
    assert got[:10] == [f"msg {i}" for i in (3, 4, 5, 6, 7, 8, 9, 3, 4, 5)]


def test_play_decompresses_the_sample_bag_images(ros_domain_id: int) -> None:
    with client_node("bag_play_decompress_client", ros_domain_id) as (node, executor):
        raw: list[Image] = []
        compressed: list[CompressedImage] = []
        node.create_subscription(Image, "/stereo/left/image_raw", raw.append, 20)
        node.create_subscription(CompressedImage, "/stereo/left/image_raw/compressed", compressed.append, 20)
        args = [
            *PLAY,
            str(SAMPLE_BAG),
            "--rate",
            "10",
            "--decompress",
            "--topics",
            "/stereo/left/image_raw/compressed",
            "--wait-for-subscribers",
            "20",
            "--delay",
            "0.3",
        ]
        with node_process(args, ros_domain_id) as player:
            assert spin_until(executor, lambda: len(raw) == 7 and len(compressed) == 7, 40.0), (len(raw), len(compressed))
            finish(player)
    for image, packed in zip(raw, compressed, strict=True):
        assert (image.width, image.height, image.encoding, image.step) == (640, 480, "mono8", 640)
        assert image.header.stamp == packed.header.stamp
        decoded = cv2.imdecode(np.frombuffer(bytes(packed.data), np.uint8), cv2.IMREAD_UNCHANGED)
        assert np.array_equal(np.asarray(image.data, np.uint8).reshape(480, 640), decoded)


@pytest.mark.parametrize("recover", [False, True])
def test_play_passes_over_a_damaged_chunk_in_the_middle(tmp_path: pathlib.Path, ros_domain_id: int, recover: bool) -> None:
    """One chunk of a finished bag damaged: play (with or without --recover) plays every other chunk and says what it passed over."""
    bag = tmp_path / "damaged.mcap"
    enc_image, enc_joint = encoder(IMAGE), encoder(JOINTS)
    with BagWriter(bag, chunk_size=20_000) as writer:  # 20 kB chunks: a few joint states and images each
        writer.add_topic("/cam", IMAGE)
        writer.add_topic("/js", JOINTS)
        for i in range(60):
            writer.write("/js", enc_joint(joint_msg(i)), 10**18 + i * 20_000_000)
            writer.write("/cam", enc_image(image_msg(i)), 10**18 + i * 20_000_000 + 1000)
    data = bytearray(bag.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 32] = bytes(32)
    bag.write_bytes(bytes(data))
    with client_node("bag_play_damaged", ros_domain_id) as (node, executor):
        joints: list[JointState] = []
        node.create_subscription(JointState, "/js", joints.append, 100)
        args = [*PLAY, str(bag), "--rate", "4", "--topics", "/js", "--wait-for-subscribers", "20", "--delay", "0.3", *(["--recover"] if recover else [])]
        with node_process(args, ros_domain_id) as player:
            assert spin_until(executor, lambda: player.poll() is not None, 60.0), "play did not end"
            spin_until(executor, lambda: False, 0.5)
            output = finish(player)
    assert player.returncode == 0, output
    assert "play: warning:" in output and "damaged bytes at byte" in output and "passed over 1 damaged stretch(es)" in output, output
    got = [round(m.position[0] * 100) for m in joints]
    assert 40 <= len(got) < 60 and got == sorted(got) and got[0] == 0 and got[-1] == 59, got  # before and after the damage
    missing = sorted(set(range(60)) - set(got))
    assert missing == list(range(missing[0], missing[-1] + 1)), missing  # one stretch, where the damage is


def test_a_topic_that_has_only_a_subscriber_is_recorded_once_its_publisher_comes_with_the_publishers_qos(tmp_path: pathlib.Path, ros_domain_id: int) -> None:
    """The recorder sees a topic someone subscribes to before anyone publishes it: it waits for the publisher, then
    subscribes with that publisher's QoS (latched here), so the latched message is recorded with its durability."""
    bag = tmp_path / "late.mcap"
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with client_node("late_publisher", ros_domain_id) as (node, executor):
        node.create_subscription(String, "/late", lambda _m: None, latched)  # the topic exists, with no publisher
        with node_process([*RECORD, "-o", str(bag), "/late"], ros_domain_id) as recorder:
            spin_until(executor, lambda: False, 3.0)  # discovery periods with the subscriber alone
            pub = node.create_publisher(String, "/late", latched)
            pub.publish(String(data="set before the recorder subscribed"))
            assert spin_until(executor, lambda: node.count_subscribers("/late") >= 2, 20.0), "the recorder did not subscribe"
            spin_until(executor, lambda: False, 1.0)
            output = finish(recorder)
    assert recorder.returncode == 0, output
    topic = BagReader(bag).topics["/late"]
    qos = yaml.safe_load(topic.offered_qos_profiles)
    assert topic.message_count == 1 and [q["durability"] for q in qos] == ["transient_local"], (topic.message_count, qos)
