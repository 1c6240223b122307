#!/usr/bin/env python3
"""Generate an exploration bag of the simulated head, offline (no ROS transport), as the live graph records it.

    python bags/make_sample_bag.py bags/sim_explore_small.mcap --saccades 6 --seed 7 --image-format png

The exploration is the project's own loop (:func:`saccade_learner.explorer.explore` with an
:class:`~saccade_learner.exploration.ExplorationPlanner`) driving :class:`saccade_sim.head.SimulatedHead`
through a recording head that writes, on a simulated timeline starting at ``T0``:

* ``/joint_states`` (``sensor_msgs/JointState``, joints ``ptu_pan``/``ptu_tilt``, radians) at
  ``--joint-rate`` Hz, following the PTU's trapezoidal profile during moves (positions in whole steps);
* ``/ptu/cmd`` (``JointState``) when each move is commanded, ``--think`` seconds after a capture;
* the stereo pair captured ``--dwell`` seconds after each move ended, on ``/stereo/{left,right}/image_raw``
  (``sensor_msgs/Image`` mono8) or, with ``--image-format png``, ``.../image_raw/compressed``
  (``sensor_msgs/CompressedImage``, lossless PNG), plus ``camera_info`` with the same stamp;
  ``--motion-frames`` adds the frames the cameras see *during* each move (at the frame rate);
* ``/saccades`` (``saccade_interfaces/Saccade``) after each saccade: stamps of its two pairs,
  states, target and the matched motion vectors (image coordinates).

The messages are serialised with ``mcap-ros2-support``'s encoders from the installed ``.msg``
schemas and written with :class:`saccade_bag.writer.BagWriter`. An MCAP metadata record
``saccade_bag.generator`` keeps the arguments. ``--samples PATH`` also writes the live run's sample
set (what the learner node would have written), to compare with learning from the bag.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from saccade_bag.schemas import message_definition
from saccade_bag.writer import BagWriter
from saccade_core.head import HeadLimits, HeadState, StereoPair
from saccade_core.pixels import to_image
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import ExplorationStep, explore
from saccade_model.matching import FeatureExtractor, Features, MatchOptions, StereoFeatures
from saccade_model.samples import SampleSetMetadata, SampleSetWriter
from saccade_sim.head import SimulatedHead
from saccade_sim.motion import TrapezoidalAxis

__all__ = ["RecordingHead", "generate", "main"]

T0 = 1_700_000_000.0  # bag time of the simulated clock's zero [s since the epoch]
JOINTS = ("ptu_pan", "ptu_tilt")
TYPES = {
    "image": "sensor_msgs/msg/Image",
    "compressed": "sensor_msgs/msg/CompressedImage",
    "info": "sensor_msgs/msg/CameraInfo",
    "joints": "sensor_msgs/msg/JointState",
    "saccade": "saccade_interfaces/msg/Saccade",
}


def _stamp(t: float) -> dict[str, int]:
    ns = round(t * 1e9)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


class RecordingHead:
    """A :class:`~saccade_core.head.Head` that drives a :class:`SimulatedHead` and records what a ROS graph would see."""

    def __init__(self, head: SimulatedHead, writer: BagWriter, *, image_format: str = "raw", joint_rate: float = 50.0,
                 think: float = 0.3, dwell: float = 0.15, motion_frames: bool = False) -> None:  # fmt: skip
        self.head, self.writer = head, writer
        self.image_format, self.motion_frames = image_format, motion_frames
        self.joint_period, self.think, self.dwell = 1.0 / joint_rate, think, dwell
        self.frame_period = 1.0 / head.rig.imaging.frame_rate_hz
        self.t = T0 + 0.5  # the head rests 0.5 s (joint states) before the first capture
        self._next_joint = T0
        self._profile: tuple[float, TrapezoidalAxis, TrapezoidalAxis] | None = None
        self._motion_frame = 1_000_000  # noise seeds of frames during moves, apart from the captures'
        self.last_command_time = self.t
        self._encoders = {k: serialize_dynamic(t, message_definition(t))[t] for k, t in TYPES.items()}
        image_topic = "/stereo/{}/image_raw" + ("/compressed" if image_format == "png" else "")
        self.image_topics = [image_topic.format(side) for side in ("left", "right")]
        for topic in self.image_topics:
            writer.add_topic(topic, TYPES["compressed" if image_format == "png" else "image"])
        for side in ("left", "right"):
            writer.add_topic(f"/stereo/{side}/camera_info", TYPES["info"])
        for topic, kind in (("/joint_states", "joints"), ("/ptu/cmd", "joints"), ("/saccades", "saccade")):
            writer.add_topic(topic, TYPES[kind])

    # -- Head protocol -----------------------------------------------------------------------
    @property
    def limits(self) -> HeadLimits:
        return self.head.limits

    @property
    def image_size(self) -> tuple[int, int]:
        return self.head.image_size

    def state(self) -> HeadState:
        return self.head.state()

    def capture(self) -> StereoPair:
        self.joints_until(self.t)
        pair = self.head.capture()
        self._write_pair(self.t, pair.left, pair.right)
        return StereoPair(left=pair.left, right=pair.right, stamp=self.t, state=pair.state)

    def move_to(self, pan: float, tilt: float) -> HeadState:
        start = self.head.state()
        t_cmd = self.t + self.think
        self.joints_until(t_cmd)
        self.last_command_time = t_cmd
        self._write("/ptu/cmd", "joints", t_cmd, {"header": {"stamp": _stamp(t_cmd), "frame_id": ""}, "name": list(JOINTS),
                    "position": [math.radians(pan), math.radians(tilt)], "velocity": [], "effort": []})  # fmt: skip
        reached = self.head.move_to(pan, tilt)
        ptu = self.head.rig.ptu
        axes = [TrapezoidalAxis(speed=ptu.max_speed_deg_s, accel=ptu.acceleration_deg_s2, base_speed=ptu.base_speed_deg_s,
                                position=p, now=t_cmd) for p in (start.pan, start.tilt)]  # fmt: skip
        end = t_cmd + max(axes[0].command(reached.pan, t_cmd), axes[1].command(reached.tilt, t_cmd))
        self._profile = (end, axes[0], axes[1])
        if self.motion_frames:
            t = t_cmd + self.frame_period
            while t < end:
                pan_t, tilt_t = ptu.quantise(axes[0].position(t), axes[1].position(t))
                left, right = self.head.renderer.render_pair(pan_t, tilt_t, seed=self.head.seed, frame=self._motion_frame)
                self._motion_frame += 1
                self.joints_until(t)
                self._write_pair(t, left, right)
                t += self.frame_period
        self.t = end + ptu.settle_time_s + self.dwell
        return reached

    # -- recording ---------------------------------------------------------------------------
    def _position(self, t: float) -> tuple[float, float]:
        if self._profile is not None and t < self._profile[0]:
            _, pan_axis, tilt_axis = self._profile
            return self.head.rig.ptu.quantise(pan_axis.position(t), tilt_axis.position(t))
        s = self.head.state()
        return s.pan, s.tilt

    def joints_until(self, t: float) -> None:
        """Joint states at every tick up to ``t`` [s]."""
        while self._next_joint <= t + 1e-9:
            pan, tilt = self._position(self._next_joint)
            self._write("/joint_states", "joints", self._next_joint, {"header": {"stamp": _stamp(self._next_joint), "frame_id": ""},
                        "name": list(JOINTS), "position": [math.radians(pan), math.radians(tilt)], "velocity": [], "effort": []})  # fmt: skip
            self._next_joint += self.joint_period

    def _write(self, topic: str, kind: str, t: float, msg: dict[str, Any]) -> None:
        self.writer.write(topic, self._encoders[kind](msg), round(t * 1e9))

    def _write_pair(self, t: float, left: np.ndarray, right: np.ndarray) -> None:
        for side, image, topic, camera in zip(("left", "right"), (left, right), self.image_topics, self.head.rig.cameras, strict=True):
            header = {"stamp": _stamp(t), "frame_id": f"{side}_camera_optical"}
            if self.image_format == "png":
                ok, png = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 9])
                assert ok
                self._write(topic, "compressed", t, {"header": header, "format": "mono8; png compressed", "data": png.tobytes()})
            else:
                h, w = image.shape
                self._write(topic, "image", t, {"header": header, "height": h, "width": w, "encoding": "mono8",
                                                "is_bigendian": 0, "step": w, "data": image.tobytes()})  # fmt: skip
            k = camera.intrinsics
            self._write(f"/stereo/{side}/camera_info", "info", t, {
                "header": header, "height": k.height, "width": k.width, "distortion_model": "plumb_bob",
                "d": list(k.distortion), "k": [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
                "r": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], "p": [k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
                "binning_x": 0, "binning_y": 0, "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
            })  # fmt: skip

    def write_saccade(self, step: ExplorationStep) -> None:
        """The ``saccades`` record of one exploratory saccade, published once it was matched."""
        m = step.motion
        size = m.image_size
        points = [to_image(p, size) for p in (m.left_before, m.right_before, m.left_after, m.right_after)]
        vectors = [dict(zip(("left_before_x", "left_before_y", "right_before_x", "right_before_y", "left_after_x",
                             "left_after_y", "right_after_x", "right_after_y"), (float(v) for p in points for v in p[i]), strict=True))
                   for i in range(len(m))]  # fmt: skip
        t = step.after.stamp + 0.25  # matching takes a while
        self._write("/saccades", "saccade", t, {
            "header": {"stamp": _stamp(self.last_command_time), "frame_id": "ptu_base"}, "kind": 0,
            "start_stamp": _stamp(step.before.stamp), "end_stamp": _stamp(step.after.stamp),
            "start_pan": math.radians(m.state_before.pan), "start_tilt": math.radians(m.state_before.tilt),
            "target_pan": math.radians(step.target.pan), "target_tilt": math.radians(step.target.tilt),
            "reached_pan": math.radians(m.state_after.pan), "reached_tilt": math.radians(m.state_after.tilt),
            "motion_vectors": vectors, "predicted_error": math.nan, "achieved_error": math.nan, "success": True,
            "message": f"exploratory saccade {step.index}: {len(m)} motion vectors",
        })  # fmt: skip


class _NoFeatures(FeatureExtractor):
    """Skips SIFT (for fast generation of large bags whose Saccade records then carry no motion vectors)."""

    def __call__(self, image: Any, name: str = "image") -> Features:
        h, w = np.asarray(image).shape[:2]
        return Features(np.empty((0, 2)), np.empty((0, 128), np.float32), np.empty(0), np.empty(0), (w, h))

    def stereo(self, pair: StereoPair) -> StereoFeatures:
        return StereoFeatures(self(pair.left), self(pair.right), pair.state, pair.stamp)


def generate(path: str | Path, n_saccades: int, *, seed: int = 7, rig: str = "bumblebee_ptu_d46", scene: str = "lab",
             image_format: str = "raw", motion_frames: bool = False, ratio: float | None = 0.6, match: bool = True,
             samples_path: str | Path | None = None, joint_rate: float = 50.0,
             progress: Callable[[str], None] | None = None) -> dict[str, Any]:  # fmt: skip
    """Write the bag (and the live sample set); returns a summary dict."""
    started = time.monotonic()
    args = {"generator": "bags/make_sample_bag.py", "seed": seed, "rig": rig, "scene": scene, "saccades": n_saccades,
            "image_format": image_format, "motion_frames": motion_frames, "ratio": ratio, "match": match}  # fmt: skip
    writer = BagWriter(path, metadata={"saccade_bag.generator": {k: str(v) for k, v in args.items()}})
    sim = SimulatedHead(rig, scene, seed=seed)
    head = RecordingHead(sim, writer, image_format=image_format, joint_rate=joint_rate, motion_frames=motion_frames)
    planner = ExplorationPlanner(sim.limits, random_state=seed)
    samples = None
    if samples_path is not None:
        samples = SampleSetWriter(samples_path, SampleSetMetadata(rig=rig, scene=scene, seed=seed, image_size=sim.image_size, extra={"live": True}))

    def on_saccade(step: ExplorationStep) -> None:
        head.write_saccade(step)
        if progress is not None:
            progress(f"saccade {step.index}: {len(step.motion)} motion vectors")

    try:
        result = explore(head, n_saccades, planner, writer=samples, match_options=MatchOptions(ratio=ratio),
                         extractor=None if match else _NoFeatures(), on_saccade=on_saccade)  # fmt: skip
        head.joints_until(head.t + 0.3)
    finally:
        if samples is not None:
            samples.close()
        summary = writer.close()
    return {"path": str(path), "saccades": result.n_saccades, "samples": result.n_samples, "bytes": summary.bytes_written,
            "messages": summary.message_count, "bag_seconds": summary.duration_s, "seconds": time.monotonic() - started}  # fmt: skip


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("output", help="the .mcap file to write (must not exist)")
    p.add_argument("--saccades", type=int, default=6)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--rig", default="bumblebee_ptu_d46")
    p.add_argument("--scene", default="lab")
    p.add_argument("--image-format", choices=["raw", "png"], default="raw")
    p.add_argument("--motion-frames", action="store_true", help="also record the frames seen during each move")
    p.add_argument("--ratio", type=float, default=0.6, help="Lowe's ratio of the live matching [0.6]; 0: none")
    p.add_argument("--no-match", action="store_true", help="skip SIFT (fast; Saccade records without motion vectors)")
    p.add_argument("--samples", help="also write the live run's sample set here")
    p.add_argument("--joint-rate", type=float, default=50.0)
    a = p.parse_args()
    info = generate(a.output, a.saccades, seed=a.seed, rig=a.rig, scene=a.scene, image_format=a.image_format,
                    motion_frames=a.motion_frames, ratio=a.ratio or None, match=not a.no_match, samples_path=a.samples,
                    joint_rate=a.joint_rate, progress=print)  # fmt: skip
    print(f"{info['path']}: {info['saccades']} saccades, {info['samples']} samples, {info['messages']} messages, "
          f"{info['bytes'] / 1e6:.2f} MB, {info['bag_seconds']:.1f} s of bag, generated in {info['seconds']:.1f} s")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
