"""Benchmark of the simulator: stereo-pair render time, SIFT time, feature and match counts.

Run: ``python bench/bench_sim.py [--scenes lab lab_near] [--states 8] [--saccades 4] [--world messy]``.
Prints medians over random states (seeded) per scene, on this machine:

* ``render_pair_ms``: one 640x480 stereo pair, both cameras drawn in parallel (the default), and
  ``render_pair_serial_ms`` one after the other; target <= 30 ms; repeated renders of a state reuse
  the resting head's kept image; ``fresh_pair`` draws every pair anew (wall and CPU milliseconds,
  the CPU of all threads);
* with ``--world NAME`` (any name :func:`saccade_sim.world.load_world` takes): a pair of that world
  per call (wall and CPU ms) with the head at rest (movers move on: 0.2 s between frames) and while
  it pans at 60 deg/s (every frame then drawn at several instants), beside the clean fresh pair;
* ``sift_ms_per_image``: ``saccade_model.matching.FeatureExtractor`` (OpenCV SIFT) on one
  640x480 image;
* feature counts per image, and mutual matches (L0-R0, L1-R1, L0-L1, R0-R1, consistent
  quadruples; ``saccade_model.matching.match_saccade``) across 20 deg saccades, with the time
  the matching took and the outlier rate of the motion vectors against the ground truth (left
  after pixel > 10 px from where the truth puts the point seen before), for ``MatchOptions()``
  (the paper's threshold-free mutual checks) and ``MatchOptions(ratio=0.8)`` (Lowe's ratio test
  in addition).
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Callable

import cv2
import numpy as np

from saccade_bringup.offline_demo import MATCH_OPTIONS, OUTLIER_PX, outlier_rate
from saccade_core.head import HeadState, StereoPair
from saccade_model.matching import FeatureExtractor, match_saccade
from saccade_sim.exposure import WorldRenderer
from saccade_sim.ground_truth import GroundTruth
from saccade_sim.render import Renderer
from saccade_sim.rig import load_rig
from saccade_sim.scene import load_scene
from saccade_sim.world import load_world


def _median_ms(samples: list[float]) -> float:
    return float(np.median(samples)) * 1e3


def _timed(call: Callable[[], object]) -> tuple[float, float]:
    """``(wall s, CPU s)`` of one call (the CPU of every thread of the process)."""
    wall, cpu = time.perf_counter(), time.process_time()
    call()
    return time.perf_counter() - wall, time.process_time() - cpu


def _medians(samples: list[tuple[float, float]]) -> str:
    wall, cpu = zip(*samples, strict=True)
    return f"wall median={_median_ms(list(wall)):.1f} ms, CPU median={_median_ms(list(cpu)):.1f} ms"


def bench_fresh(renderer: Renderer, poses: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Clean pairs drawn anew at every pose (the resting head's kept image forgotten first)."""
    samples = []
    for frame, (pan, tilt) in enumerate(poses):
        renderer._still.clear()  # noqa: SLF001
        samples.append(_timed(lambda p=pan, t=tilt, f=frame: renderer.render_pair(p, t, frame=f)))
    return samples


def _panning(pan: float, tilt: float, start_s: float) -> Callable[[float], tuple[float, float]]:
    """A pan at 60 deg/s through ``(pan, tilt)`` at ``start_s`` (held at the limits)."""
    return lambda time_s: (min(max(pan + 60.0 * (time_s - start_s), -90.0), 90.0), tilt)


def bench_world(renderer: Renderer, world_name: str, poses: list[tuple[float, float]], repeats: int) -> None:
    """Pairs of the world ``world_name`` at rest and while panning, beside clean fresh ones."""
    world = load_world(world_name, renderer.rig, renderer.scene)
    exposer = WorldRenderer(renderer, world, seed=0)
    exposer.render_pair(lambda _t: poses[0], 0.0, 0)  # warm-up: the movers' textures, the parts' layers
    resting, panning = [], []
    frame = 0
    for pan, tilt in poses:
        for _ in range(repeats):
            frame += 1
            resting.append(_timed(lambda p=pan, t=tilt, f=frame: exposer.render_pair(lambda _t: (p, t), 0.2 * f, f)))
            frame += 1
            pans = _panning(pan, tilt, 0.2 * frame)
            panning.append(_timed(lambda f=frame, trajectory=pans: exposer.render_pair(trajectory, 0.2 * f, f)))
    clean = bench_fresh(renderer, poses)
    print(
        f"  world {world.name!r} ({', '.join(world.active) or 'nothing'}): pair at rest {_medians(resting)}; "
        f"while panning 60 deg/s {_medians(panning)}; clean fresh pair {_medians(clean)}; over {len(resting)} pairs each"
    )


def bench_scene(scene_name: str, states: int, saccades: int, repeats: int, world: str | None = None) -> None:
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
    fresh = bench_fresh(renderer, poses)
    extractor = FeatureExtractor()
    sift_times, counts = [], []
    for frame, (pan, tilt) in enumerate(poses):
        for image in renderer.render_pair(pan, tilt, frame=frame):
            start = time.perf_counter()
            found = extractor(image)
            sift_times.append(time.perf_counter() - start)
            counts.append(len(found))
    truth = GroundTruth(rig, scene)
    match_counts: dict[str, list[int]] = {label: [] for label, _ in MATCH_OPTIONS}
    match_times: dict[str, list[float]] = {label: [] for label, _ in MATCH_OPTIONS}
    outliers: dict[str, list[float]] = {label: [] for label, _ in MATCH_OPTIONS}
    for index in range(saccades):
        direction = rng.uniform(0.0, 2.0 * math.pi)
        step = (20.0 * math.cos(direction), 20.0 * math.sin(direction))
        start_state = tuple(rng.uniform([limits.pan_min + 20, limits.tilt_min + 20], [limits.pan_max - 20, limits.tilt_max - 20]))
        end_state = (start_state[0] + step[0], start_state[1] + step[1])
        left, right = renderer.render_pair(*start_state, frame=2 * index)
        before = extractor.stereo(StereoPair(left, right, stamp=0.0, state=HeadState(*start_state)))
        left, right = renderer.render_pair(*end_state, frame=2 * index + 1)
        after = extractor.stereo(StereoPair(left, right, stamp=1.0, state=HeadState(*end_state)))
        for label, options in MATCH_OPTIONS:
            start = time.perf_counter()
            vectors = match_saccade(before, after, options=options)  # stereo matches computed afresh per options
            match_times[label].append(time.perf_counter() - start)
            match_counts[label].append(len(vectors))
            outliers[label].append(outlier_rate(truth, vectors))
    print(f"scene {scene_name}: {len(scene.rectangles)} rectangles, {renderer.tile_count} tiles, set-up {setup_s:.2f} s (textures, maps)")
    print(
        f"  render_pair_ms median={_median_ms(parallel_times):.1f} (parallel cameras)  "
        f"render_pair_serial_ms median={_median_ms(serial_times):.1f}  over {len(parallel_times)} renders, {states} states"
    )
    print(f"  fresh_pair (every pair drawn anew, parallel cameras) {_medians(fresh)} over {len(fresh)} states")
    if world is not None:
        bench_world(renderer, world, poses, repeats)
    print(f"  sift_ms_per_image median={_median_ms(sift_times):.1f}  features per image min={min(counts)} median={int(np.median(counts))} max={max(counts)}")
    for label, _ in MATCH_OPTIONS:
        matched, rates = match_counts[label], outliers[label]
        print(
            f"  [{label}] mutual_matches_20deg min={min(matched)} median={int(np.median(matched))} max={max(matched)} "
            f"over {saccades} saccades; matching_ms median={_median_ms(match_times[label]):.0f} (4 mutual pairings); "
            f"outlier_rate (> {OUTLIER_PX:g} px) median={np.nanmedian(rates):.2%} max={np.nanmax(rates):.2%}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", default=["lab", "lab_near"])
    parser.add_argument("--states", type=int, default=8)
    parser.add_argument("--saccades", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--world", default=None, help="also time the pairs of this world (e.g. messy, a phenomenon, a YAML path)")
    args = parser.parse_args()
    print(f"bench_sim: {os.cpu_count()} CPUs, OpenCV {cv2.__version__} with {cv2.getNumThreads()} threads")
    for scene_name in args.scenes:
        bench_scene(scene_name, args.states, args.saccades, args.repeats, args.world)


if __name__ == "__main__":
    main()
