"""saccade_bag's core modules (all but ``*_node``/``*_ros``) import no ROS, like every core module (DESIGN.md §3)."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

PACKAGE = pathlib.Path(__file__).resolve().parents[2] / "src" / "saccade_bag" / "saccade_bag"


def test_bag_core_modules_import_no_ros() -> None:
    modules = sorted(f"saccade_bag.{p.stem}" for p in PACKAGE.glob("*.py") if not p.stem.endswith(("_node", "_ros")))
    assert {"saccade_bag.reader", "saccade_bag.writer", "saccade_bag.schemas", "saccade_bag.bag_learning"} <= set(modules)
    code = (
        "import importlib, json, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        "print(json.dumps(sorted(k for k in sys.modules if k.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'saccade_interfaces')"
        " or k.split('.')[0].endswith('_msgs'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
