"""The motion vectors a saccade does not explain are left out (saccade_model.consensus), on rendered saccades with real SIFT.

Scored against the simulator's ground truth: a vector is true when its left pixel before, back-projected
onto what the camera saw then (movers included) and projected at the state after, lands within 3 px of
the observed after-pixel in both images. A person walking through the view, a door, a carried box, a
cable and a bracket fixed to the head: what moved is left out, the static scene is kept.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
from world_saccades import MATCH, Truth, explored

from saccade_learner.explorer import ExplorationStep
from saccade_model.consensus import ConsensusOptions, saccade_consensus
from saccade_model.matching import match_saccade


def _saccades(world: str, n: int, seed: int) -> list[tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_], float]]:
    """``(points, true, gaze shift)`` of every match (before any consensus) of ``n`` exploratory saccades."""
    out = []

    def keep(step: ExplorationStep, truth: Truth) -> None:
        motion = match_saccade(step.before, step.after, options=MATCH)
        shift = float(np.hypot(*(motion.state_after.as_array() - motion.state_before.as_array())))
        out.append((motion.points, truth(motion, step.before.stamp), shift))

    explored(world, n, seed, keep)
    return out


@pytest.mark.parametrize(("world", "seed"), [("clean", 3), ("movers,head_fixed", 5)])
def test_what_moved_is_left_out_and_the_static_scene_kept(world: str, seed: int) -> None:
    kept_true = lost_true = caught = missed = 0
    for points, true, shift in _saccades(world, 12, seed):
        explained = saccade_consensus(points, 640, shift).inliers
        kept_true += int(np.sum(explained & true))
        lost_true += int(np.sum(~explained & true))
        caught += int(np.sum(~explained & ~true))
        missed += int(np.sum(explained & ~true))
    assert kept_true > 1500 and lost_true <= 0.01 * (kept_true + lost_true), (kept_true, lost_true)
    if world != "clean":
        assert caught >= 50 and caught >= 0.9 * (caught + missed), (caught, missed)


def test_what_cannot_be_judged_is_kept_and_bad_input_is_named() -> None:
    few = np.tile([10.0, 5.0, 2.0, 5.0, 30.0, 5.0, 22.0, 5.0], (4, 1))
    result = saccade_consensus(few, 640, 3.0)
    assert result.inliers.all() and "too few to judge" in result.message
    with pytest.raises(ValueError, match=r"points must have shape \(n, 8\)"):
        saccade_consensus(np.zeros((5, 6)), 640, 1.0)
    with pytest.raises(ValueError, match="shift_deg must be in"):
        saccade_consensus(few, 640, -1.0)
    with pytest.raises(ValueError, match="outlier_factor must be in"):
        ConsensusOptions(outlier_factor=0.5)
