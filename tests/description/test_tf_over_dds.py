"""The robot model and TF over real DDS: the simulated graph (sim, ptu_driver, learner, controller, state_publisher as
processes) explores, centres and looks at a clicked pixel; every frame id in every message header seen on every topic
resolves to the root of the tree that /tf and /tf_static carry; the learned camera frames appear once a model file does;
/tf is upstream's tf2_msgs/msg/TFMessage on the wire; the debug images carry the stamp and frame of the image they show."""

from __future__ import annotations

import importlib
import struct
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import Point
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosclient import client_node, spin_until
from rosproc import ros_env
from scipy.spatial.transform import Rotation
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from urdf_parser_py.urdf import URDF

from saccade_bringup.graph import Graph, simulated_graph
from saccade_description.frames import LEARNED_OPTICAL_FRAMES, OPTICAL_FRAMES
from saccade_interfaces.action import Explore
from saccade_interfaces.srv import CenterFeature
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import explore
from saccade_model.forward_model import ForwardModel
from saccade_model.matching import MatchOptions
from saccade_model.samples import SampleSet, SampleSetMetadata
from saccade_sim.head import SimulatedHead
from saccade_sim.rig import load_rig

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# tf2_msgs/msg/TFMessage in ROS 2 Jazzy, as `ros2 topic info -v /tf` reports it for robot_state_publisher
UPSTREAM_TF_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
VOLATILE = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def _header(raw: bytes) -> tuple[int, int, str]:
    """``(sec, nanosec, frame_id)`` of the ``std_msgs/Header`` that begins a serialised (CDR, little-endian) message."""
    sec, nanosec, length = struct.unpack_from("<iII", raw, 4)
    return sec, nanosec, raw[16 : 16 + length - 1].decode()


def _message_class(type_name: str) -> Any:
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _small_model(path: Path) -> None:
    """A forward model of a short offline exploration of the same head (K = 300: seconds to fit)."""
    head = SimulatedHead("bumblebee_ptu_d46", "lab", seed=3)
    records = []
    explore(head, 6, ExplorationPlanner(head.limits, random_state=3), match_options=MatchOptions(ratio=0.6), on_saccade=lambda s: records.append(s.record))
    samples = SampleSet(records, SampleSetMetadata())
    ForwardModel(n_prototypes=300, random_state=0).fit(samples.inputs, samples.outputs).save(path)


class _Watcher:
    """Subscribes to every topic of the graph; keeps every header's frame id and stamp per topic, and the TF tree."""

    def __init__(self, node: Any) -> None:
        self.node = node
        self.subscribed: set[str] = set()
        self.headers: dict[str, list[tuple[int, int, str]]] = {}
        self.parents: dict[str, str] = {}  # child frame -> parent frame, from /tf and /tf_static
        self.static: dict[str, Any] = {}  # child frame -> its latest /tf_static transform
        self.tf_stamps: set[tuple[int, int]] = set()
        self.description: list[str] = []

    def subscribe_all(self) -> None:
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.subscribed or topic.startswith("/_action") or "/_action/" in topic or len(types) != 1:
                continue
            publishers = self.node.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
            qos = LATCHED if latched else VOLATILE
            cls = _message_class(types[0])
            if cls is TFMessage:
                self.node.create_subscription(
                    TFMessage,
                    topic,
                    lambda m, t=topic: self._on_tf(t, m),
                    QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=qos.durability),
                )
            elif cls is String and topic == "/robot_description":
                self.node.create_subscription(String, topic, lambda m: self.description.append(m.data), qos)
            elif list(cls.get_fields_and_field_types().items())[:1] == [("header", "std_msgs/Header")]:
                self.headers.setdefault(topic, [])
                self.node.create_subscription(cls, topic, lambda raw, t=topic: self.headers[t].append(_header(raw)), qos, raw=True)
            self.subscribed.add(topic)

    def _on_tf(self, topic: str, msg: TFMessage) -> None:
        for t in msg.transforms:
            self.parents[t.child_frame_id] = t.header.frame_id
            if topic == "/tf_static":
                self.static[t.child_frame_id] = t
            else:
                self.tf_stamps.add((t.header.stamp.sec, t.header.stamp.nanosec))

    def root_of(self, frame: str) -> str:
        seen = {frame}
        while frame in self.parents:
            frame = self.parents[frame]
            assert frame not in seen, f"a loop in the TF tree at {frame!r}"
            seen.add(frame)
        return frame

    def frames(self, topic: str) -> set[str]:
        return {frame for _, _, frame in self.headers.get(topic, [])}


def test_every_frame_id_resolves_and_the_learned_frames_follow_the_model(tmp_path: Path, ros_domain_id: int) -> None:
    model_file = tmp_path / "forward.model"
    staged = tmp_path / "staged.model"
    _small_model(staged)
    nodes = simulated_graph(tmp_path, pan_limits_deg=(-40.0, 40.0), tilt_limits_deg=(-20.0, 20.0), overrides={"controller": {"pick_radius_px": 80.0}})
    graph = Graph(nodes, env=ros_env(ros_domain_id), log_dir=tmp_path / "logs")
    with graph, client_node("tf_test", ros_domain_id) as (node, executor):
        watcher = _Watcher(node)
        explore_client = ActionClient(node, Explore, "learner/explore")
        centre = node.create_client(CenterFeature, "controller/center_feature")
        wanted = {"/stereo/left/image_raw", "/stereo/right/camera_info", "/joint_states", "/learner/debug_image", "/controller/debug_image", "/saccades"}
        ready = lambda: (
            explore_client.server_is_ready() and centre.service_is_ready() and watcher.parents and watcher.description and wanted <= watcher.subscribed
        )
        deadline = time.monotonic() + 90.0
        while not ready() and time.monotonic() < deadline:
            watcher.subscribe_all()
            spin_until(executor, lambda: False, 0.5)
        assert ready(), f"graph did not come up: {sorted(wanted - watcher.subscribed)} missing; exited: {graph.failed()}"

        # explore a few saccades: the learner's saccades and debug images
        goal = explore_client.send_goal_async(Explore.Goal(saccades=3))
        assert spin_until(executor, goal.done, 30.0) and goal.result().accepted
        result = goal.result().get_result_async()
        assert spin_until(executor, result.done, 120.0), f"exploration did not finish; exited: {graph.failed()}"
        assert result.result().result.success, result.result().result.message

        # a model file appears (as learner/train writes one): the controller loads it, the state publisher adds the learned frames
        staged.replace(model_file)
        assert spin_until(executor, lambda: set(LEARNED_OPTICAL_FRAMES) <= set(watcher.static), 30.0), sorted(watcher.static)
        planned: list[Any] = []

        def controller_has_a_plan() -> bool:  # a plan-only request is refused until the controller has loaded the file
            future = centre.call_async(CenterFeature.Request(random_feature=True, verify=False, execute=False))
            assert spin_until(executor, future.done, 60.0), f"no answer; exited: {graph.failed()}"
            if future.result().status == CenterFeature.Response.STATUS_PLANNED:
                planned.append(future.result())
            return bool(planned)

        assert spin_until(executor, controller_has_a_plan, 60.0), "the controller did not load the model file or plan"
        # a click on the left image in rqt_image_view, on a pixel that has a correspondence (the planned target):
        # a centring request for the correspondence nearest the pixel
        centred = len(watcher.headers.get("/saccades", []))
        clicks = node.create_publisher(Point, "stereo/left/image_raw_mouse_left", 1)
        assert spin_until(executor, lambda: clicks.get_subscription_count() > 0, 10.0)
        target = planned[-1].target_left_pixel
        clicks.publish(Point(x=target.x, y=target.y, z=0.0))
        assert spin_until(executor, lambda: len(watcher.headers.get("/saccades", [])) > centred, 90.0), "the click made no saccade"
        watcher.subscribe_all()
        spin_until(executor, lambda: False, 1.0)

    # every frame id in every header resolves to the root of one tree
    root = "base_link"
    seen = {topic: watcher.frames(topic) for topic in watcher.headers}
    for topic, frames in seen.items():
        for frame in frames - {""}:
            assert watcher.root_of(frame) == root, (topic, frame, watcher.parents)
    # and the messages that place something in space name their frame
    expected = {
        "/stereo/left/image_raw": {OPTICAL_FRAMES[0]},
        "/stereo/right/image_raw": {OPTICAL_FRAMES[1]},
        "/stereo/left/camera_info": {OPTICAL_FRAMES[0]},
        "/stereo/right/camera_info": {OPTICAL_FRAMES[1]},
        "/saccades": {"base_link"},
        "/learner/debug_image": {OPTICAL_FRAMES[0]},
        "/controller/debug_image": {OPTICAL_FRAMES[0]},
    }
    for topic, frames in expected.items():
        assert seen.get(topic) == frames, (topic, seen.get(topic))
    assert {"/joint_states", "/tf_static", "/robot_description"} <= watcher.subscribed
    # debug images carry the exact stamp of a left image they were drawn on
    left_stamps = {(s, n) for s, n, _ in watcher.headers["/stereo/left/image_raw"]}
    for topic in ("/learner/debug_image", "/controller/debug_image"):
        assert {(s, n) for s, n, _ in watcher.headers[topic]} <= left_stamps, topic
    # /tf is stamped with the joint states' stamps
    joint_stamps = {(s, n) for s, n, _ in watcher.headers["/joint_states"]}
    since = (min(joint_stamps), max(joint_stamps))  # the two subscriptions were made at different moments
    in_both = {stamp for stamp in watcher.tf_stamps if since[0] <= stamp <= since[1]}
    assert in_both and in_both <= joint_stamps
    # the published robot model loads in the URDF parser
    assert URDF.from_xml_string(watcher.description[-1]).get_root() == root
    # the learned frames hang under the tilt link, near the rig's cameras (a 6-saccade model)
    rig = load_rig("bumblebee_ptu_d46")
    for frame, camera in zip(LEARNED_OPTICAL_FRAMES, rig.cameras):
        t = watcher.static[frame]
        assert t.header.frame_id == "tilt_link"
        position = np.array([t.transform.translation.x, t.transform.translation.y, t.transform.translation.z])
        q = t.transform.rotation
        rotation = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
        assert np.linalg.norm(position - camera.position_m) < 0.01
        assert np.degrees(np.linalg.norm(Rotation.from_matrix(rotation.T @ camera.mount_pose().rotation).as_rotvec())) < 0.5


def test_tf_is_upstreams_type_on_the_wire(tmp_path: Path, ros_domain_id: int) -> None:
    """The state publisher alone: /tf and /tf_static carry tf2_msgs/msg/TFMessage with Jazzy's type hash (so RViz, Foxglove
    and tf2 listeners of a full install match them), with tf2's QoS; robot_description is latched."""
    from rosproc import node_process

    with (
        node_process(
            ["-m", "saccade_description.state_publisher_node", "--ros-args", "-p", "frame_prefix:=left_head/", "-p", f"model_path:={tmp_path / 'none.model'}"],
            ros_domain_id,
        ) as proc,
        client_node("wire_test", ros_domain_id) as (node, executor),
    ):
        static: list[TFMessage] = []
        node.create_subscription(TFMessage, "/tf_static", static.append, LATCHED)
        assert spin_until(executor, lambda: static and node.get_publishers_info_by_topic("/tf"), 30.0), proc.poll()
        for topic, durability in (("/tf", DurabilityPolicy.VOLATILE), ("/tf_static", DurabilityPolicy.TRANSIENT_LOCAL)):
            (info,) = node.get_publishers_info_by_topic(topic)
            assert info.topic_type == "tf2_msgs/msg/TFMessage" and str(info.topic_type_hash) == UPSTREAM_TF_HASH
            assert info.qos_profile.durability == durability and info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        (description,) = node.get_publishers_info_by_topic("/robot_description")
        assert description.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        children = {t.child_frame_id: t.header.frame_id for t in static[-1].transforms}
        assert children["left_head/left_camera_optical_frame"] == "left_head/left_camera_link"
        assert children["left_head/camera_mount"] == "left_head/tilt_link"
