"""Benchmark of the simulator: stereo-pair render time, SIFT time, feature and match counts.

Run: ``python bench/bench_sim.py [--scenes lab lab_near] [--states 8] [--saccades 4]``. Prints
medians over random states (seeded) per scene, on this machine:

* ``render_pair_ms``: one 640x480 stereo pair, both cameras drawn in parallel (the default), and
  ``render_pair_serial_ms`` one after the other; target <= 30 ms;
* ``sift_ms_per_image``: ``cv2.SIFT.create().detectAndCompute`` on one 640x480 image;
* feature counts per image, and mutual matches (L0-R0, L1-R1, L0-L1, R0-R1, consistent
  quadruples) across 20 deg saccades, with the time the matching took.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import cv2
import numpy as np
from saccade_sim.render import Renderer
from saccade_sim.rig import load_rig
from saccade_sim.scene import load_scene
from saccade_sim.sift_check import match_saccade, sift_features


def _median_ms(samples: list[float]) -> float:
    return float(np.median(samples)) * 1e3


def bench_scene(scene_name: str, states: int, saccades: int, repeats: int) -> None:
    rig = load_rig("bumblebee_ptu_d46")
    tic = time.perf_counter()
    scene = load_scene(scene_name)
    renderer = Renderer(rig, scene)
    setup_s = time.perf_counter() - tic
    serial = Renderer(rig, scene, parallel=False)
    rng = np.random.default_rng(2007)
    limits = rig.ptu.limits
    poses = [tuple(rng.uniform([limits.pan_min, limits.tilt_min], [limits.pan_max, limits.tilt_max])) for _ in range(states)]
    renderer.render_pair(*poses[0])  # warm-up
    parallel_times, serial_times = [], []
    for frame, (pan, tilt) in enumerate(poses):
        for _ in range(repeats):
            start = time.perf_counter()
            renderer.render_pair(pan, tilt, frame=frame)
            parallel_times.append(time.perf_counter() - start)
            start = time.perf_counter()
            serial.render_pair(pan, tilt, frame=frame)
            serial_times.append(time.perf_counter() - start)
    detector = cv2.SIFT.create()
    sift_times, counts = [], []
    for frame, (pan, tilt) in enumerate(poses):
        for image in renderer.render_pair(pan, tilt, frame=frame):
            start = time.perf_counter()
            found = sift_features(image, detector)
            sift_times.append(time.perf_counter() - start)
            counts.append(len(found))
    match_counts, match_times = [], []
    for index in range(saccades):
        direction = rng.uniform(0.0, 2.0 * math.pi)
        step = (20.0 * math.cos(direction), 20.0 * math.sin(direction))
        start_state = tuple(rng.uniform([limits.pan_min + 20, limits.tilt_min + 20], [limits.pan_max - 20, limits.tilt_max - 20]))
        end_state = (start_state[0] + step[0], start_state[1] + step[1])
        images = (*renderer.render_pair(*start_state, frame=2 * index), *renderer.render_pair(*end_state, frame=2 * index + 1))
        features = [sift_features(image, detector) for image in images]
        start = time.perf_counter()
        match_counts.append(len(match_saccade(*features)))
        match_times.append(time.perf_counter() - start)
    print(f"scene {scene_name}: {len(scene.rectangles)} rectangles, {renderer.tile_count} tiles, set-up {setup_s:.2f} s (textures, maps)")
    print(f"  render_pair_ms median={_median_ms(parallel_times):.1f} (parallel cameras)  "
          f"render_pair_serial_ms median={_median_ms(serial_times):.1f}  over {len(parallel_times)} renders, {states} states")  # fmt: skip
    print(f"  sift_ms_per_image median={_median_ms(sift_times):.1f}  features per image min={min(counts)} "
          f"median={int(np.median(counts))} max={max(counts)}")  # fmt: skip
    print(f"  mutual_matches_20deg min={min(match_counts)} median={int(np.median(match_counts))} max={max(match_counts)} "
          f"over {saccades} saccades; matching_ms median={_median_ms(match_times):.0f} (cv2.BFMatcher crossCheck, 4 pairs)")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", default=["lab", "lab_near"])
    parser.add_argument("--states", type=int, default=8)
    parser.add_argument("--saccades", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"bench_sim: {os.cpu_count()} CPUs, OpenCV {cv2.__version__} with {cv2.getNumThreads()} threads")
    for scene_name in args.scenes:
        bench_scene(scene_name, args.states, args.saccades, args.repeats)


if __name__ == "__main__":
    main()
