"""Core modules (everything but the ROS adapters) import no ROS: DESIGN.md §3."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

SRC = pathlib.Path(__file__).resolve().parents[1] / "src"
PURE_PACKAGES = [
    "saccade_core",
    "saccade_model",
    "saccade_sim",
    "saccade_ptu_driver",
    "saccade_learner",
    "saccade_controller",
    "saccade_bag",
    "saccade_stereo_camera",
    "saccade_description",
]
# ROS adapters: node modules and the bag tools, which by nature talk ROS.
ADAPTER_SUFFIXES = ("_node", "_ros")
# saccade_ros is the ROS seam, but its message decoding is duck-typed and pure (the bag tools read rosbags' messages with
# it), and so are its request-path sandbox, the camera_info calibration files and the parts that let the head use any PTU
# driver (the step from positions, URDF limits, where the range comes from, settling from positions)
PURE_SEAM_MODULES = [
    "saccade_ros.messages",
    "saccade_ros.sandbox",
    "saccade_ros.calibration",
    "saccade_ros.joint_steps",
    "saccade_ros.urdf_limits",
    "saccade_ros.limit_sources",
    "saccade_ros.position_settling",
]


def core_modules() -> list[str]:
    mods = []
    for pkg in PURE_PACKAGES:
        for path in sorted((SRC / pkg / pkg).glob("*.py")):
            if path.stem == "__init__" or path.stem.endswith(ADAPTER_SUFFIXES):
                continue
            mods.append(f"{pkg}.{path.stem}")
    return mods + PURE_SEAM_MODULES


def test_there_are_core_modules_to_check() -> None:
    assert len(core_modules()) >= 2


def test_core_modules_import_no_ros() -> None:
    code = (
        "import importlib, json, sys\n"
        f"mods = {core_modules()!r}\n"
        "for m in mods: importlib.import_module(m)\n"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('rclpy', 'rosidl_runtime_py') or k.endswith('_msgs') "
        "or k.split('.')[0] == 'saccade_interfaces')\n"
        "print(json.dumps(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    leaked = json.loads(out.stdout.strip().splitlines()[-1])
    assert leaked == [], f"core modules pulled in ROS modules: {leaked}"


# Which package's core modules may import which of ours (docs/ARCHITECTURE.md): saccade_core imports none;
# the simulator and the driver stand on saccade_core alone, never on the learning they serve.
ALLOWED = {
    "saccade_core": set(),
    "saccade_sim": {"saccade_core"},
    "saccade_ptu_driver": {"saccade_core"},
    "saccade_model": {"saccade_core"},
    "saccade_learner": {"saccade_core", "saccade_model", "saccade_bag", "saccade_ros"},  # saccade_ros: its pure modules only
    "saccade_bag": {"saccade_core", "saccade_ros"},  # saccade_ros.messages only: pure; nothing of the learning
    "saccade_description": {"saccade_core", "saccade_sim", "saccade_model"},  # the rig's kinematics, the fitted head geometry
}


def test_the_shared_parts_and_the_simulator_stand_apart_from_the_learning() -> None:
    code = (
        "import importlib, json, sys\n"
        f"mods = {core_modules()!r}\n"
        f"allowed = {ALLOWED!r}\n"
        "out = {}\n"
        "for pkg in allowed:\n"
        "    before = set(sys.modules)\n"
        "    for m in [m for m in mods if m.split('.')[0] == pkg]: importlib.import_module(m)\n"
        "    ours = {k.split('.')[0] for k in sys.modules if k.startswith('saccade_')} - {pkg}\n"
        "    out[pkg] = sorted(ours - set(allowed[pkg]))\n"
        "    for k in [k for k in sys.modules if k.startswith('saccade_')]: del sys.modules[k]\n"
        "print(json.dumps(out))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == dict.fromkeys(ALLOWED, [])
