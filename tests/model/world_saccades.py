"""Exploratory saccades on the simulated head in a world, with the ground truth of which motion vectors are true.

A vector is true when both its images move as the static world makes them move, to 3 px: the left and
right pixels before, back-projected onto what each camera saw at its row's exposure time (movers and
head-fixed parts included), projected at the state after (the rule of ``experiments/world_truth.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import ExplorationStep, explore
from saccade_model.matching import MatchOptions, MotionVectors
from saccade_sim.head import SimulatedHead

__all__ = ["MATCH", "Truth", "explored"]

MATCH = MatchOptions(ratio=0.6)
Truth = Callable[[MotionVectors, float], npt.NDArray[np.bool_]]


def explored(world: str, n: int, seed: int, keep: Callable[[ExplorationStep, Truth], None]) -> None:
    """Explore ``n`` saccades in ``world``; ``keep(step, truth)`` sees each, ``truth(motion, before_stamp)`` says which
    of a saccade's vectors are true."""
    head = SimulatedHead("bumblebee_ptu_d46", "lab", seed=seed, world=world)
    times: dict[float, tuple[float, float, float, float] | None] = {}
    capture = head.capture

    def timed_capture():  # type: ignore[no-untyped-def]
        pair = capture()
        if head.world.is_clean:
            times[pair.stamp] = None
        else:
            cams = head.exposure_of(pair).cameras
            times[pair.stamp] = tuple(v for c in cams for v in (c.start_s + 0.5 * c.exposure_s, c.readout_s / head.image_size[1]))  # type: ignore[assignment]
        return pair

    head.capture = timed_capture  # type: ignore[method-assign]
    height = head.image_size[1]

    def truth(motion: MotionVectors, before_stamp: float) -> npt.NDArray[np.bool_]:
        p = motion.points
        true = np.ones(len(p), bool)
        shot = times[before_stamp]
        for camera, (c0, c1) in enumerate(((0, 4), (2, 6))):
            when = None if shot is None else shot[2 * camera] + (p[:, c0 + 1] + (height - 1) / 2) * shot[2 * camera + 1]
            world_points = head.ground_truth.backproject(camera, p[:, c0 : c0 + 2], motion.state_before, centred=True, time=when)
            seen = head.ground_truth.project(world_points, motion.state_after, centred=True)[camera]
            true &= np.all(np.isfinite(seen), axis=1) & (np.hypot(*(seen - p[:, c1 : c1 + 2]).T) <= 3.0)
        return true

    explore(head, n, ExplorationPlanner(head.limits, random_state=seed), match_options=MATCH, on_saccade=lambda s: keep(s, truth), pipeline=False)
