"""Re-detection after a centring saccade: descriptors near the prediction and the stereo check."""

from __future__ import annotations

import numpy as np

from saccade_controller.centring import CentringTarget, RedetectionOptions, redetect
from saccade_learner.head import HeadState
from saccade_learner.matching import Features, MatchOptions, StereoFeatures

SIZE = (640, 480)


def _features(xy: np.ndarray, descriptors: np.ndarray) -> Features:
    n = xy.shape[0]
    return Features(xy=xy.astype(np.float64), descriptors=descriptors.astype(np.float32), sizes=np.full(n, 3.0),
                    angles=np.zeros(n), image_size=SIZE)  # fmt: skip


def _scene(rng: np.random.Generator):  # type: ignore[no-untyped-def]
    """20 features seen in both images (16 px disparity); feature 0, the target, sits near the centre."""
    descriptors = rng.uniform(0, 100, (20, 128))
    left_xy = np.vstack([[321.0, 241.0], rng.uniform(40, 600, (19, 2))])
    right_xy = left_xy - [16.0, 0.0]
    noise = rng.normal(0, 1.0, descriptors.shape)
    after = StereoFeatures(_features(left_xy, descriptors), _features(right_xy, descriptors + noise), HeadState(20.0, 5.0))
    return descriptors, after


def test_both_sides_found_by_descriptor_must_be_a_stereo_match() -> None:
    rng = np.random.default_rng(1)
    descriptors, after = _scene(rng)
    target = CentringTarget(HeadState(0.0, 0.0), (150.0, 20.0), (134.0, 20.0), descriptors[0], descriptors[0])
    found = redetect(target, after, (1.0, 1.0), (-15.0, 1.0))
    assert found.found and found.indices == (0, 0) and found.message == "re-detected"
    lost = redetect(target, after, (200.0, 1.0), (-15.0, 1.0))  # the prediction is off by 198.5 px in the left image (the target sits at centred (0.5, 0.5))
    assert not lost.found and "left: nearest descriptor 198.5 px from the prediction (radius 30)" in lost.message
    # a right feature that is not the left one's stereo partner: refused
    swapped = CentringTarget(HeadState(0.0, 0.0), (150.0, 20.0), (134.0, 20.0), descriptors[0], descriptors[5])
    moved = redetect(swapped, after, (1.0, 1.0), after.right.centred[5])
    assert not moved.found and "not a stereo match" in moved.message
