"""Helpers of the bag tests: serialise messages without ROS (mcap-ros2-support encoders) and write small bags."""

from __future__ import annotations

import importlib.util
import pathlib
import sys
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from saccade_bag.schemas import message_definition
from saccade_bag.writer import BagWriter

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLE_BAG = ROOT / "bags" / "sim_explore_small.mcap"
IMAGE, JOINTS, STRING = "sensor_msgs/msg/Image", "sensor_msgs/msg/JointState", "std_msgs/msg/String"


def encoder(type_name: str) -> Callable[[Any], bytes]:
    """CDR encoder of ``type_name`` built from the installed schema."""
    return serialize_dynamic(type_name, message_definition(type_name))[type_name]


def image_msg(i: int, width: int = 64, height: int = 48) -> dict[str, Any]:
    """Image ``i``: seeded noise, stamp ``(100 + i) s``."""
    data = np.random.default_rng(i).integers(0, 256, (height, width), dtype=np.uint8).tobytes()
    return {
        "header": {"stamp": {"sec": 100 + i, "nanosec": i}, "frame_id": "cam"},
        "height": height,
        "width": width,
        "encoding": "mono8",
        "is_bigendian": 0,
        "step": width,
        "data": data,
    }


def joint_msg(i: int) -> dict[str, Any]:
    """Joint state ``i``."""
    return {
        "header": {"stamp": {"sec": 100 + i, "nanosec": i}, "frame_id": ""},
        "name": ["ptu_pan", "ptu_tilt"],
        "position": [0.01 * i, -0.01 * i],
        "velocity": [],
        "effort": [],
    }


def write_test_bag(
    path: pathlib.Path, n: int = 30, *, period_s: float = 0.1, width: int = 64, height: int = 48, **writer_args: Any
) -> list[tuple[str, int, bytes]]:
    """A bag of ``n`` images on ``/cam`` and ``n`` joint states on ``/js``, ``period_s`` apart; returns ``(topic, log_ns, data)``."""
    enc_image, enc_joint = encoder(IMAGE), encoder(JOINTS)
    written = []
    with BagWriter(path, **writer_args) as writer:
        writer.add_topic("/cam", IMAGE)
        writer.add_topic("/js", JOINTS)
        for i in range(n):
            t = 1_000_000_000 + int(i * period_s * 1e9)
            for topic, data in (("/cam", enc_image(image_msg(i, width, height))), ("/js", enc_joint(joint_msg(i)))):
                writer.write(topic, data, t)
                written.append((topic, t, data))
                t += 1000
    return written


def load_generator() -> ModuleType:
    """``bags/make_sample_bag.py`` as a module."""
    spec = importlib.util.spec_from_file_location("make_sample_bag", ROOT / "bags" / "make_sample_bag.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("make_sample_bag", module)
    spec.loader.exec_module(module)
    return module
