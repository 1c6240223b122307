"""Benchmarks of the bag tools (issue 6): recording throughput, bag size per saccade, learning from a bag.

Prints, measured in this run:

* ``BagWriter`` alone: MB/s and messages/s writing 640x480 mono8 images (seeded noise: the worst
  case for compression) with zstd, lz4 and no compression (median of ``--repeats``);
* ``record`` over real DDS (own domain, loopback): a talker publishes 640x480 mono8 stereo pairs plus
  joint states at 15 and 30 Hz for ``--record-seconds``; received vs published messages, MB/s and
  messages/s written, the recorder's CPU use;
* bag size per saccade of ``bags/make_sample_bag.py`` bags (PNG, raw + zstd, raw with the frames seen
  during moves) and of a continuous 30 Hz recording (estimated from the seconds per saccade);
* learning from a generated ``--learn-saccades`` bag (default 300; generated without SIFT, then
  ``learn_from_bag``): seconds in all and per saccade, against the bag's simulated duration.

Usage: ``python bench/bench_bag.py [--repeats N] [--record-seconds S] [--learn-saccades N] [--skip-record] [--skip-learn]``
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from saccade_bag.reader import BagReader
from saccade_bag.schemas import message_definition
from saccade_bag.writer import BagWriter
from saccade_learner.bag_learning import learn_from_bag

ROOT = Path(__file__).resolve().parents[1]
IMAGE = "sensor_msgs/msg/Image"


def _generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_sample_bag", ROOT / "bags" / "make_sample_bag.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def bench_writer(repeats: int, n: int = 300) -> None:
    encode = serialize_dynamic(IMAGE, message_definition(IMAGE))[IMAGE]
    frames = [
        encode(
            {
                "header": {"stamp": {"sec": i, "nanosec": 0}, "frame_id": "left"},
                "height": 480,
                "width": 640,
                "encoding": "mono8",
                "is_bigendian": 0,
                "step": 640,
                "data": np.random.default_rng(i).integers(0, 256, 640 * 480, dtype=np.uint8).tobytes(),
            }
        )
        for i in range(30)
    ]
    mb = n * len(frames[0]) / 1e6
    print(f"BagWriter, {n} images of 640x480 mono8 ({len(frames[0]) / 1e3:.0f} kB each, noise):")
    for compression in ("zstd", "lz4", "none"):
        times = []
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(repeats):
                start = time.perf_counter()
                with BagWriter(Path(tmp) / f"{r}.mcap", compression=compression) as writer:
                    writer.add_topic("/cam", IMAGE)
                    for i in range(n):
                        writer.write("/cam", frames[i % len(frames)], 10**9 + i * 33_000_000)
                times.append(time.perf_counter() - start)
        t = statistics.median(times)
        print(f"  {compression:5s}: {mb / t:7.1f} MB/s, {n / t:7.0f} messages/s (median of {repeats})")


def _cpu_seconds(group: int) -> float:
    """User + system CPU seconds of the live processes of process group ``group`` (the ROS wheels re-run Python in a child)."""
    total = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group:
            total += int(fields[11]) + int(fields[12])
    return total / os.sysconf("SC_CLK_TCK")


def bench_record(seconds: float, rates: list[float]) -> None:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    print(f"record over DDS: stereo pairs of 640x480 mono8 + joint states, {seconds:g} s per rate:")
    for rate in rates:
        env["ROS_DOMAIN_ID"] = str(random.Random(os.getpid() + int(rate)).randint(10, 100))
        count = int(seconds * rate)
        with tempfile.TemporaryDirectory() as tmp:
            bag = Path(tmp) / "rec.mcap"
            recorder = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "saccade_bag.record_node",
                    "-o",
                    str(bag),
                    "--discovery-period",
                    "0.2",
                    "/stereo/left/image_raw",
                    "/stereo/right/image_raw",
                    "/joint_states",
                ],
                env=env,
                start_new_session=True,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
            talker = subprocess.run(
                [
                    sys.executable,
                    str(ROOT / "tests" / "bag" / "talker.py"),
                    "--images",
                    "/stereo/left/image_raw",
                    "/stereo/right/image_raw",
                    "--saccades",
                    "",
                    "--count",
                    str(count),
                    "--rate",
                    str(rate),
                ],
                env=env,
                capture_output=True,
                text=True,
                timeout=seconds * 3 + 60,
            )
            cpu = _cpu_seconds(recorder.pid)
            os.killpg(recorder.pid, signal.SIGINT)
            recorder.communicate(timeout=60)
            assert talker.returncode == 0, talker.stdout + talker.stderr
            reader = BagReader(bag)
            received = reader.message_count
            span = reader.duration_s
            payload = sum(len(m.data) for m in reader.messages())
            print(
                f"  {rate:4.0f} Hz: {received}/{3 * count} messages recorded, {payload / 1e6 / span:6.1f} MB/s, "
                f"{received / span:6.1f} messages/s, file {bag.stat().st_size / 1e6:.1f} MB, recorder CPU {cpu:.1f} s "
                f"in {span:.1f} s of recording (start-up included)"
            )


def bench_sizes() -> None:
    gen = _generator()
    print("bag size per saccade (bags/make_sample_bag.py, 6 saccades, scene 'lab'):")
    with tempfile.TemporaryDirectory() as tmp:
        rows: list[tuple[str, str, bool]] = [
            ("PNG CompressedImage", "png", False),
            ("raw mono8, zstd chunks", "raw", False),
            ("raw + frames during moves", "raw", True),
        ]
        for label, image_format, motion_frames in rows:
            info = gen.generate(Path(tmp) / f"{len(label)}.mcap", 6, match=False, image_format=image_format, motion_frames=motion_frames)
            per = info["bytes"] / 6 / 1e6
            print(f"  {label:28s}: {per:6.2f} MB/saccade ({info['bag_seconds'] / 6:.2f} s of bag per saccade)")
        raw = gen.generate(Path(tmp) / "r.mcap", 6, match=False, image_format="raw")
        per_pair = raw["bytes"] / 7
        seconds = raw["bag_seconds"] / 6
        print(
            f"  continuous 30 Hz stereo recording: ~{30 * seconds * per_pair / 1e6:.0f} MB/saccade "
            f"(estimate: {seconds:.2f} s per saccade x 30 pairs/s x {per_pair / 1e6:.2f} MB per pair)"
        )


def bench_learn(n_saccades: int, workers: list[int]) -> None:
    gen = _generator()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "big.mcap"
        info = gen.generate(bag, n_saccades, match=False, image_format="raw")
        print(
            f"learn_from_bag, {n_saccades}-saccade bag (raw mono8 + zstd, {info['bytes'] / 1e6:.0f} MB, "
            f"{info['bag_seconds']:.0f} s of simulated exploration; generated in {info['seconds']:.0f} s):"
        )
        for k, n in enumerate(workers):
            result = learn_from_bag(bag, Path(tmp) / f"big{k}.samples", segmentation="joint_states", workers=n)
            print(
                f"  {n} worker thread(s): {result.seconds:.1f} s in all, {result.seconds / max(1, result.n_saccades):.2f} s per saccade "
                f"({result.n_saccades} saccades, {result.n_samples} samples); the bag spans {result.bag_seconds:.0f} s: moves, "
                f"settling and a simulated 0.3 s of thinking per saccade"
            )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--record-seconds", type=float, default=8.0)
    p.add_argument("--rates", type=float, nargs="+", default=[15.0, 30.0])
    p.add_argument("--learn-saccades", type=int, default=300)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker threads of learn_from_bag to time [1 2]")
    p.add_argument("--skip-record", action="store_true")
    p.add_argument("--skip-learn", action="store_true")
    a = p.parse_args()
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    bench_writer(a.repeats)
    if not a.skip_record:
        bench_record(a.record_seconds, a.rates)
    bench_sizes()
    if not a.skip_learn:
        bench_learn(a.learn_saccades, a.workers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
