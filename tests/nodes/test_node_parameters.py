"""Node parameters: config/*.yaml files, --params-file and -p overrides, refused bad values."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from node_helpers import Collector, get_parameters, run_to_exit
from rosclient import client_node, spin_until
from rosproc import node_process, ros_env
from sensor_msgs.msg import JointState

from saccade_description import state_publisher_node
from saccade_ptu_driver import ptu_driver_node
from saccade_sim import sim_node
from saccade_sim.ptu_emulator import EmulatorConfig, PtuEmulator
from saccade_stereo_camera import stereo_camera_node

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]
NODES = {
    "ptu_driver": (ptu_driver_node, "saccade_ptu_driver.ptu_driver_node"),
    "sim": (sim_node, "saccade_sim.sim_node"),
    "stereo_camera": (stereo_camera_node, "saccade_stereo_camera.stereo_camera_node"),
    "state_publisher": (state_publisher_node, "saccade_description.state_publisher_node"),
}


@pytest.mark.parametrize("name", sorted(NODES))
def test_config_file_sets_every_declared_parameter_to_a_default_of_its_type(name: str) -> None:
    module, _ = NODES[name]
    data = yaml.safe_load((REPO / "config" / f"{name}.yaml").read_text())
    assert list(data) == ["/**"] and list(data["/**"]) == ["ros__parameters"]  # a namespaced node gets them too
    values = data["/**"]["ros__parameters"]
    declared = {p: default for p, default, _ in module.PARAMETERS}
    assert sorted(values) == sorted(declared)
    for key, value in values.items():
        assert type(value) is type(declared[key]), f"{name}.{key}: {value!r} vs default {declared[key]!r}"
    for p, _, descriptor in module.PARAMETERS:
        assert descriptor.description, f"{name}.{p} has no description"


def test_params_file_and_overrides_take_effect(tmp_path: Path, ros_domain_id: int) -> None:
    link = tmp_path / "ptu"
    own = tmp_path / "head.yaml"
    # keyed like config/*.yaml: rcl merges a node's sections in the order their keys first appear, and ``-p`` values
    # join the ``/**`` section, so a section keyed by the node's own name would win over them
    own.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"joint_names": ["head_pan", "head_tilt"], "publish_rate_hz": 2.0}}}))
    args = [
        "-m",
        "saccade_ptu_driver.ptu_driver_node",
        "--ros-args",
        "--params-file",
        str(REPO / "config" / "ptu_driver.yaml"),
        "--params-file",
        str(own),
        "-p",
        f"port:={link}",
        "-p",
        "publish_rate_hz:=20.0",
        "-p",
        "rest_rate_hz:=0.0",  # the rate at rest too
    ]
    unit = PtuEmulator(EmulatorConfig(baudrate=None), link_path=link)
    unit.start()
    try:
        with node_process(args, ros_domain_id), client_node("params_test", ros_domain_id) as (node, executor):
            joints = Collector()
            node.create_subscription(JointState, "joint_states", joints, 50)
            assert spin_until(executor, lambda: len(joints.messages) >= 2, 20.0), "no joint_states"
            t0 = time.monotonic()
            spin_until(executor, lambda: time.monotonic() > t0 + 2.0, 3.0)
            rate = len(joints.since(t0)) / 2.0
            assert 12.0 <= rate <= 24.0, f"{rate} Hz: the -p override of 20 Hz did not win over the files' 2 Hz"
            assert list(joints.last.name) == ["head_pan", "head_tilt"]  # from the second file
            values = get_parameters(node, executor, "ptu_driver", ["limits_mode", "default_speed_deg_s", "port", "joint_names"])
            assert values == {"limits_mode": "clamp", "default_speed_deg_s": 30.0, "port": str(link), "joint_names": ["head_pan", "head_tilt"]}
    finally:
        unit.stop()


def test_a_node_in_a_namespace_gets_the_config_file_and_a_users_node_keyed_file(tmp_path: Path, ros_domain_id: int) -> None:
    """ROS 2 matches a bare ``controller:`` key only in the root namespace: the files' ``/**`` keys reach ``/head7/controller``
    (its file's values that differ from the node's defaults), and a user's ``/**/controller`` section reaches it while
    the same file's ``/**/learner`` section does not."""
    own = tmp_path / "head7.yaml"
    own.write_text(
        yaml.safe_dump(
            {"/**/controller": {"ros__parameters": {"tolerance_deg": 0.3, "max_saccades": 2}}, "/**/learner": {"ros__parameters": {"n_candidates": 7}}}
        )
    )
    args = [
        "-m",
        "saccade_controller.controller_node",
        "--ros-args",
        "-r",
        "__ns:=/head7",
        "--params-file",
        str(REPO / "config" / "controller.yaml"),
        "--params-file",
        str(own),
        "-p",
        f"model_path:={tmp_path / 'none.model'}",
    ]
    with node_process(args, ros_domain_id), client_node("namespace_params_test", ros_domain_id) as (node, executor):
        values = get_parameters(node, executor, "head7/controller", ["redetect_radius_px", "nominal_focal_length_px", "tolerance_deg", "max_saccades"])
    from saccade_controller.controller_node import PARAMETERS

    defaults = {name: default for name, default, _ in PARAMETERS}
    assert (defaults["redetect_radius_px"], defaults["nominal_focal_length_px"]) != (30.0, 460.0)  # else the test shows nothing
    assert values == {"redetect_radius_px": 30.0, "nominal_focal_length_px": 460.0, "tolerance_deg": 0.3, "max_saccades": 2}


@pytest.mark.parametrize(
    ("name", "override", "words"),
    [
        ("ptu_driver", "publish_rate_hz:=500.0", "publish_rate_hz out of range Min: 0.5, Max: 50.0, value: 500.0"),
        ("ptu_driver", "baud:=7", "baud out of range. Min: 300, Max: 115200, value: 7"),
        ("ptu_driver", "limits_mode:=sideways", "limits_mode must be one of clamp, reject; got 'sideways'"),
        ("ptu_driver", "joint_names:=[a, a]", "joint_names must be two distinct non-empty names"),
        ("sim", "rate_hz:=0.0", "rate_hz out of range Min: 0.1, Max: 60.0, value: 0.0"),
        ("sim", "rig:=no_such_rig", "unknown rig 'no_such_rig'; known: ['bumblebee_ptu_d46', 'bumblebee_ptu_d46_17']"),
        ("stereo_camera", "source:=firewire", "source must be one of"),
        ("stereo_camera", "encoding:=yuv422", "encoding must be one of bgr8, mono8, rgb8; got 'yuv422'"),
        ("ptu_driver", "publish_rate:=5.0", "unknown parameter(s) for ptu_driver: 'publish_rate' (did you mean 'publish_rate_hz'?)"),
        ("state_publisher", "frame_prefix:=/left", "frame prefix must be empty or letters"),
        ("state_publisher", "joint_names:=[ptu_pan, ptu_pan]", "joint_names must be two different non-empty names"),
        ("state_publisher", "urdf_file:=/no/such.urdf", "No such file or directory: '/no/such.urdf'"),
    ],
)
def test_bad_values_stop_the_node_with_the_range_or_choices_in_the_message(name: str, override: str, words: str, ros_domain_id: int) -> None:
    _, module = NODES[name]
    done = run_to_exit(["-m", module, "--ros-args", "-p", override], ros_domain_id)
    output = done.stdout + done.stderr
    assert done.returncode == 2, output
    assert f"{name}: bad parameter:" in output and words in output, output


@pytest.mark.parametrize(("package", "executable"), [("saccade_ptu_driver", "ptu_driver"), ("saccade_sim", "sim"), ("saccade_stereo_camera", "stereo_camera")])
def test_installed_executables_are_where_ros2_run_looks(package: str, executable: str, ros_domain_id: int) -> None:
    """``ros2 run PKG EXE`` runs ``<prefix>/lib/PKG/EXE``: it must exist there and be the node."""
    path = REPO / "install" / package / "lib" / package / executable
    assert path.is_file() and os.access(path, os.X_OK), f"{path} missing: run tools/setup.sh"
    done = subprocess.run(
        [str(path), "--ros-args", "-p", "no_such_parameter:=1", "-r", "__node:=renamed", "-p", "rate_hz:=-1.0", "-p", "publish_rate_hz:=-1.0"],
        env=ros_env(ros_domain_id),
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert done.returncode == 2 and f"{executable}: bad parameter:" in done.stderr and "out of range" in done.stderr, done.stderr
