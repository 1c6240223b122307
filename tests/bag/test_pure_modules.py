"""saccade_bag's core modules (all but ``*_node``/``*_ros``) import no ROS, like every core module (DESIGN.md §3)."""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import subprocess
import sys

import numpy as np

PACKAGE = pathlib.Path(__file__).resolve().parents[2] / "src" / "saccade_bag" / "saccade_bag"


def test_bag_core_modules_import_no_ros() -> None:
    modules = sorted(f"saccade_bag.{p.stem}" for p in PACKAGE.glob("*.py") if not p.stem.endswith(("_node", "_ros")))
    assert {"saccade_bag.reader", "saccade_bag.writer", "saccade_bag.schemas"} <= set(modules)
    code = (
        "import importlib, json, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        "print(json.dumps(sorted(k for k in sys.modules if k.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'saccade_interfaces')"
        " or k.split('.')[0].endswith('_msgs'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_a_saccade_record_takes_the_pair_nearest_its_stamp_not_the_first_within_the_tolerance(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """A stream frame and a pair exposed on request can lie within the pairing tolerance of each other: the bag's
    earlier one must not take the record's place (the live learner used the exact stamp)."""
    from saccade_core.saccade_record import SaccadeRecord
    from saccade_learner import bag_learning
    from saccade_learner.segmentation import SettleCriteria
    from saccade_ros.messages import SaccadeMessage

    monkeypatch.setattr(bag_learning, "_pixels", lambda value: (value, value))

    class Out:
        def __init__(self) -> None:
            self.saccades: list[tuple[float, float]] = []

        def view(self, pair):  # type: ignore[no-untyped-def]
            return pair.stamp

        def saccade(self, start, end, *rest):  # type: ignore[no-untyped-def]
            self.saccades.append((start, end))

    def record(start_stamp: float, start: tuple[float, float], end: tuple[float, float]) -> SaccadeMessage:
        r = SaccadeRecord(start=np.array(start), end=np.array(end), points=np.empty((0, 8)), stamp=start_stamp + 1)
        return SaccadeMessage(r, start_stamp, start_stamp + 1, start_stamp, math.nan, math.nan, True, "", 0, "base_link")

    records = [record(10.0, (0.0, 0.0), (1.0, 2.0)), record(11.0, (1.0, 2.0), (3.0, 4.0))]
    tol = SettleCriteria().pair_tolerance_s
    stamps = [10.0 - 0.5 * tol, 10.0, 11.0 + 0.4 * tol, 11.0, 12.0, 12.0 + 0.9 * tol, 12.7]  # the bag's order
    events = iter([("pair", s, s) for s in stamps])
    out, skipped = Out(), []  # type: ignore[var-annotated]
    bag_learning._by_records(events, records, SettleCriteria(), out, skipped)  # type: ignore[arg-type]
    assert out.saccades == [(10.0, 11.0), (11.0, 12.0)] and skipped == []
    out, skipped = Out(), []
    unstamped = dataclasses.replace(record(20.0, (0.0, 0.0), (1.0, 1.0)), start_stamp=math.nan)  # a zero start stamp in the bag
    bag_learning._by_records(iter([("pair", s, s) for s in stamps]), [*records, unstamped], SettleCriteria(), out, skipped)  # type: ignore[arg-type]
    assert out.saccades == [(10.0, 11.0), (11.0, 12.0)] and skipped == ["1 saccade records without a start or end stamp"]
