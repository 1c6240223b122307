"""The recorder's defaults on a head in a namespace, and bags as ``ros2 bag record`` (Jazzy) writes them.

A real ptu_driver on an emulated PTU-D46 and a talker run in ``/head3``, another talker in the root
namespace; the recorder, started in ``/head3`` with no topic named, records that head's topics only,
the driver's latched ``ptu/limits``, ``ptu/moving`` and ``ptu/arrived`` among them, with their
transient-local QoS and every type's RIHS01 hash. Read back with rosbags (which checks each hash
against the type it rebuilds from the bag's schema) and compared with the installed types'
descriptions; played back, the latched limits reach a subscriber that joins after they were played.
"""

from __future__ import annotations

import json
import os
import pathlib
import signal

import pytest
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from rosclient import client_node, spin_until
from rosproc import node_process
from sensor_msgs.msg import JointState

from saccade_bag.reader import BagReader
from saccade_bag.record_node import DEFAULT_TOPICS
from saccade_interfaces.msg import HeadLimits
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator

pytestmark = pytest.mark.ros
TALKER = str(pathlib.Path(__file__).with_name("talker.py"))
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _finish(proc) -> str:  # type: ignore[no-untyped-def]
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    out, _ = proc.communicate(timeout=20)
    return str(out)


def _installed_hash(type_name: str) -> str:
    """The type's RIHS01 hash as rosidl wrote it into ``share/<pkg>/msg/<Type>.json`` (read here without saccade_bag)."""
    package, _, name = type_name.split("/")
    for prefix in os.environ["AMENT_PREFIX_PATH"].split(os.pathsep):
        path = pathlib.Path(prefix, "share", package, "msg", f"{name}.json")
        if path.is_file():
            return next(h["hash_string"] for h in json.loads(path.read_text())["type_hashes"] if h["type_name"] == type_name)
    raise AssertionError(f"no type description of {type_name} installed")


def _record_head3(tmp_path: pathlib.Path, ros_domain_id: int) -> pathlib.Path:
    bag, link = tmp_path / "head3", tmp_path / "ptu"  # a rosbag2 directory, as ros2 bag record writes it
    unit = PtuEmulator(EmulatorConfig(baudrate=None), link_path=link)
    unit.start()
    driver = ["-m", "saccade_ptu_driver.ptu_driver_node", "--ros-args", "-r", "__ns:=/head3", "-p", f"port:={link}"]
    recorder = ["-m", "saccade_bag.record_node", "-o", str(bag), "--rosbag2", "--discovery-period", "0.2", "--ros-args", "-r", "__ns:=/head3"]
    head3 = [
        TALKER,
        "--count",
        "0",
        "--rate",
        "10",
        "--no-wait",
        "--images",
        "/head3/stereo/left/image_raw",
        "--joint-states",
        "",
        "--saccades",
        "/head3/saccades",
    ]
    root = [TALKER, "--count", "0", "--rate", "10", "--no-wait", "--images", "/stereo/left/image_raw", "--saccades", "/saccades"]
    try:
        with (
            node_process(driver, ros_domain_id),
            node_process(head3, ros_domain_id),
            node_process(root, ros_domain_id),
            client_node("recorder_defaults_test", ros_domain_id) as (node, executor),
        ):
            limits: list[HeadLimits] = []
            node.create_subscription(HeadLimits, "/head3/ptu/limits", limits.append, LATCHED)
            assert spin_until(executor, lambda: bool(limits), 20.0), "the driver published no limits"
            talked = ("/head3/stereo/left/image_raw", "/head3/saccades")
            topics = lambda: {name for name, _ in node.get_topic_names_and_types()}
            assert spin_until(executor, lambda: set(talked) <= topics(), 30.0), "the talkers did not come up"
            with node_process(recorder, ros_domain_id) as rec:
                joints: list[JointState] = []
                node.create_subscription(JointState, "/head3/joint_states", joints.append, 10)
                cmd = node.create_publisher(JointState, "/head3/ptu/cmd", 1)
                recording = lambda: all(node.count_subscribers(t) >= 1 for t in talked)
                assert spin_until(executor, recording, 30.0), "the recorder did not subscribe"
                assert spin_until(executor, lambda: len(joints) >= 10, 20.0)
                cmd.publish(JointState(name=["ptu_pan", "ptu_tilt"], position=[0.2, -0.1]))
                moved = lambda: bool(joints) and abs(joints[-1].position[0] - 0.2) < 1e-3
                assert spin_until(executor, moved, 20.0), "the head did not move"
                n = len(joints)
                spin_until(executor, lambda: len(joints) >= n + 20, 10.0)  # joint states after the move's end
                output = _finish(rec)
            assert rec.returncode == 0, output
    finally:
        unit.stop()
    return bag


def test_default_topics_are_the_namespace_s_with_latched_qos_and_type_hashes(tmp_path: pathlib.Path, ros_domain_id: int) -> None:
    assert not any(t.startswith("/") for t in DEFAULT_TOPICS) and {"ptu/limits", "ptu/moving", "ptu/arrived"} <= set(DEFAULT_TOPICS)
    bag = _record_head3(tmp_path, ros_domain_id)
    recorded = {t.name: t for t in BagReader(bag).topics.values()}
    # the head's topics that had publishers, none of the root namespace's
    assert set(recorded) == {
        "/head3/joint_states",
        "/head3/ptu/cmd",
        "/head3/ptu/limits",
        "/head3/ptu/moving",
        "/head3/ptu/arrived",
        "/head3/stereo/left/image_raw",
        "/head3/saccades",
    }, sorted(recorded)
    with AnyReader([bag]) as reader:  # rosbags takes the hashes from metadata.yaml, rebuilds each from the schema, refuses a mismatch
        digests = {c.topic: (c.msgtype, c.digest) for c in reader.connections}
        durability = {c.topic: {q.durability for q in c.ext.offered_qos_profiles} for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert digests.keys() == recorded.keys()
    for topic, (msgtype, digest) in digests.items():
        assert digest == _installed_hash(msgtype) == recorded[topic].type_description_hash, topic
    for topic in ("/head3/ptu/limits", "/head3/ptu/moving", "/head3/ptu/arrived"):
        assert durability[topic] == {QosDurability.TRANSIENT_LOCAL} and counts[topic] >= 1, (topic, durability[topic])
    assert durability["/head3/joint_states"] == {QosDurability.VOLATILE}
    # the channel metadata and the file's rosbag2 record as Jazzy's MCAP storage writes them (format 9: policies by name)
    qos = yaml.safe_load(recorded["/head3/ptu/limits"].offered_qos_profiles)
    assert (qos[0]["reliability"], qos[0]["durability"]) == ("reliable", "transient_local")  # discovery carries no history
    from mcap.reader import make_reader

    with open(bag / "head3_0.mcap", "rb") as f:
        meta = next(m for m in make_reader(f).iter_metadata() if m.name == "rosbag2")
    info = yaml.safe_load(meta.metadata["serialized_metadata"])
    assert info["version"] == 9
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]}
    assert topics["/head3/saccades"]["type_description_hash"] == _installed_hash("saccade_interfaces/msg/Saccade")
    assert topics["/head3/ptu/limits"]["offered_qos_profiles"][0]["durability"] == "transient_local"

    # replayed, the limits stay latched: a subscriber that joins after they went out still gets them
    messages = list(BagReader(bag).messages())
    limits_at = next(m.log_time_ns for m in messages if m.topic == "/head3/ptu/limits")
    later = [m for m in messages if m.topic == "/head3/joint_states" and m.log_time_ns > limits_at + 500_000_000]
    assert later, "no joint states recorded 0.5 s after the limits"
    with client_node("replay_latched_test", ros_domain_id) as (node, executor):
        played: list[JointState] = []
        node.create_subscription(JointState, "/head3/joint_states", played.append, 50)
        reader = BagReader(bag)
        mark = reader.decode(later[0]).header.stamp
        with node_process(
            ["-m", "saccade_bag.play_node", str(bag), "--delay", "1.0", "--topics", "/head3/joint_states", "/head3/ptu/limits"], ros_domain_id
        ) as player:
            past = lambda: any((m.header.stamp.sec, m.header.stamp.nanosec) >= (mark.sec, mark.nanosec) for m in played)
            assert spin_until(executor, past, 30.0), "the replay did not get past the limits"
            late: list[HeadLimits] = []
            node.create_subscription(HeadLimits, "/head3/ptu/limits", late.append, LATCHED)
            assert spin_until(executor, lambda: bool(late), 10.0), "the replayed limits were not latched"
            _finish(player)
