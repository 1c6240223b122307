#!/usr/bin/env python3
"""Exploration through a third-party PTU driver beside ours, in one run: saccades per second and the ratio.

    python bench/bench_third_party_driver.py [--saccades 30] [--rounds 1] [--invert-pan] [--json PATH]

Runs the simulated graph twice per round, each time as separate processes on a private ROS domain:
with our ``ptu_driver`` (the simulated graph's: 20 Hz ``joint_states``, ``ptu/moving``, ``ptu/arrived``,
``ptu/limits``) and with the stand-in of flir_ptu's shape (``tests/nodes/flir_standin.py``: 10 Hz
``joint_states`` of positions and commanded speeds only; the learner gets the range from its parameters
and learns the step from the positions, and judges the settling from them). Same rig, scene, seed and
camera. For each it prints the end-to-end rate (goal to result), the steady rate (the pairs' stamps from
the first to the last saccade) and, from ``ptu/cmd`` and ``stereo/trigger`` seen by this process, the
median time from a command to the capture request beyond the unit's own move (the settling judged) and
from the capture request to the next command (capture, SIFT, planning). Timings on a shared machine
vary with its load: compare the ratio of the two, measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT / "tests" / "nodes"))
from bench_graph import emulator_baud, unit_floor  # noqa: E402
from flir_standin import standin_graph  # noqa: E402

from saccade_bringup.demo import run  # noqa: E402
from saccade_bringup.graph import Graph, simulated_graph  # noqa: E402
from saccade_model.samples import SampleSet  # noqa: E402
from saccade_sim.rig import load_rig  # noqa: E402

RIG = "bumblebee_ptu_d46"


class Timeline:
    """Arrival times (monotonic) of the head's commands and capture requests."""

    def __init__(self, node: Node) -> None:
        self.commands: list[float] = []
        self.triggers: list[float] = []
        node.create_subscription(JointState, "ptu/cmd", lambda _: self.commands.append(time.monotonic()), 10)
        node.create_subscription(Header, "stereo/trigger", lambda _: self.triggers.append(time.monotonic()), 10)

    def phases(self, t0: float, t1: float, floors: list[float]) -> tuple[float, float]:
        """Median (command -> capture request) minus the unit's move, and (capture request -> next command) [s]."""
        cmds = [t for t in self.commands if t0 <= t <= t1]
        settle, after = [], []
        for k, (c, floor) in enumerate(zip(cmds, floors, strict=False)):
            trig = next((t for t in self.triggers if t > c), math.nan)
            settle.append(trig - c - floor)
            if k + 1 < len(cmds):
                after.append(cmds[k + 1] - trig)
        return statistics.median(settle), statistics.median(after) if after else math.nan


def one(kind: str, saccades: int, invert_pan: bool) -> dict[str, float]:
    ptu = load_rig(RIG).ptu
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if kind == "ours":
            nodes = simulated_graph(work, rig=RIG)
        else:
            limits = {"pan_limits_deg": [ptu.pan_min_deg, ptu.pan_max_deg], "tilt_limits_deg": [ptu.tilt_min_deg, ptu.tilt_max_deg]}
            nodes = standin_graph(work, rig=RIG, invert_pan=invert_pan, overrides={"learner": limits, "controller": limits})
        env = dict(os.environ)
        env["PYTHONPATH"] = f"{ROOT / 'tests' / 'nodes'}{os.pathsep}{env.get('PYTHONPATH', '')}"
        graph = Graph(nodes, env=env, log_dir=work / "logs")
        node = rclpy.create_node(f"bench_third_party_{kind}")
        timeline = Timeline(node)
        try:
            with graph:
                time.sleep(8.0)  # every node connected, the limits settled (a driver without ptu/limits: 5 s after its first state)
                args = argparse.Namespace(saccades=saccades, centre=0, prototypes=16000, timeout=120.0, workdir=work)
                out = run(node, args, graph)
            samples = SampleSet.load(work / "explore.samples")
        finally:
            node.destroy_node()
    records = samples.records[-saccades:]
    stamps = [r.stamp for r in records]
    floors = [unit_floor(ptu, emulator_baud({}), tuple(r.start), tuple(r.target)) for r in records]  # type: ignore[arg-type]
    t0 = out["explore_started_monotonic"]
    settle, after = timeline.phases(t0, t0 + out["explore_seconds"], floors)
    return {
        "end_to_end_per_s": out["saccades_per_second"],
        "steady_per_s": (len(stamps) - 1) / (stamps[-1] - stamps[0]),
        "settle_beyond_move_s": settle,
        "capture_to_next_command_s": after,
        "floor_s": statistics.fmean(floors),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--saccades", type=int, default=30)
    p.add_argument("--rounds", type=int, default=1, help="ours then the stand-in, this many times")
    p.add_argument("--invert-pan", action="store_true", help="the stand-in inverts the pan (flir_ptu's invert_pan)")
    p.add_argument("--json", type=Path)
    a = p.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rclpy.init()
    results: dict[str, list[dict[str, float]]] = {"ours": [], "flir_standin": []}
    try:
        for _ in range(a.rounds):
            for kind in results:
                results[kind].append(one(kind, a.saccades, a.invert_pan))
                print(kind, results[kind][-1], flush=True)
    finally:
        rclpy.try_shutdown()
    med = {k: {f: statistics.median(r[f] for r in v) for f in v[0]} for k, v in results.items()}
    print(
        f"\n--- bench_third_party_driver ({a.saccades} saccades x {a.rounds} round(s), {RIG}, pan "
        f"{'inverted' if a.invert_pan else 'as the unit'}; measured on a shared machine) ---"
    )
    for kind, m in med.items():
        print(
            f"{kind:13s} end to end {m['end_to_end_per_s']:.2f}/s, steady {m['steady_per_s']:.2f}/s; median settle beyond "
            f"the unit's move {m['settle_beyond_move_s']:.3f} s, capture request to next command "
            f"{m['capture_to_next_command_s']:.3f} s (unit's move {m['floor_s']:.3f} s)"
        )
    for f in ("end_to_end_per_s", "steady_per_s"):
        print(f"ratio flir_standin / ours, {f}: {med['flir_standin'][f] / med['ours'][f]:.2f} [target >= 0.80]")
    if a.json is not None:
        a.json.write_text(json.dumps({"results": results, "median": med}, indent=2) + "\n")


if __name__ == "__main__":
    main()
