"""Guided matching (saccade_model.guided): more true motion vectors where the geometry says, no more false ones.

On rendered saccades with real SIFT, scored against the simulator's ground truth (``world_saccades``):
in a messy world the whole-image uniqueness test loses most partners, which the guided look finds on
each pair's stereo curve and where the saccade's fitted map predicts; the things that moved on their own
find no partner there. The stereo curve itself is checked on exact synthetic correspondences.
"""

from __future__ import annotations

import numpy as np
import pytest
from world_saccades import MATCH, Truth, explored

from saccade_learner.collector import SaccadeCollector
from saccade_learner.explorer import ExplorationStep
from saccade_model.guided import GuidedOptions, StereoCurve, explained_vectors, guided_stereo
from saccade_model.matching import match_saccade


@pytest.mark.parametrize(("world", "seed", "gain"), [("messy", 4, 1.5), ("clean", 3, 1.1)])
def test_the_guided_look_finds_more_true_vectors_and_no_more_false_ones(world: str, seed: int, gain: float) -> None:
    counts = {"unique": [0, 0], "guided": [0, 0]}  # vectors, false ones
    kept_unique = [0, 0]  # the unique vectors the consensus explained, and how many of them the guided result holds

    def keep(step: ExplorationStep, truth: Truth) -> None:
        motion = match_saccade(step.before, step.after, options=MATCH)
        unique, _ = explained_vectors(step.before, step.after, motion, options=MATCH, guided=None)
        guided, _ = explained_vectors(step.before, step.after, motion, options=MATCH)
        for name, vectors in (("unique", unique), ("guided", guided)):
            counts[name][0] += len(vectors)
            counts[name][1] += int(np.count_nonzero(~truth(vectors, step.before.stamp)))
        rows = {tuple(q) for q in guided.indices.tolist()}
        kept_unique[0] += len(unique)
        kept_unique[1] += sum(tuple(q) in rows for q in unique.indices.tolist())

    explored(world, 6, seed, keep)
    (n_unique, false_unique), (n_guided, false_guided) = counts["unique"], counts["guided"]
    assert n_unique > 300, counts
    assert n_guided >= gain * n_unique, counts
    assert false_guided <= 0.005 * n_guided and false_guided / n_guided <= max(2 * false_unique / n_unique, 0.005), counts
    assert kept_unique[1] >= 0.95 * kept_unique[0], kept_unique


def _synthetic_pair(n: int, outliers: float, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Left and right positions (centred px) of a rig whose right camera is rotated by 2 degrees in the image and whose
    lens bends the rows; ``outliers`` of the pairs are random. Returns left, right, and which pairs are true."""
    rng = np.random.default_rng(seed)
    left = rng.uniform([-310, -230], [310, 230], (n, 2))
    disparity = rng.uniform(4.0, 60.0, n)
    angle = np.radians(2.0)
    along = np.array([np.cos(angle), np.sin(angle)])
    bend = 3.0 * (left[:, 0] / 320.0) ** 2 * (left[:, 1] / 240.0)
    right = left - disparity[:, None] * along + (bend + 1.5)[:, None] * np.array([-along[1], along[0]])
    true = rng.random(n) >= outliers
    right[~true] = rng.uniform([-320, -240], [320, 240], (int(np.count_nonzero(~true)), 2))
    return left, right, true


def test_the_stereo_curve_is_learned_from_the_matches_despite_false_ones() -> None:
    left, right, true = _synthetic_pair(600, 0.3, 1)
    curve = StereoCurve.fit(left, right, 640.0)
    assert curve is not None
    assert curve.tolerance_px <= 1.5, curve.tolerance_px
    assert abs(np.degrees(np.arctan2(curve.direction[1], curve.direction[0]))) < 3.0  # the stereo direction, near the rotation
    assert -15.0 < curve.disparity_range[0] < 4.0 and 60.0 < curve.disparity_range[1] < 80.0, curve.disparity_range
    rows, cols = curve.candidates(left, right)
    on_curve = {(int(i), int(j)) for i, j in zip(rows, cols)}
    own = [(i, i) in on_curve for i in range(len(left))]
    assert all(o for o, t in zip(own, true) if t)  # every true partner is a candidate
    assert sum(o for o, t in zip(own, true) if not t) <= 0.05 * np.count_nonzero(~true)  # almost no false one
    assert StereoCurve.fit(left[:10], right[:10], 640.0) is None  # too few to learn from


def test_the_guided_look_is_cached_per_view_and_bad_options_are_named() -> None:
    views = []
    explored("clean", 1, 2, lambda step, _truth: views.append(step.after))
    first = guided_stereo(views[0], MATCH)
    assert guided_stereo(views[0], MATCH) is first
    assert first[1] is not None and len(first[0]) > len(views[0].stereo_matches(MATCH))
    with pytest.raises(ValueError, match="ratio"):
        GuidedOptions(ratio=1.5)
    with pytest.raises(ValueError, match="degree"):
        GuidedOptions(degree=7)
    with pytest.raises(ValueError, match="consensus"):
        SaccadeCollector(consensus=None)
