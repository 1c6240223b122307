#!/usr/bin/env python3
"""The live simulated graph: exploration against the unit's floor, centring latency and its parts, CPU, memory, cold start.

    python bench/bench_graph.py [--saccades 30] [--centre 8] [--rig bumblebee_ptu_d46] [--json PATH]
    python bench/bench_graph.py --cores 1 [--rig R] --json PATH      # the robot-computer profile

Starts sim + ptu_driver + learner + controller as separate processes (private ROS domain, loopback
only), sends an exploration of one saccade as soon as the learner answers (the cold start to the
first answered explore goal), measures each node's CPU while the graph rests, runs the exploration
through the learner/explore action, trains, then times controller/center_feature calls. At the end
each node's resident memory (``VmRSS``, and where it goes: ``memory_map.py``).

``--cores N``: every node process runs pinned to the first N cores (``taskset -c 0-(N-1)``, the
benchmark's own client on the others where there are any), as on a small robot computer
(``--sim-off-cores``: all but the sim, which stands in for the unit and the cameras and runs on the
other cores, as their own hardware would; its rendering is then not charged to the robot), and the
same work runs first on all cores as the reference (``--no-reference`` skips it): its figures are
printed beside the pinned ones, with the ratios. Then the graph starts twice more, pinned, with the
model already trained (a robot switched on again): the time from the first process start to the
first answered centring request with numba's compile cache warm (the runs before filled it) and cold
(an empty ``NUMBA_CACHE_DIR``). ``--no-cold-start`` skips those.

The floor is what the unit itself allows: the trapezoidal moves these saccades made (the rig's
speed, acceleration and base speed) plus its settling time, each axis moving once its command has
crossed the serial line (``PP<n> `` then ``TP<n> ``, the longer move first, 10 bits a character at the
sim's ``emulator_baud``: 7 ms a command at 9600 baud). The software overhead of a saccade is
what it took beyond that: for exploration the mean saccade time minus the floor; for a centring
saccade its search, the move phase beyond the physical move, the wait for a stereo pair exposed
after the move, and the detection (SIFT of the re-detection windows, or of the whole pair) with the
re-detection (``CentringSaccade`` reports each).

``--json`` writes, among others: ``centring_software_s_median``, ``exploration_fraction_of_floor``
(end to end; ``exploration_steady_fraction_of_floor`` between the first and the last pair),
``center_latency_s_median``, ``rss_mb_by_node`` (after the work), ``idle_cpu_fraction`` (of one core,
all nodes together), ``cpu_s_per_saccade`` and ``cpu_s_per_request`` by node, ``cold_start_s``, and
``reference`` (the same figures on all cores) with ``center_latency_ratio_to_reference``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import rclpy
import yaml
from memory_map import breakdown
from rclpy.action import ActionClient
from rclpy.node import Node

from saccade_bringup.demo import run, summary
from saccade_bringup.graph import IMAGE_LINKS, Graph, simulated_graph
from saccade_interfaces.action import Explore
from saccade_interfaces.srv import CenterFeature
from saccade_model.samples import SampleSet
from saccade_ptu_driver.protocol import Axis, axis_command, encode
from saccade_sim.motion import move_duration
from saccade_sim.rig import PtuSpec, load_rig

TICKS = os.sysconf("SC_CLK_TCK")
CONFIG = Path(__file__).resolve().parents[1] / "config"
READY_TIMEOUT_S = 180.0
REST_S = 3.0  # the rest after the work before each node's memory is read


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
        (
            (move_duration(new_deg - old_deg, speed, accel, base), len(encode([axis_command(axis, "P", new)])))
            for axis, old, new, old_deg, new_deg in zip((Axis.PAN, Axis.TILT), ptu.to_steps(*start), ptu.to_steps(*target), start, target, strict=True)
            if new != old
        ),
        reverse=True,
    )
    sent, end = 0.0, 0.0
    for duration, characters in moves:
        sent += characters * char
        end = max(end, sent + duration)
    return end + ptu.settle_time_s if moves else 0.0


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS  # utime + stime


def rss_mb(pid: int) -> float:
    return next(int(line.split()[1]) for line in Path(f"/proc/{pid}/status").read_text().splitlines() if line.startswith("VmRSS:")) / 1024.0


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


@dataclasses.dataclass(frozen=True)
class Setup:
    """What one graph start runs with."""

    rig: str
    overrides: dict[str, dict[str, object]]
    image_link: str
    cpus: str | None  # taskset's list for the node processes; None: this process's own
    numba_cache: Path
    sim_cpus: str | None = None  # the sim's own list (it stands in for the unit and the cameras); None: ``cpus``

    def graph(self, work: Path) -> Graph:
        specs = simulated_graph(work, rig=self.rig, overrides=self.overrides, image_link=self.image_link)
        if self.cpus is not None:
            specs = [
                dataclasses.replace(s, prefix=("taskset", "-c", self.sim_cpus if s.name == "sim" and self.sim_cpus is not None else self.cpus)) for s in specs
            ]
        env = {**os.environ, "NUMBA_CACHE_DIR": str(self.numba_cache)}
        return Graph(specs, env=env, log_dir=work / "logs")


_WARM_UP = """
from saccade_controller.planning import ModelPlanner
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import explore
from saccade_model.forward_model import ForwardModel
from saccade_model.samples import SampleSet, SampleSetMetadata
from saccade_sim.head import SimulatedHead

head, records = SimulatedHead(), []
explore(head, 8, ExplorationPlanner(head.limits, random_state=0), on_saccade=lambda step: records.append(step.record))
samples = SampleSet(records, SampleSetMetadata())
model = ForwardModel(n_prototypes=300, geometry="fit", local_model="affine", random_state=0).fit(samples.inputs, samples.outputs)
ModelPlanner(model).warm_up()
"""


def warm_numba_cache(cache: Path) -> float:
    """Fill numba's cache ``cache`` with what training and centring compile (a model fitted on 8 simulated saccades,
    its search warmed up, in a child process); the seconds it took."""
    import subprocess  # noqa: PLC0415

    started = time.monotonic()
    subprocess.run([sys.executable, "-c", _WARM_UP], env={**os.environ, "NUMBA_CACHE_DIR": str(cache)}, check=True)
    return time.monotonic() - started


def _wait(node: Node, future: Any, deadline: float, what: str) -> Any:
    while not future.done():
        if time.monotonic() > deadline:
            raise TimeoutError(f"no answer from {what} in time")
        rclpy.spin_once(node, timeout_sec=0.05)
    return future.result()


def first_explore(node: Node, graph: Graph, started: float) -> float:
    """Seconds from the graph's start to the answer of a first exploration of one saccade."""
    client = ActionClient(node, Explore, "learner/explore")
    deadline = started + READY_TIMEOUT_S
    while not client.server_is_ready():
        if graph.failed():
            raise RuntimeError(f"a node exited while starting: {graph.failed()}")
        if time.monotonic() > deadline:
            raise TimeoutError("learner/explore did not come up")
        rclpy.spin_once(node, timeout_sec=0.05)
    handle = _wait(node, client.send_goal_async(Explore.Goal(saccades=1)), deadline, "explore")
    result = _wait(node, handle.get_result_async(), deadline, "explore").result
    if not result.success:
        raise RuntimeError(f"the first exploration failed: {result.message}")
    return time.monotonic() - started


def first_centring(node: Node, graph: Graph, started: float) -> tuple[float, str]:
    """Seconds from the graph's start to the first centring request answered (not refused), and its message."""
    client = node.create_client(CenterFeature, "controller/center_feature")
    deadline = started + READY_TIMEOUT_S
    while time.monotonic() < deadline:
        if graph.failed():
            raise RuntimeError(f"a node exited while starting: {graph.failed()}")
        if not client.service_is_ready():
            rclpy.spin_once(node, timeout_sec=0.05)
            continue
        res = _wait(node, client.call_async(CenterFeature.Request(random_feature=True)), deadline, "center_feature")
        if res.status != CenterFeature.Response.STATUS_REFUSED:
            return time.monotonic() - started, res.message
        time.sleep(0.2)
    raise TimeoutError("no centring request answered in time")


def work_run(setup: Setup, a: argparse.Namespace, work: Path, node: Node) -> dict[str, Any]:
    """One graph start doing the whole work: first exploration, rest, exploration, training, centring, memory."""
    graph = setup.graph(work)
    started = time.monotonic()
    with graph:
        pids = {n: pr.pid for n, pr in graph.processes.items()}
        cold_explore = first_explore(node, graph, started)
        time.sleep(2.0)  # the first saccade's matching and message settle
        before = {n: cpu_seconds(p) for n, p in pids.items()}
        time.sleep(a.idle)
        idle = {n: (cpu_seconds(p) - before[n]) / a.idle for n, p in pids.items()}
        args = argparse.Namespace(saccades=a.saccades, centre=a.centre, prototypes=16000, timeout=120.0, workdir=work)
        with CpuSampler(pids) as sampler:
            out = run(node, args, graph)
        t_explore = out["explore_started_monotonic"]
        explore_cpu = sampler.between(t_explore, t_explore + out["explore_seconds"])
        centre_cpu = sampler.between(out["trained_monotonic"], out["requests"][-1]["done_monotonic"]) if out["requests"] else {}
        time.sleep(REST_S)  # the graph at rest after its work (a node hands a request's buffers back soon after it)
        rss = {n: rss_mb(p) for n, p in pids.items()}
        memory = {n: breakdown(p) for n, p in pids.items()}
    samples = SampleSet.load(work / "explore.samples")
    return {
        "out": out,
        "idle": idle,
        "explore_cpu": explore_cpu,
        "centre_cpu": centre_cpu,
        "rss": rss,
        "memory": memory,
        "records": samples.records[-a.saccades :],
        "cold_explore_s": cold_explore,
    }


def restart_run(setup: Setup, work: Path, node: Node) -> tuple[float, str]:
    """The graph started again with its model trained: seconds to the first answered centring request."""
    graph = setup.graph(work)
    started = time.monotonic()
    with graph:
        return first_centring(node, graph, started)


def figures(run_out: dict[str, Any], ptu: PtuSpec, baud: int, a: argparse.Namespace) -> dict[str, Any]:
    """The named figures of one work run."""
    out, records = run_out["out"], run_out["records"]
    moves = [unit_floor(ptu, baud, tuple(r.start), tuple(r.target)) for r in records]  # type: ignore[arg-type]
    floor = statistics.fmean(moves)
    rate = out["saccades_per_second"]
    stamps = [r.stamp for r in records]
    steady = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 2 and stamps[-1] > stamps[0] else float("nan")
    steady_floor = statistics.fmean(moves[1:]) if len(moves) > 1 else floor
    steps = [st for r in out["requests"] for st in r["steps"]]
    parts: dict[str, list[float]] = {"search": [], "move beyond the unit": [], "capture": [], "detection": [], "total": []}
    for st in steps:
        beyond = st["move_s"] - unit_floor(ptu, baud, tuple(st["start_deg"]), tuple(st["target_deg"]))
        for key, value in (("search", st["search_s"]), ("move beyond the unit", beyond), ("capture", st["capture_s"]), ("detection", st["detect_s"])):
            parts[key].append(value)
        parts["total"].append(st["search_s"] + beyond + st["capture_s"] + st["detect_s"])
    lat = [r["latency_s"] for r in out["requests"]]
    n_requests = max(len(out["requests"]), 1)
    # a request's latency: the unit's own motion of its saccades, their software, and the rest (the capture and SIFT of
    # the view the target is picked in, the pick, the answer on its way back)
    latency_parts: dict[str, list[float]] = {"the unit's motion": [], "saccades' software": [], "the view, the pick, the answer": []}
    for r in out["requests"]:
        unit = sum(unit_floor(ptu, baud, tuple(st["start_deg"]), tuple(st["target_deg"])) for st in r["steps"])
        steps_s = sum(st["search_s"] + st["move_s"] + st["capture_s"] + st["detect_s"] for st in r["steps"])
        latency_parts["the unit's motion"].append(unit)
        latency_parts["saccades' software"].append(steps_s - unit)
        latency_parts["the view, the pick, the answer"].append(r["latency_s"] - steps_s)
    vectors = [r.n_samples for r in records]
    return {
        "rig": a.rig,
        "world": a.world or "clean",
        "saccades_per_s": rate,
        "floor_saccades_per_s": 1 / floor,
        "exploration_fraction_of_floor": rate * floor,
        "exploration_steady_fraction_of_floor": steady * steady_floor,
        "exploration_overhead_s_per_saccade": out["explore_seconds"] / max(len(moves), 1) - floor,
        "center_latency_s_median": statistics.median(lat) if lat else None,
        "centring_software_s_median": statistics.median(parts["total"]) if steps else None,
        "centring_software_parts_s_median": {k: statistics.median(v) for k, v in parts.items()} if steps else {},
        "center_latency_parts_s_median": {k: statistics.median(v) for k, v in latency_parts.items()} if lat else {},
        "centring_saccades": len(steps),
        "requests": len(lat),
        "cpu_s_per_saccade": {n: v / a.saccades for n, v in run_out["explore_cpu"].items()},
        "cpu_s_per_request": {n: v / n_requests for n, v in run_out["centre_cpu"].items()},
        "idle_cpu_fraction": sum(run_out["idle"].values()),
        "idle_cpu_fraction_by_node": run_out["idle"],
        "rss_mb_by_node": run_out["rss"],
        "rss_breakdown_mb_by_node": run_out["memory"],
        "first_explore_answered_s": run_out["cold_explore_s"],
        "summary": summary(out["requests"]),
        "explore_message": out["explore_message"],
        "motion_vectors_per_saccade_median": statistics.median(vectors) if vectors else None,
    }


def report(label: str, f: dict[str, Any], reference: dict[str, Any] | None) -> None:
    """Print one run's figures, as ratios to the unit's floor and (when given) to the reference run."""

    def vs(key: str) -> str:
        if reference is None or not reference.get(key) or f.get(key) is None:
            return ""
        return f" ({f[key] / reference[key]:.2f}x the all-core run's {reference[key]:.3f})"

    print(f"\n--- {label} ---")
    print(
        f"exploration: {f['saccades_per_s']:.2f} saccades/s = {100 * f['exploration_fraction_of_floor']:.0f} % of the unit's floor "
        f"{f['floor_saccades_per_s']:.2f}/s end to end, {100 * f['exploration_steady_fraction_of_floor']:.0f} % steady; overhead "
        f"{f['exploration_overhead_s_per_saccade']:.3f} s a saccade"
    )
    if f.get("motion_vectors_per_saccade_median") is not None:
        print(f"motion vectors kept per saccade, median {f['motion_vectors_per_saccade_median']:.0f} (world {f['world']})")
    print(
        "CPU seconds per exploratory saccade: "
        + ", ".join(f"{n} {v:.3f}" for n, v in f["cpu_s_per_saccade"].items())
        + f"; all {sum(f['cpu_s_per_saccade'].values()):.3f}"
    )
    print("CPU seconds per centring request: " + ", ".join(f"{n} {v:.3f}" for n, v in f["cpu_s_per_request"].items()))
    if f["center_latency_s_median"] is not None:
        print(
            f"center_feature latency median {f['center_latency_s_median']:.3f} s{vs('center_latency_s_median')}: "
            + ", ".join(f"{k} {v:.3f}" for k, v in f["center_latency_parts_s_median"].items())
        )
        print(
            f"centring software per saccade, median {f['centring_software_s_median']:.3f} s{vs('centring_software_s_median')} "
            "[target <= 0.05 s]: " + ", ".join(f"{k} {v:.4f}" for k, v in f["centring_software_parts_s_median"].items())
        )
    print(
        f"idle CPU of the resting graph: {100 * f['idle_cpu_fraction']:.1f} % of one core [target <= 10 %]: "
        + ", ".join(f"{n} {100 * v:.1f} %" for n, v in f["idle_cpu_fraction_by_node"].items())
    )
    print("resident memory after the work, MB [target <= 300 each]: " + ", ".join(f"{n} {v:.0f}" for n, v in f["rss_mb_by_node"].items()))
    for n, parts in f["rss_breakdown_mb_by_node"].items():
        print(f"  {n}: " + ", ".join(f"{k} {v:.0f}" for k, v in parts.items()))
    print(f"first explore goal answered {f['first_explore_answered_s']:.1f} s after the first process started")
    print(f["summary"])


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--saccades", type=int, default=30)
    p.add_argument("--centre", type=int, default=8)
    p.add_argument("--idle", type=float, default=5.0, help="seconds of idle CPU measurement")
    p.add_argument("--rig", default="bumblebee_ptu_d46", help="rig (config/rigs): bumblebee_ptu_d46_17 has a 300 deg/s unit")
    p.add_argument("--cores", type=int, default=None, help="pin the nodes to this many cores (the robot-computer profile)")
    p.add_argument("--no-reference", action="store_true", help="with --cores: skip the reference run on all cores")
    p.add_argument(
        "--sim-off-cores",
        action="store_true",
        help="with --cores: the sim (the unit and the cameras it stands in for) on the other cores, so the pinned cores run only what a robot computer runs",
    )
    p.add_argument("--no-cold-start", action="store_true", help="with --cores: skip the two restarts with a trained model")
    p.add_argument("--joint-rate", type=float, help="ptu_driver publish_rate_hz (default: the simulated graph's)")
    p.add_argument("--settle", type=float, help="learner settle_time_s (default: the simulated graph's)")
    p.add_argument("--pipeline-depth", type=int, help="learner pipeline_depth (default: the parameter file's)")
    p.add_argument("--camera-rate", type=float, help="sim rate_hz (default: the simulated graph's)")
    p.add_argument("--world", help="sim world (saccade_sim.world: messy, a phenomenon, a combination, a YAML path; default: the simulated graph's, clean)")
    p.add_argument("--redetect-scope", choices=("window", "image", "radius"), help="controller redetect_scope (default: its file's)")
    p.add_argument(
        "--image-link",
        default="triggered",
        choices=sorted(IMAGE_LINKS),
        help="how the images reach the learner "
        "and controller (saccade_bringup.graph.IMAGE_LINKS): pairs asked on stereo/trigger (the simulated graph's "
        "default), also the stream, or the stream only",
    )
    p.add_argument("--json", type=Path, help="write the figures here")
    p.add_argument("--keep", type=Path, help="work in this directory and keep it (the nodes' logs, sample sets, models)")
    a = p.parse_args(argv)
    cores = os.cpu_count() or 1
    if a.cores is not None and not 1 <= a.cores <= cores:
        p.error(f"--cores must be within 1..{cores} (this machine's cores), got {a.cores}")
    if a.sim_off_cores and (a.cores is None or a.cores >= cores):
        p.error(f"--sim-off-cores needs --cores below this machine's {cores} cores, got --cores {a.cores}")
    return a


def _overrides(a: argparse.Namespace) -> dict[str, dict[str, object]]:
    overrides: dict[str, dict[str, object]] = {"sim": {}, "ptu_driver": {}, "learner": {}, "controller": {}}
    for node, key, value in (
        ("ptu_driver", "publish_rate_hz", a.joint_rate),
        ("learner", "settle_time_s", a.settle),
        ("learner", "pipeline_depth", a.pipeline_depth),
        ("sim", "rate_hz", a.camera_rate),
        ("sim", "world", a.world),
        ("controller", "redetect_scope", a.redetect_scope),
    ):
        if value is not None:
            overrides[node][key] = value
    return overrides


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    all_cores = os.cpu_count() or 1
    pinned = a.cores is not None and a.cores < all_cores
    cpus = f"0-{a.cores - 1}" if pinned else None
    if pinned:  # the benchmark's own client stays off the nodes' cores
        os.sched_setaffinity(0, set(range(a.cores, all_cores)))
    os.environ.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ptu, baud = load_rig(a.rig).ptu, emulator_baud(_overrides(a)["sim"])
    result: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) if a.keep is None else a.keep
        root.mkdir(parents=True, exist_ok=True)
        warm_cache = root / "numba_cache"
        print(f"numba's cache filled in {warm_numba_cache(warm_cache):.0f} s (every run below starts with it warm)", flush=True)
        rclpy.init()
        node = rclpy.create_node("bench_graph")
        try:
            reference = None
            if pinned and not a.no_reference:
                # on every core: this process is pinned off the nodes' cores, and its children would inherit that
                every = f"0-{all_cores - 1}"
                ref = work_run(Setup(a.rig, _overrides(a), a.image_link, every, warm_cache), a, root / "reference", node)
                reference = figures(ref, ptu, baud, a)
                report(f"reference: all {all_cores} cores", reference, None)
            sim_cpus = f"{a.cores}-{all_cores - 1}" if a.sim_off_cores else None
            main_setup = Setup(a.rig, _overrides(a), a.image_link, cpus, warm_cache, sim_cpus)
            result = figures(work_run(main_setup, a, root / "main", node), ptu, baud, a)
            result["cores"] = a.cores if pinned else all_cores
            if reference is not None:
                result["reference"] = reference
                lat, ref_lat = result["center_latency_s_median"], reference["center_latency_s_median"]
                result["center_latency_ratio_to_reference"] = lat / ref_lat if lat and ref_lat else None
            result["sim_off_cores"] = bool(a.sim_off_cores)
            where = f"pinned to {a.cores} core(s){', the sim on the others' if a.sim_off_cores else ''}" if pinned else "all cores"
            report(f"{where} (rig {a.rig})", result, reference)
            if pinned and not a.no_cold_start:
                warm = restart_run(main_setup, root / "main", node)
                cold = restart_run(dataclasses.replace(main_setup, numba_cache=root / "numba_cold"), root / "main", node)
                result["cold_start_s"] = {
                    "first_explore_answered": result["first_explore_answered_s"],
                    "first_centring_answered_warm_cache": warm[0],
                    "first_centring_answered_cold_cache": cold[0],
                }
                print(
                    f"cold start, model trained, pinned: first centring answered {warm[0]:.1f} s after the first process "
                    f"started with a warm numba cache [target <= 10 s], {cold[0]:.1f} s with an empty one [target <= 60 s]"
                )
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    if a.json is not None:
        a.json.write_text(json.dumps(result, indent=2, default=str) + "\n")
        print(f"figures written to {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
