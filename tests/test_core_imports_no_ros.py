"""Core modules (everything but the ROS adapters) import no ROS: DESIGN.md §3."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

SRC = pathlib.Path(__file__).resolve().parents[1] / "src"
PURE_PACKAGES = ["saccade_sim", "saccade_ptu_driver", "saccade_learner", "saccade_controller", "saccade_bag", "saccade_stereo_camera"]
# ROS adapters: node modules and the bag tools, which by nature talk ROS.
ADAPTER_SUFFIXES = ("_node", "_ros")


def core_modules() -> list[str]:
    mods = []
    for pkg in PURE_PACKAGES:
        for path in sorted((SRC / pkg / pkg).glob("*.py")):
            if path.stem == "__init__" or path.stem.endswith(ADAPTER_SUFFIXES):
                continue
            mods.append(f"{pkg}.{path.stem}")
    return mods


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
