"""Ground truth in a world that is not clean, for scoring the experiments (evaluation only: never given to a learner).

* :class:`ExposureLog` wraps a simulated head and keeps, for every pair it captures, when each of its
  rows was exposed and the ground truth of the scene then (the scene changes with ``change_scene``).
* :func:`static_truth` says which motion vectors of one saccade move as the static world makes them
  move: the left pixel before, back-projected onto what the camera saw at its row's time (movers and
  head-fixed parts included), projected at the state after, lies within ``tolerance_px`` of the
  observed after-pixel in both images. A vector on a mover that rested through the saccade is such a
  vector (its motion is the head's); one on a mover that moved, on a part fixed to the head or a false
  match is not. These are "the motion vectors the ground truth calls true" that Table 1 scores.
* :class:`TrackedPoint` is what a centring request's target is: a material point of the static scene,
  or of a mover (then it moves with it), found at any later time.

Units: centred pixels, degrees, seconds on the head's clock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_core.head import HeadLimits, HeadState, StereoPair
from saccade_core.saccade_record import SaccadeRecord
from saccade_sim.ground_truth import GroundTruth, Seen
from saccade_sim.head import SimulatedHead
from saccade_sim.transforms import Pose

__all__ = ["ExposureLog", "TrackedPoint", "static_truth"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class _Shot:
    times: tuple[float, float, float, float]  # (left start, left row period, right start, right row period) [s]; see row_time
    truth: GroundTruth


class ExposureLog:
    """A :class:`~saccade_core.head.Head` over a simulated head that remembers how each captured pair was exposed."""

    def __init__(self, head: SimulatedHead) -> None:
        self.head = head
        self._shots: dict[float, _Shot] = {}

    @property
    def limits(self) -> HeadLimits:
        return self.head.limits

    @property
    def image_size(self) -> tuple[int, int]:
        return self.head.image_size

    def state(self) -> HeadState:
        return self.head.state()

    def move_to(self, pan: float, tilt: float) -> HeadState:
        return self.head.move_to(pan, tilt)

    def capture(self) -> StereoPair:
        pair = self.head.capture()
        height = float(self.head.image_size[1])
        if self.head.world.is_clean:
            times = (pair.stamp, 0.0, pair.stamp, 0.0)
        else:
            cams = self.head.exposure_of(pair).cameras
            times = tuple(v for c in cams for v in (c.start_s + 0.5 * c.exposure_s, c.readout_s / height))  # type: ignore[assignment]
        self._shots[pair.stamp] = _Shot(times, self.head.ground_truth)  # type: ignore[arg-type]
        return pair

    def change_scene(self) -> object:
        return self.head.change_scene()

    def row_times(self, stamp: float, camera: int, centred_y: npt.ArrayLike) -> FloatArray | None:
        """When the rows of the centred pixels' ``y`` were exposed in camera ``camera`` of the pair of ``stamp`` (None:
        a clean world, where time does not matter)."""
        if self.head.world.is_clean:
            return None
        start, period = self._shots[stamp].times[2 * camera : 2 * camera + 2]
        rows = np.asarray(centred_y, dtype=np.float64) + (self.head.image_size[1] - 1) / 2.0
        return start + rows * period

    def truth_at(self, stamp: float) -> GroundTruth:
        """The ground truth of the scene as it was when the pair of ``stamp`` was taken."""
        return self._shots[stamp].truth


def static_truth(log: ExposureLog, record: SaccadeRecord, before_stamp: float, after_stamp: float, tolerance_px: float = 3.0) -> npt.NDArray[np.bool_]:
    """Which motion vectors of ``record`` (taken between the pairs of ``before_stamp`` and ``after_stamp``) move as the static
    world makes them move, in both images (module docstring)."""
    p = record.points
    truth = log.truth_at(before_stamp)
    ok = np.ones(p.shape[0], bool)
    for camera, (c0, c1) in enumerate(((0, 4), (2, 6))):
        world = truth.backproject(camera, p[:, c0 : c0 + 2], record.start, centred=True, time=log.row_times(before_stamp, camera, p[:, c0 + 1]))
        seen = truth.project(world, record.end, centred=True)[camera]
        ok &= np.all(np.isfinite(seen), axis=1) & (np.hypot(*(seen - p[:, c1 : c1 + 2]).T) <= tolerance_px)
    return ok


class TrackedPoint:
    """A centring target's material point: where the 3-D point the left pixel showed at ``time`` is at any later time.

    On the static scene it stays put; on a mover it moves with the mover (its position in the mover's
    frame is kept); on a part fixed to the head it is not a target the head can centre (``head_fixed``).
    """

    def __init__(self, truth: GroundTruth, left: FloatArray, state: HeadState, time: float | None) -> None:
        kinds = truth.classify(0, np.asarray(left, dtype=np.float64)[None, :], state, time=time, centred=True)
        self.kind = Seen(int(kinds[0]))
        self.world = truth.backproject(0, np.asarray(left, dtype=np.float64), state, centred=True, time=time)
        self._mover: tuple[object, Pose, FloatArray] | None = None
        if self.kind == Seen.MOVER and time is not None:
            name = str(truth.surface_at(0, np.asarray(left, dtype=np.float64)[None, :], state, centred=True, time=time)[0])
            mover = next(m for m in truth.movers if name.startswith(f"mover:{m.name}"))
            pose = mover.pose(time)
            self._mover = (mover, pose, pose.rotation.T @ (self.world - pose.translation))

    @property
    def head_fixed(self) -> bool:
        return self.kind == Seen.HEAD_FIXED

    @property
    def on_mover(self) -> bool:
        return self.kind == Seen.MOVER

    def at(self, time: float | None) -> FloatArray:
        """The point's world position at ``time`` [m] (the same for a static point)."""
        if self._mover is None or time is None:
            return self.world
        mover, _, local = self._mover
        pose = mover.pose(time)  # type: ignore[attr-defined]
        return pose.rotation @ local + pose.translation
