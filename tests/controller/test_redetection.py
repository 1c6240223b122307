"""Re-detection after a centring saccade: descriptors, appearance and description near the prediction; the stereo check."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from saccade_controller.redetection import RedetectionOptions, redetect
from saccade_controller.targets import CentringTarget, patches_of, random_target
from saccade_core.head import HeadState
from saccade_model.matching import Features, MatchOptions, StereoFeatures

SIZE = (640, 480)


def _features(xy: np.ndarray, descriptors: np.ndarray) -> Features:
    n = xy.shape[0]
    return Features(xy=xy.astype(np.float64), descriptors=descriptors.astype(np.float32), sizes=np.full(n, 3.0), angles=np.zeros(n), image_size=SIZE)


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
    assert not lost.found and "left: nearest descriptor 198.5 px from the prediction (radius 32)" in lost.message
    # a right feature that is not the left one's stereo partner, nor where the planner expects it: refused
    swapped = CentringTarget(HeadState(0.0, 0.0), (150.0, 20.0), (134.0, 20.0), descriptors[0], descriptors[5])
    moved = redetect(swapped, after, (1.0, 1.0), after.right.centred[5] + [6.0, 0.0])
    assert not moved.found and "neither a stereo match nor where the planner expects them" in moved.message
    # ... but right where the planner expects both, the positions confirm it (SIFT's duplicate keypoints defeat the
    # stereo ratio test exactly on such well-localised features)
    assert redetect(swapped, after, (1.0, 1.0), after.right.centred[5] + [0.5, 0.0]).found


def test_a_target_sift_did_not_detect_again_is_found_by_its_appearance_or_its_description() -> None:
    """A rendered pair: the target's keypoints are removed from the new pair's features (a missed detection)."""
    from saccade_model.matching import FeatureExtractor
    from saccade_sim.head import SimulatedHead

    head = SimulatedHead(scene="lab", seed=8)
    extractor = FeatureExtractor()
    pair = head.capture()
    seen = extractor.stereo(pair)
    match = MatchOptions(ratio=0.6)
    target = random_target(seen, np.random.default_rng(2), match_options=match)
    i, j = seen.stereo_matches(match).indices[target.index]
    assert target.keypoints is not None and target.keypoints[0][0] == seen.left.sizes[i]
    assert target.patches is not None and target.patches[0].shape == (31, 31)
    keep_l = np.hypot(*(seen.left.xy - seen.left.xy[i]).T) > 2.0
    keep_r = np.hypot(*(seen.right.xy - seen.right.xy[j]).T) > 2.0

    def without(f: Features, keep: np.ndarray) -> Features:
        return Features(f.xy[keep], f.descriptors[keep], f.sizes[keep], f.angles[keep], f.image_size, f.octaves[keep])  # type: ignore[index]

    missed = StereoFeatures(without(seen.left, keep_l), without(seen.right, keep_r), seen.state, images=seen.images)
    images = (pair.left, pair.right)
    for guess_l, guess_r in (
        (target.left + [1.5, -1.0], target.right + [1.0, -1.5]),  # a prediction a px or two off
        (target.left + [14.0, -9.0], target.right + [14.0, -9.0]),
    ):  # a baseline's, some 17 px off
        found = redetect(target, missed, guess_l, guess_r, RedetectionOptions(match_options=match), images=images, extractor=extractor)
        assert found.found and "left found by its appearance" in found.message and "right found by its appearance" in found.message
        assert np.hypot(*(found.left - target.left)) < 0.5 and np.hypot(*(found.right - target.right)) < 0.5
        assert found.indices is None  # no detected keypoints behind the positions
    guess_l, guess_r = target.left + [1.5, -1.0], target.right + [1.0, -1.5]
    options = RedetectionOptions(match_options=match, match_appearance=False)
    found = redetect(target, missed, guess_l, guess_r, options, images=images, extractor=extractor)
    assert found.found and "left described at the prediction" in found.message, found.message
    assert np.hypot(*(found.left - target.left)) < 1.0 and np.hypot(*(found.right - target.right)) < 1.0  # the keypoint positions
    off = dataclasses.replace(options, describe_prediction=False)
    assert not redetect(target, missed, guess_l, guess_r, off, images=images).found
    # another feature is not the target: neither its look nor its descriptor is found near the prediction
    k = (target.index + 7) % len(seen.stereo_matches(match))
    other_l, other_r = seen.stereo_matches(match).left[k], seen.stereo_matches(match).right[k]
    other = dataclasses.replace(
        target,
        left_descriptor=seen.left.descriptors[(i + 7) % len(seen.left)],
        right_descriptor=seen.right.descriptors[(j + 7) % len(seen.right)],
        patches=patches_of(seen, other_l, other_r),
    )
    lost = redetect(other, missed, guess_l, guess_r, RedetectionOptions(match_options=match), images=images, extractor=extractor)
    assert not lost.found and "not described near the prediction either" in lost.message


def test_after_the_window_a_look_alike_no_nearer_than_the_targets_distinctiveness_counts_only_where_the_position_confirms_it() -> None:
    """The whole pair looked at after the window rule refused: the target itself was not detected again, and the
    image's nearest descriptor is a look-alike 8 px from the prediction, no more like the target than the features
    the view had not seen would be (its distance above the target's distinctiveness): the image rule alone takes it,
    the fallback refuses it; the same descriptor where the prediction is, or one nearer than the bound, is taken."""
    from saccade_controller.distinctiveness import Distinctiveness

    rng = np.random.default_rng(4)
    descriptors, after = _scene(rng)
    bound = Distinctiveness(60.0, 60.0, 60.0)
    target = CentringTarget(HeadState(0.0, 0.0), (150.0, 20.0), (134.0, 20.0), descriptors[0], descriptors[0], distinctiveness=bound)
    unlike = descriptors[0] + 170.0 / np.sqrt(128.0)  # 170 from the target's descriptor, the rest farther still
    assert np.linalg.norm(descriptors[1:] - descriptors[0], axis=1).min() > 300.0

    def moved_to(offset: tuple[float, float], descriptor: np.ndarray) -> StereoFeatures:
        left, right = after.left.xy.copy(), after.right.xy.copy()
        left[0] += offset
        right[0] += offset
        d_left, d_right = after.left.descriptors.copy(), after.right.descriptors.copy()
        d_left[0] = d_right[0] = descriptor
        return StereoFeatures(_features(left, d_left), _features(right, d_right), after.state)

    options = RedetectionOptions(match_options=MatchOptions(ratio=0.8), describe_prediction=False, match_appearance=False)
    guess_l, guess_r = after.left.centred[0], after.right.centred[0]
    far = moved_to((0.0, 8.0), unlike)
    assert redetect(target, far, guess_l, guess_r, options).found  # the image rule: nearest in the image, ratio passed
    refused = redetect(target, far, guess_l, guess_r, options, fallback=True)
    assert not refused.found and "not nearer than the bound" in refused.message and "8.0 px from the prediction (more than 2)" in refused.message
    assert redetect(target, moved_to((0.0, 1.0), unlike), guess_l, guess_r, options, fallback=True).found  # the position confirms it
    near = redetect(target, moved_to((0.0, 8.0), descriptors[0] + 1.0), guess_l, guess_r, options, fallback=True)
    assert near.found and near.distances[0] < bound.left  # nearer than the bound: a baseline's 8 px are no reason to refuse it
    with pytest.raises(ValueError, match="not both"):
        redetect(target, far, guess_l, guess_r, options, windowed=True, fallback=True)
