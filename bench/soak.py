#!/usr/bin/env python3
"""A soak of the live simulated graph: explore, train and centre for a long time while a bag records it all.

    python bench/soak.py --minutes 30 [--saccades 1000] [--centres 300] [--sample-every 30] [--json PATH]

Starts sim + ptu_driver + learner + controller (private ROS domain, loopback only) and the recorder
(default topics: images, camera infos, joint states, commands, saccades) as separate processes,
samples every process's resident memory and CPU every ``--sample-every`` s, explores ``--saccades``
through ``learner/explore``, trains, centres ``--centres`` random features through
``controller/center_feature``, stops the graph and then the recorder, and learns the bag again
(``learn_from_bag``, segmented by the recorded Saccade records). It prints, and checks:

* memory: no process grows by more than 50 MB within a phase after its warm-up: the exploration after
  its first 5 minutes, the centring after its first minute and first 10 requests (training, loading the
  model and compiling its search are steps, not leaks); growth is the largest resident size later than
  the three samples after the warm-up minus the largest of those three (see ``growth``); a phase too short
  for that is not judged;
* nothing dropped: the sample set holds every exploratory saccade, the bag every Saccade record;
* pace: the exploration's saccade rate in its last third is at least 90 % of that in its first;
* the bag teaches the same sample set: the exploratory saccades learnt from the bag have the live
  run's states and motion vectors.

``--minutes`` is a budget: the run stops exploring or centring when it is spent (and says so). Exit
status 0 when every check passed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.node import Node

from saccade_bag.reader import BagReader
from saccade_bringup.demo import run, summary
from saccade_bringup.graph import Graph, simulated_graph
from saccade_learner.bag_learning import learn_from_bag
from saccade_model.samples import KIND_EXPLORE, SampleSet
from saccade_ros.node import malloc_thread_heaps

TICKS = os.sysconf("SC_CLK_TCK")
GROWTH_LIMIT_MB = 50.0
WARMUP_S = 300.0  # the exploration's first 5 minutes
RECORDED = ("/joint_states", "/ptu/cmd", "/saccades", "/stereo/left/image_raw", "/stereo/right/image_raw")  # the bag's checks need these


def wait_for_recorder(node: Node, topics: tuple[str, ...], recorder: subprocess.Popen[bytes], timeout: float = 60.0) -> None:
    """Until the recorder subscribes to every one of ``topics`` (it does once it sees their publishers), so that the
    bag holds the run from its first pair; RuntimeError naming the topics it lacks after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        missing = [t for t in topics if not any(i.node_name == "recorder" for i in node.get_subscriptions_info_by_topic(t))]
        if not missing:
            return
        if recorder.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"the recorder does not record {missing} after {timeout:g} s (exit status {recorder.poll()})")
        time.sleep(0.1)


LEVEL_SAMPLES = 3  # samples after a warm-up whose largest is the working level (see growth)
WARMUP_REQUESTS = 10  # the centring's first requests (with a cold numba cache the first one compiles the search)
PACE_LIMIT = 0.9


def usage(pid: int) -> tuple[float, float]:
    """Resident memory [MB] and CPU time [s] of a process."""
    rss_kb = next(int(line.split()[1]) for line in Path(f"/proc/{pid}/status").read_text().splitlines() if line.startswith("VmRSS:"))
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return rss_kb / 1024.0, (int(fields[11]) + int(fields[12])) / TICKS


class Sampler(threading.Thread):
    """Samples ``usage`` of every process every ``period`` s until stopped."""

    def __init__(self, processes: dict[str, subprocess.Popen[Any]], period: float) -> None:
        super().__init__(daemon=True)
        self.processes, self.period = processes, period
        self.samples: list[dict[str, Any]] = []
        self.t0 = time.monotonic()
        self._stop_event = threading.Event()

    def sample(self) -> None:
        row: dict[str, Any] = {"t_s": time.monotonic() - self.t0}
        for name, proc in self.processes.items():
            if proc.poll() is None:
                try:
                    row[name] = (*usage(proc.pid), malloc_thread_heaps(proc.pid))
                except (OSError, StopIteration):  # it ended between the poll and the read
                    continue
        self.samples.append(row)
        cells = "  ".join(f"{n} {v[0]:6.0f} MB {v[1]:7.1f} s {v[2]} arenas" for n, v in row.items() if n != "t_s")
        print(f"[soak {row['t_s']:7.0f} s] {cells}", flush=True)

    def run(self) -> None:
        while not self._stop_event.wait(self.period):
            self.sample()

    def stop(self) -> None:
        self._stop_event.set()
        self.join()
        self.sample()


def growth(samples: list[dict[str, Any]], name: str, start_s: float, end_s: float, level_s: float) -> float:
    """Largest resident memory in ``(start_s + level_s, end_s]`` minus the working level, the largest in
    ``[start_s, start_s + level_s]`` [MB] (NaN without samples in both).

    The working level is a maximum, not one sample: between the nodes' 30-s hand-backs of free memory a
    node's resident size swings by the temporaries of a request (SIFT of a pair: about 60 MB), so one
    sample may catch it low; a leak raises the later maxima above the first ones."""
    rows = [(r["t_s"], r[name][0]) for r in samples if name in r]
    level = [rss for t, rss in rows if start_s <= t <= start_s + level_s]
    later = [rss for t, rss in rows if start_s + level_s < t <= end_s]
    if not level or not later:
        return float("nan")
    return max(later) - max(level)


def pace(stamps: list[float]) -> tuple[float, float]:
    """Saccades per second in the first and the last third of an exploration (from its pairs' stamps)."""
    third = len(stamps) // 3
    if third < 2:
        return float("nan"), float("nan")

    def rate(s: list[float]) -> float:
        return (len(s) - 1) / (s[-1] - s[0]) if s[-1] > s[0] else float("nan")

    return rate(stamps[:third]), rate(stamps[-third:])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--minutes", type=float, default=30.0, help="time budget of the run [30]")
    p.add_argument("--saccades", type=int, default=1000)
    p.add_argument("--centres", type=int, default=300)
    p.add_argument("--sample-every", type=float, default=30.0, help="seconds between memory/CPU samples [30]")
    p.add_argument("--rig", default="bumblebee_ptu_d46")
    p.add_argument("--workdir", type=Path, help="keep the sample set, model, bag and logs here (default: a temporary directory)")
    p.add_argument("--json", type=Path, help="write the figures here")
    a = p.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(20 + os.getpid() % 60))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    tmp = None if a.workdir is not None else tempfile.TemporaryDirectory()
    work = a.workdir if a.workdir is not None else Path(tmp.name)  # type: ignore[union-attr]
    work.mkdir(parents=True, exist_ok=True)
    bag = work / "soak.mcap"
    deadline = time.monotonic() + 60.0 * a.minutes
    graph = Graph(simulated_graph(work, rig=a.rig), log_dir=work / "logs")
    recorder_log = open(work / "recorder.log", "wb")  # noqa: SIM115
    recorder = subprocess.Popen(
        [sys.executable, "-m", "saccade_bag.record_node", "-o", str(bag)], start_new_session=True, stdout=recorder_log, stderr=subprocess.STDOUT
    )
    rclpy.init()
    node = rclpy.create_node("soak")
    figures: dict[str, Any] = {"rig": a.rig, "minutes_budget": a.minutes}
    try:
        with graph:
            sampler = Sampler({**graph.processes, "recorder": recorder}, a.sample_every)
            sampler.start()
            # the budget: about 0.8 s per saccade and 1.5 s per request (the benchmark's pace), whatever is left
            budget = max(deadline - time.monotonic() - 120.0, 60.0)
            saccades = min(a.saccades, int(budget * 0.65 / 0.8))
            centres = min(a.centres, int(budget * 0.35 / 1.5))
            if (saccades, centres) != (a.saccades, a.centres):
                print(f"soak: the {a.minutes:g}-minute budget allows {saccades} saccades and {centres} requests", flush=True)
            args = argparse.Namespace(saccades=saccades, centre=centres, prototypes=16000, timeout=120.0, workdir=work)
            wait_for_recorder(node, RECORDED, recorder)
            out = run(node, args, graph)
            sampler.stop()
            figures["run_s"] = sampler.samples[-1]["t_s"]
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        if recorder.poll() is None:
            os.killpg(recorder.pid, signal.SIGINT)  # after the graph: the bag holds everything it published
            recorder.wait(timeout=120)
        recorder_log.close()
    live = SampleSet.load(out["dataset"])
    explored = [r for r in live.records if r.kind == KIND_EXPLORE][-saccades:]
    reader = BagReader(bag)
    bag_saccades = reader.topics["/saccades"].message_count if "/saccades" in reader.topics else 0
    centring_saccades = sum(r["saccades"] for r in out["requests"])
    learnt = learn_from_bag(bag, segmentation="saccades")
    from_bag = [r for r in learnt.samples.records if r.kind == KIND_EXPLORE]
    same = len(from_bag) == len(explored) and all(
        a_.n_samples == b_.n_samples and np.allclose(a_.start, b_.start) and np.allclose(a_.end, b_.end) and np.allclose(a_.points, b_.points)
        for a_, b_ in zip(from_bag, explored, strict=False)
    )
    if not same:
        differ = [
            (k, a_.n_samples, b_.n_samples, round(a_.stamp, 3), round(b_.stamp, 3))
            for k, (a_, b_) in enumerate(zip(explored, from_bag, strict=False))
            if not (a_.n_samples == b_.n_samples and np.allclose(a_.points, b_.points))
        ]
        print(
            f"soak: {len(explored)} live and {len(from_bag)} bag saccades; differing (index, live vectors, bag vectors, "
            f"live stamp, bag stamp): {differ[:10]}; skipped by the bag: {learnt.skipped[:5] if hasattr(learnt, 'skipped') else '?'}"
        )
    names = [n for n in sampler.samples[0] if n != "t_s"]
    # Memory, phase by phase: training and loading the model are steps, not leaks, so each phase is judged after its
    # own warm-up: the exploration after its first 5 minutes, the centring after its first minute and its first
    # WARMUP_REQUESTS requests (the model loaded, the compiled search compiled or read from numba's cache).
    explore_start = out["explore_started_monotonic"] - sampler.t0
    explore_end, trained = explore_start + out["explore_seconds"], out["trained_monotonic"] - sampler.t0
    done = [r["done_monotonic"] - sampler.t0 for r in out["requests"]]
    centring_warm = max(trained + 60.0, done[WARMUP_REQUESTS - 1] if len(done) >= WARMUP_REQUESTS else trained + 60.0)
    windows = {"exploration": (explore_start + WARMUP_S, explore_end), "centring": (centring_warm, figures["run_s"])}
    level_s = LEVEL_SAMPLES * a.sample_every
    grown = {phase: {n: growth(sampler.samples, n, lo, hi, level_s) for n in names} for phase, (lo, hi) in windows.items()}
    first, last = pace([r.stamp for r in explored])
    checks: dict[str, bool] = {}
    for phase, (lo, hi) in windows.items():
        if hi - lo >= level_s + 2 * a.sample_every and all(np.isfinite(g) for g in grown[phase].values()):
            checks[f"no process grows by more than {GROWTH_LIMIT_MB:g} MB in the {phase} after its warm-up"] = all(
                g <= GROWTH_LIMIT_MB for g in grown[phase].values()
            )
        else:
            print(f"soak: memory in the {phase} not judged: {max(hi - lo, 0.0):.0f} s after its warm-up, too short")
    checks |= {
        "every exploratory saccade in the sample set": len(explored) == saccades and out["explore_message"].startswith("completed"),
        "every Saccade record in the bag": bag_saccades == saccades + centring_saccades,
        f"the pace in the last third >= {100 * PACE_LIMIT:.0f} % of the first": last >= PACE_LIMIT * first,
        "the bag teaches the live run's exploratory saccades": same,
    }
    figures.update(
        saccades=saccades,
        centres=centres,
        saccades_per_s=out["saccades_per_second"],
        pace_first_third=first,
        pace_last_third=last,
        rss_growth_mb=grown,
        phase_windows_s=windows,
        peak_rss_mb={n: max(r[n][0] for r in sampler.samples if n in r) for n in names},
        cpu_s={n: max(r[n][1] for r in sampler.samples if n in r) for n in names},
        malloc_heaps={n: max(r[n][2] for r in sampler.samples if n in r) for n in names},
        bag_bytes=bag.stat().st_size,
        bag_saccade_records=bag_saccades,
        centring_saccades=centring_saccades,
        bag_learnt_saccades=len(from_bag),
        centred_within_0_6_deg=sum(1 for r in out["requests"] if r["success"] and r["error_deg"] <= 0.6),
        centre_latency_median_s=statistics.median(r["latency_s"] for r in out["requests"]) if out["requests"] else None,
        checks=checks,
        samples=sampler.samples,
    )
    print("\n--- soak ---")
    print(
        f"{saccades} exploratory saccades at {out['saccades_per_second']:.2f}/s (first third {first:.2f}/s, last {last:.2f}/s); "
        f"{centres} requests: {summary(out['requests'])}"
    )
    for n in names:
        print(
            f"{n:11s} peak {figures['peak_rss_mb'][n]:7.1f} MB; growth after the warm-up: exploration "
            f"{grown['exploration'][n]:+6.1f} MB, centring {grown['centring'][n]:+6.1f} MB; CPU {figures['cpu_s'][n]:7.1f} s; "
            f"{figures['malloc_heaps'][n]} malloc thread heaps at most"
        )
    print(
        f"bag {bag.stat().st_size / 1e6:.0f} MB: {bag_saccades} Saccade records ({saccades} exploratory + {centring_saccades} "
        f"centring); learnt from it: {len(from_bag)} exploratory saccades"
    )
    for what, ok in checks.items():
        print(f"{'ok  ' if ok else 'FAIL'} {what}")
    if a.json is not None:
        a.json.write_text(json.dumps(figures, indent=2, default=float) + "\n")
        print(f"figures written to {a.json}")
    if tmp is not None:
        tmp.cleanup()
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
