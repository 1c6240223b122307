"""The RViz config and the Foxglove layout show what the graph publishes: the robot model on /robot_description, frames of
the generated model and the learned ones, image topics the nodes publish, and a look_at publisher of the controller's type."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from saccade_description.frames import LEARNED_OPTICAL_FRAMES
from saccade_description.robot_tree import RobotTree
from saccade_description.urdf import head_urdf
from saccade_sim.rig import load_rig

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "saccade_description"
SHARE = ROOT / "install" / "saccade_description" / "share" / "saccade_description"
# the image topics the graph publishes (tests/description/test_tf_over_dds.py sees each of them over DDS)
IMAGE_TOPICS = {"/stereo/left/image_raw", "/stereo/right/image_raw", "/controller/debug_image", "/learner/debug_image"}


def _walk(value: Any) -> list[Any]:
    out = [value]
    if isinstance(value, dict):
        for v in value.values():
            out += _walk(v)
    elif isinstance(value, list):
        for v in value:
            out += _walk(v)
    return out


def test_the_rviz_config_shows_the_model_the_frames_and_the_images() -> None:
    config = yaml.safe_load((PACKAGE / "rviz" / "head.rviz").read_text())
    assert (SHARE / "rviz" / "head.rviz").is_file(), "run tools/setup.sh"
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "base_link"
    displays = {d["Class"]: d for d in manager["Displays"]}
    model = displays["rviz_default_plugins/RobotModel"]
    assert model["Description Source"] == "Topic" and model["Description Topic"]["Value"] == "/robot_description"
    assert model["Description Topic"]["Durability Policy"] == "Transient Local"  # robot_description is latched
    links = set(RobotTree.from_urdf(head_urdf(load_rig("bumblebee_ptu_d46"))).links) | set(LEARNED_OPTICAL_FRAMES)
    frames = set(displays["rviz_default_plugins/TF"]["Frames"]) - {"All Enabled"}
    assert set(LEARNED_OPTICAL_FRAMES) <= frames <= links
    images = {d["Topic"]["Value"] for d in manager["Displays"] if d["Class"] == "rviz_default_plugins/Image"}
    assert images == IMAGE_TOPICS


def test_the_foxglove_layout_shows_the_model_the_images_and_publishes_look_at() -> None:
    layout = json.loads((PACKAGE / "foxglove" / "head_layout.json").read_text())
    assert (SHARE / "foxglove" / "head_layout.json").is_file(), "run tools/setup.sh"
    panels = layout["configById"]
    placed = {v for v in _walk(layout["layout"]) if isinstance(v, str) and "!" in v}
    assert placed == set(panels)
    scene = panels["3D!head"]
    assert scene["followTf"] == "base_link" and scene["topics"]["/robot_description"]["visible"]
    images = {p["imageMode"]["imageTopic"] for name, p in panels.items() if name.startswith("Image!")}
    assert images == IMAGE_TOPICS - {"/stereo/right/image_raw"}
    look = panels["Publish!look_at"]
    assert (look["topicName"], look["datatype"]) == ("/look_at", "geometry_msgs/msg/PointStamped")
    assert set(json.loads(look["value"])) == {"header", "point"}
    controller = (ROOT / "src/saccade_controller/saccade_controller/controller_node.py").read_text()
    assert 'create_subscription(PointStamped, "look_at"' in controller
