#!/usr/bin/env python3
"""The live simulated graph: exploratory saccades per second end to end, centring service latency, idle CPU.

    python bench/bench_graph.py [--saccades 30] [--centre 8] [--rig bumblebee_ptu_d46] [--json PATH]

Starts sim + ptu_driver + learner + controller as separate processes (private ROS domain, loopback
only), measures each node's CPU while idle (before any goal: the sim renders only for subscribers,
so the learner's and controller's image subscriptions keep it rendering), runs the exploration
through the learner/explore action, trains, then times controller/center_feature calls.

The floor is what the unit itself allows: the trapezoidal moves these saccades made (the rig's
speed, acceleration and base speed) plus its settling time, each axis moving once its command has
crossed the serial line (``PP<n> `` then ``TP<n> ``, the longer move first, 10 bits a character at the
sim's ``emulator_baud``: 7 ms a command at 9600 baud). The software overhead of a saccade is
what it took beyond that: for exploration the mean saccade time minus the floor; for a centring
saccade its search, the move phase beyond the physical move, the wait for a stereo pair exposed
after the move, and SIFT with the re-detection (``CentringSaccade`` reports each).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

import rclpy
import yaml

from saccade_bringup.demo import run, summary
from saccade_bringup.graph import IMAGE_LINKS, Graph, simulated_graph
from saccade_model.samples import SampleSet
from saccade_ptu_driver.protocol import Axis, axis_command, encode
from saccade_sim.motion import move_duration
from saccade_sim.rig import PtuSpec, load_rig

TICKS = os.sysconf("SC_CLK_TCK")
CONFIG = Path(__file__).resolve().parents[1] / "config"


def emulator_baud(overrides: dict[str, object]) -> int:
    """The sim's ``emulator_baud``: an override, else its parameter file's (0: an unpaced line)."""
    if "emulator_baud" in overrides:
        return int(overrides["emulator_baud"])  # type: ignore[call-overload]
    return int(yaml.safe_load((CONFIG / "sim.yaml").read_text())["/**"]["ros__parameters"]["emulator_baud"])


def unit_floor(ptu: PtuSpec, baud: int, start: tuple[float, float], target: tuple[float, float]) -> float:
    """What the unit itself needs for a saccade: each axis moves once its own command has crossed the line (the
    longer move's first: the order that ends soonest), then the settling."""
    char = 10.0 / baud if baud else 0.0
    speed, accel, base = ptu.max_speed_deg_s, ptu.acceleration_deg_s2, ptu.base_speed_deg_s
    moves = sorted(
        ((move_duration(new_deg - old_deg, speed, accel, base), len(encode([axis_command(axis, "P", new)])))
         for axis, old, new, old_deg, new_deg in zip((Axis.PAN, Axis.TILT), ptu.to_steps(*start), ptu.to_steps(*target),
                                                     start, target, strict=True) if new != old),
        reverse=True,
    )  # fmt: skip
    sent, end = 0.0, 0.0
    for duration, characters in moves:
        sent += characters * char
        end = max(end, sent + duration)
    return end + ptu.settle_time_s if moves else 0.0


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS  # utime + stime


class CpuSampler:
    """Each node's CPU seconds sampled every ``period`` s in a thread: the CPU a phase of the run took."""

    def __init__(self, pids: dict[str, int], period: float = 0.25) -> None:
        self.pids, self.period = pids, period
        self.samples: list[tuple[float, dict[str, float]]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.samples.append((time.monotonic(), {n: cpu_seconds(p) for n, p in self.pids.items()}))
            self._stop.wait(self.period)

    def __enter__(self) -> CpuSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def between(self, t0: float, t1: float) -> dict[str, float]:
        """CPU seconds of each node from the last sample at or before ``t0`` to the first at or after ``t1``."""
        first = max((s for s in self.samples if s[0] <= t0), key=lambda s: s[0], default=self.samples[0])
        last = min((s for s in self.samples if s[0] >= t1), key=lambda s: s[0], default=self.samples[-1])
        return {n: last[1][n] - first[1][n] for n in self.pids}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--saccades", type=int, default=30)
    p.add_argument("--centre", type=int, default=8)
    p.add_argument("--idle", type=float, default=5.0, help="seconds of idle CPU measurement")
    p.add_argument("--rig", default="bumblebee_ptu_d46", help="rig (config/rigs): bumblebee_ptu_d46_17 has a 300 deg/s unit")
    p.add_argument("--joint-rate", type=float, help="ptu_driver publish_rate_hz (default: the simulated graph's)")
    p.add_argument("--settle", type=float, help="learner settle_time_s (default: the simulated graph's)")
    p.add_argument("--pipeline-depth", type=int, help="learner pipeline_depth (default: the parameter file's)")
    p.add_argument("--camera-rate", type=float, help="sim rate_hz (default: the simulated graph's)")
    p.add_argument("--image-link", default="stream_triggered", choices=sorted(IMAGE_LINKS), help="how the images reach the learner "
                   "and controller (saccade_bringup.graph.IMAGE_LINKS): the raw stream, or pairs asked on stereo/trigger")
    p.add_argument("--json", type=Path, help="write the figures here")
    a = p.parse_args()
    overrides: dict[str, dict[str, object]] = {"sim": {}, "ptu_driver": {}, "learner": {}}
    if a.joint_rate is not None:
        overrides["ptu_driver"]["publish_rate_hz"] = a.joint_rate
    if a.settle is not None:
        overrides["learner"]["settle_time_s"] = a.settle
    if a.pipeline_depth is not None:
        overrides["learner"]["pipeline_depth"] = a.pipeline_depth
    if a.camera_rate is not None:
        overrides["sim"]["rate_hz"] = a.camera_rate
    os.environ.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        graph = Graph(simulated_graph(work, rig=a.rig, overrides=overrides, image_link=a.image_link), log_dir=work / "logs")
        rclpy.init()
        node = rclpy.create_node("bench_graph")
        try:
            with graph:
                time.sleep(8.0)  # let every node connect
                before = {n: cpu_seconds(pr.pid) for n, pr in graph.processes.items()}
                time.sleep(a.idle)
                idle = {n: 100 * (cpu_seconds(pr.pid) - before[n]) / a.idle for n, pr in graph.processes.items()}
                args = argparse.Namespace(saccades=a.saccades, centre=a.centre, prototypes=16000, timeout=120.0, workdir=work)
                with CpuSampler({n: pr.pid for n, pr in graph.processes.items()}) as sampler:
                    out = run(node, args, graph)
                t_explore = out["explore_started_monotonic"]
                explore_cpu = sampler.between(t_explore, t_explore + out["explore_seconds"])
            samples = SampleSet.load(work / "explore.samples")
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    print("\n--- bench_graph ---")
    print(f"rig: {a.rig}; explore: {out['explore_message']}")
    # what the unit itself allows: the trapezoidal moves of these saccades plus the rig's settling time
    ptu, baud = load_rig(a.rig).ptu, emulator_baud(overrides["sim"])
    moves = [unit_floor(ptu, baud, tuple(r.start), tuple(r.target)) for r in samples.records]  # type: ignore[arg-type]
    floor = statistics.fmean(moves)
    rate = out["saccades_per_second"]
    overhead = out["explore_seconds"] / max(len(moves), 1) - floor
    # steady state: the pace between the first and the last pair of this run (a long exploration's pace), free of the
    # start (the first capture) and of the end (the last pair's SIFT and matching, which no next move hides)
    stamps = [r.stamp for r in samples.records[-a.saccades :]]
    steady_moves = moves[-a.saccades :][1:]
    steady = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 2 and stamps[-1] > stamps[0] else float("nan")
    steady_floor = statistics.fmean(steady_moves) if steady_moves else floor
    print(f"explore_saccades_per_s={rate:.2f} ({a.saccades} saccades in {out['explore_seconds']:.1f} s, end to end)")
    print(f"floor_saccades_per_s={1 / floor:.2f} (mean command + move + settle {floor:.3f} s at {ptu.max_speed_deg_s:g} deg/s, "
          f"{ptu.acceleration_deg_s2:g} deg/s^2, {baud} baud); ours {100 * rate * floor:.0f} % of it end to end; "
          f"overhead {overhead:.3f} s per saccade")  # fmt: skip
    print(f"steady_saccades_per_s={steady:.2f} (pair stamps from the first to the last saccade); floor for those moves "
          f"{1 / steady_floor:.2f}/s: {100 * steady * steady_floor:.0f} % of it [target >= 90 %, goal 95 %]; overhead "
          f"{1 / steady - steady_floor:.3f} s per saccade")  # fmt: skip
    cores = os.cpu_count() or 1
    total_cpu = sum(explore_cpu.values())
    print("CPU while exploring, per saccade: " + ", ".join(f"{n} {v / a.saccades:.3f} s" for n, v in explore_cpu.items())
          + f"; all {total_cpu / a.saccades:.3f} s = {100 * total_cpu / (cores * out['explore_seconds']):.0f} % of {cores} cores")  # fmt: skip
    lat = [r["latency_s"] for r in out["requests"]]
    steps = [st for r in out["requests"] for st in r["steps"]]
    parts: dict[str, list[float]] = {"search": [], "move beyond the unit": [], "capture": [], "SIFT + re-detection": [], "total": []}
    for st in steps:
        beyond = st["move_s"] - unit_floor(ptu, baud, tuple(st["start_deg"]), tuple(st["target_deg"]))
        parts["search"].append(st["search_s"])
        parts["move beyond the unit"].append(beyond)
        parts["capture"].append(st["capture_s"])
        parts["SIFT + re-detection"].append(st["detect_s"])
        parts["total"].append(st["search_s"] + beyond + st["capture_s"] + st["detect_s"])
    request_overhead = [sum(st["search_s"] + st["move_s"] - unit_floor(ptu, baud, tuple(st["start_deg"]), tuple(st["target_deg"]))
                            + st["capture_s"] + st["detect_s"] for st in r["steps"]) for r in out["requests"]]  # fmt: skip
    if lat:
        print(f"center_feature_latency_s median={statistics.median(lat):.2f} min={min(lat):.2f} max={max(lat):.2f} "
              f"({len(steps)} saccades in {len(lat)} requests)")  # fmt: skip
        print("software overhead per centring saccade, median s: " + ", ".join(f"{k} {statistics.median(v):.3f}" for k, v in parts.items())
              + "  [target: total <= 0.25 s]")  # fmt: skip
        print(f"software overhead per request, median {statistics.median(request_overhead):.3f} s")
    print(summary(out["requests"]))
    if a.json is not None:
        figures = {
            "rig": a.rig, "saccades_per_s": rate, "floor_saccades_per_s": 1 / floor, "fraction_of_floor": rate * floor,
            "overhead_s_per_saccade": overhead, "steady_saccades_per_s": steady,
            "steady_fraction_of_floor": steady * steady_floor, "steady_overhead_s_per_saccade": 1 / steady - steady_floor,
            "centre_latency_median_s": statistics.median(lat) if lat else None,
            "centre_overhead_median_s": statistics.median(parts["total"]) if steps else None,
            "centre_request_overhead_median_s": statistics.median(request_overhead) if lat else None,
            "centre_overhead_parts_median_s": {k: statistics.median(v) for k, v in parts.items()} if steps else {},
            "explore_message": out["explore_message"], "idle_cpu_percent": idle,
            "explore_cpu_s_per_saccade": {n: v / a.saccades for n, v in explore_cpu.items()},
        }  # fmt: skip
        a.json.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"figures written to {a.json}")
    for name, pct in idle.items():
        print(f"idle_cpu_percent {name}={pct:.1f}")


if __name__ == "__main__":
    main()
