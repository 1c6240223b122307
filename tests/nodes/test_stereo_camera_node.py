"""The stereo_camera node over DDS: image folders and video files in, same-stamp pairs and camera_info out."""

from __future__ import annotations

import itertools
from pathlib import Path

import cv2
import numpy as np
import pytest
from node_helpers import Collector, run_to_exit, stamp_ns
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosclient import client_node, spin_until
from rosproc import node_process
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from std_msgs.msg import Header
from test_stereo_sources import pattern, write_folders, write_video

from saccade_ros.calibration import load_calibration
from saccade_ros.image_transport_ros import TRIGGER_QOS, TRIGGER_TOPIC
from saccade_ros.messages import image_from_message

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]
CAMERA = ["-m", "saccade_stereo_camera.stereo_camera_node", "--ros-args"]
CALIBRATION = [REPO / "config" / "camera_info" / f"bumblebee_ptu_d46_{side}.yaml" for side in ("left", "right")]
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def collect_pairs(args: list[str], domain_id: int, pairs: int = 8, cwd: Path | None = None) -> tuple[dict[str, list[Image]], dict[str, list[CameraInfo]]]:
    with node_process([*CAMERA, *args], domain_id, cwd=cwd), client_node("camera_test", domain_id) as (node, executor):
        images = {side: Collector() for side in ("left", "right")}
        infos = {side: Collector() for side in ("left", "right")}
        for side, collector in images.items():
            node.create_subscription(Image, f"stereo/{side}/image_raw", collector, RELIABLE)
            node.create_subscription(CameraInfo, f"stereo/{side}/camera_info", infos[side], 10)
        done = lambda: min(len(c.messages) for c in (*images.values(), *infos.values())) >= pairs
        assert spin_until(executor, done, 30.0), {k: len(v.messages) for k, v in images.items()}
        return {k: v.messages for k, v in images.items()}, {k: v.messages for k, v in infos.items()}


def by_stamp(messages: list[Image]) -> dict[int, Image]:
    return {stamp_ns(m): m for m in messages}


def test_image_folders_give_pairs_with_one_stamp_and_the_calibration(tmp_path: Path, ros_domain_id: int) -> None:
    left_dir, right_dir = write_folders(tmp_path, 4)
    images, infos = collect_pairs(
        [
            "-p",
            "source:=image_folders",
            "-p",
            f"left:={left_dir}",
            "-p",
            f"right:={right_dir}",
            "-p",
            "loop:=true",
            "-p",
            "rate_hz:=20.0",
            "-p",
            f"left_calibration:={CALIBRATION[0]}",
            "-p",
            f"right_calibration:={CALIBRATION[1]}",
            "-p",
            "left_frame_id:=cam_l",
        ],
        ros_domain_id,
    )
    left, right = by_stamp(images["left"]), by_stamp(images["right"])
    common = sorted(set(left) & set(right))
    assert len(common) >= 6 and len(set(left) ^ set(right)) <= 2
    indices = []
    for stamp in common:
        l_img, r_img = image_from_message(left[stamp], "sensor_msgs/msg/Image"), image_from_message(right[stamp], "sensor_msgs/msg/Image")
        index = int(l_img[0, 0]) // 40
        assert np.array_equal(l_img, pattern(index, 0)) and np.array_equal(r_img, pattern(index, 1))  # a true pair
        indices.append(index)
    assert all((b - a) % 4 == 1 for a, b in itertools.pairwise(indices))  # in file order, looping
    assert left[common[0]].header.frame_id == "cam_l" and right[common[0]].header.frame_id == "right_camera_optical_frame"
    for side, path in zip(("left", "right"), CALIBRATION, strict=True):
        calibration = load_calibration(path)
        info = infos[side][-1]
        assert list(info.k) == list(calibration.k) and list(info.p) == list(calibration.p) and list(info.d) == list(calibration.d)
        assert stamp_ns(info) in {stamp_ns(m) for m in images[side]}


def test_the_config_files_calibrations_are_found_through_the_package_share_from_any_directory(tmp_path: Path, ros_domain_id: int) -> None:
    """config/stereo_camera.yaml names its calibrations package://saccade_bringup/...: found from a working directory
    with no config/ in it, through the installed share (camera_info_manager's URL form)."""
    left_dir, right_dir = write_folders(tmp_path, 2)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    _, infos = collect_pairs(
        [
            "--params-file",
            str(REPO / "config" / "stereo_camera.yaml"),
            "-p",
            "source:=image_folders",
            "-p",
            f"left:={left_dir}",
            "-p",
            f"right:={right_dir}",
            "-p",
            "loop:=true",
            "-p",
            "rate_hz:=20.0",
        ],
        ros_domain_id,
        pairs=2,
        cwd=elsewhere,
    )
    for side, path in zip(("left", "right"), CALIBRATION, strict=True):
        assert list(infos[side][-1].k) == list(load_calibration(path).k) and infos[side][-1].k[0] > 0


def test_video_files_in_rgb8(tmp_path: Path, ros_domain_id: int) -> None:
    frames = {
        side: [np.dstack([pattern(i, s), np.full((48, 64), 100, np.uint8), np.full((48, 64), 200, np.uint8)]) for i in range(5)]
        for s, side in enumerate(("left", "right"))
    }  # BGR: blue tells index and side
    videos = {side: write_video(tmp_path / f"{side}.avi", frames[side]) for side in frames}
    images, infos = collect_pairs(
        [
            "-p",
            "source:=video_files",
            "-p",
            f"left:={videos['left']}",
            "-p",
            f"right:={videos['right']}",
            "-p",
            "loop:=true",
            "-p",
            "rate_hz:=20.0",
            "-p",
            "encoding:=rgb8",
        ],
        ros_domain_id,
    )
    left, right = by_stamp(images["left"]), by_stamp(images["right"])
    common = sorted(set(left) & set(right))
    assert len(common) >= 6
    for stamp in common:
        assert left[stamp].encoding == "rgb8"
        l_img, r_img = image_from_message(left[stamp], "sensor_msgs/msg/Image"), image_from_message(right[stamp], "sensor_msgs/msg/Image")
        assert l_img.shape == (48, 64, 3)
        index = round(int(l_img[0, 0, 0]) / 40)  # decoded to BGR: blue first (had the wire not been RGB, it would be swapped)
        assert np.abs(l_img.astype(int) - frames["left"][index]).max() <= 2
        assert np.abs(r_img.astype(int) - frames["right"][index]).max() <= 2
    info = infos["left"][-1]
    assert (info.width, info.height) == (64, 48) and not any(info.k)  # no calibration given: uncalibrated


def test_on_request_a_pair_is_published_only_when_asked_and_compressed_too(tmp_path: Path, ros_domain_id: int) -> None:
    left_dir, right_dir = write_folders(tmp_path, 4)
    args = [
        "-p",
        "source:=image_folders",
        "-p",
        f"left:={left_dir}",
        "-p",
        f"right:={right_dir}",
        "-p",
        "loop:=true",
        "-p",
        "rate_hz:=20.0",
        "-p",
        "capture_mode:=on_request",
        "-p",
        "compressed_format:=png",
    ]
    with node_process([*CAMERA, *args], ros_domain_id), client_node("camera_test", ros_domain_id) as (node, executor):
        raw, packed = Collector(), Collector()
        node.create_subscription(Image, "stereo/left/image_raw", raw, RELIABLE)
        node.create_subscription(CompressedImage, "stereo/left/image_raw/compressed", packed, RELIABLE)
        trigger = node.create_publisher(Header, TRIGGER_TOPIC, TRIGGER_QOS)
        assert spin_until(executor, lambda: trigger.get_subscription_count() > 0 and node.count_publishers("stereo/left/image_raw") > 0, 30.0)
        spin_until(executor, lambda: False, 1.5)
        assert raw.messages == [] and packed.messages == [], "pairs published without a request"
        asked = []
        for k in range(3):
            asked.append(node.get_clock().now())
            trigger.publish(Header(stamp=asked[-1].to_msg()))
            assert spin_until(executor, lambda k=k: len(raw.messages) > k and len(packed.messages) > k, 10.0), f"request {k} unanswered"
        spin_until(executor, lambda: False, 0.5)
    assert len(raw.messages) == len(packed.messages) == 3  # one pair per request, at the source's next frame
    for m, c, t in zip(raw.messages, packed.messages, asked, strict=True):
        assert stamp_ns(m) == stamp_ns(c) >= t.nanoseconds
        assert np.array_equal(cv2.imdecode(np.frombuffer(bytes(c.data), np.uint8), cv2.IMREAD_UNCHANGED), image_from_message(m, "sensor_msgs/msg/Image"))


def test_missing_or_bad_calibration_stops_the_node_with_the_file_named(tmp_path: Path, ros_domain_id: int) -> None:
    left_dir, right_dir = write_folders(tmp_path, 1)
    source = ["-p", "source:=image_folders", "-p", f"left:={left_dir}", "-p", f"right:={right_dir}"]
    missing = tmp_path / "nowhere.yaml"
    done = run_to_exit([*CAMERA, *source, "-p", f"left_calibration:={missing}"], ros_domain_id)
    assert done.returncode == 2 and f"calibration file '{missing}' cannot be read" in done.stderr, done.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text(CALIBRATION[0].read_text().replace("camera_matrix:", "camera_matrx:"))
    done = run_to_exit([*CAMERA, *source, "-p", f"right_calibration:={bad}"], ros_domain_id)
    assert done.returncode == 2 and "missing key(s) ['camera_matrix']" in done.stderr and str(bad) in done.stderr, done.stderr
