"""Re-detection in a window around the prediction, on rendered images with real SIFT: the window's features are the
whole image's, the window rule accepts nothing the whole-image rule refuses, and centring survives exposure changes
and JPEG while a target covered by something in front of it is lost, never confused with the thing in front."""

from __future__ import annotations

import dataclasses
import math
import pathlib
import sys

import numpy as np
import numpy.typing as npt
import pytest
from scipy.optimize import minimize

from saccade_controller.centring import CentringOptions, CentringStatus, centre_feature
from saccade_controller.distinctiveness import SAME_PLACE_PX, Distinctiveness, distinctiveness, unseen_bound
from saccade_controller.objective import centring_error
from saccade_controller.planning import PolicyPlanner
from saccade_controller.redetection import RedetectionOptions, redetect
from saccade_controller.targets import CentringTarget, random_target
from saccade_controller.windows import window_bounds, window_features, windowed_pair
from saccade_core.head import HeadState
from saccade_model.matching import FeatureExtractor, Features, MatchOptions, StereoFeatures
from saccade_sim.head import SimulatedHead

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "experiments"))
from perturbed_head import WORLDS, PerturbedHead

MATCH = MatchOptions(ratio=0.6)
REDETECT = MatchOptions(ratio=0.8)
FloatArray = npt.NDArray[np.float64]


@pytest.fixture(scope="module")
def views() -> tuple[SimulatedHead, StereoFeatures, list[tuple[CentringTarget, StereoFeatures]]]:
    """The home view of the lab and, for 24 of its correspondences, the view after a true saccade towards each."""
    head = SimulatedHead(scene="lab", seed=3)
    extractor = FeatureExtractor()
    home = extractor.stereo(head.capture())
    rng = np.random.default_rng(5)
    after = []
    for _ in range(24):
        target = random_target(home, rng, match_options=MATCH)
        head.move_to(*_true_goal(head, target))
        after.append((target, extractor.stereo(head.capture())))
        head.move_to(0.0, 0.0)
    return head, home, after


def _point(head: SimulatedHead, target: CentringTarget) -> FloatArray:
    return np.asarray(head.ground_truth.backproject(0, target.left, target.state, centred=True), dtype=np.float64).reshape(3)


def _truth(head: SimulatedHead, point: FloatArray, state: HeadState | tuple[float, float]) -> tuple[FloatArray, FloatArray]:
    s = (state.pan, state.tilt) if isinstance(state, HeadState) else state
    left, right = head.ground_truth.project(point, s, centred=True)
    return np.asarray(left, dtype=np.float64).reshape(2), np.asarray(right, dtype=np.float64).reshape(2)


def _true_goal(head: SimulatedHead, target: CentringTarget) -> tuple[float, float]:
    point = _point(head, target)

    def error(x: FloatArray) -> float:
        value = float(centring_error(*_truth(head, point, (float(x[0]), float(x[1])))))
        return value if math.isfinite(value) else 1e9

    mean = 0.5 * (target.left + target.right)
    start = np.array([target.state.pan, target.state.tilt]) + np.degrees(np.arctan2(-mean, 460.0))
    best = minimize(error, start, method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-4})
    return head.limits.clip(float(best.x[0]), float(best.x[1]))


def truth_planner(head: SimulatedHead) -> PolicyPlanner:
    """A planner that knows where the target goes (the simulator's ground truth): re-detection alone is tested."""
    seen = {}

    def point_of(state: FloatArray, left: FloatArray) -> FloatArray:
        key = (*np.round(state, 6), *np.round(left, 6))
        if key not in seen:
            seen[key] = np.asarray(head.ground_truth.backproject(0, left, (float(state[0]), float(state[1])), centred=True)).reshape(3)
        return seen[key]

    def policy(state: FloatArray, left: FloatArray, right: FloatArray) -> tuple[float, float]:
        target = CentringTarget(HeadState(float(state[0]), float(state[1])), left, right, np.ones(128), np.ones(128))
        return _true_goal(head, target)

    def expect(state: FloatArray, left: FloatArray, right: FloatArray, states: FloatArray) -> FloatArray:
        point = point_of(state, left)
        return np.array([np.concatenate(_truth(head, point, (float(s[0]), float(s[1])))) for s in states])

    return PolicyPlanner(policy, expect, 460.0 * math.pi / 180.0)


def test_a_window_holds_the_whole_images_features_around_the_target(views) -> None:  # type: ignore[no-untyped-def]
    head, _, after = views
    extractor = FeatureExtractor()
    same = near_total = 0
    for target, seen in after:
        assert target.keypoints is not None
        expected = _truth(head, _point(head, target), seen.state)
        for k, features in enumerate((seen.left, seen.right)):
            bounds = window_bounds(expected[k], 32.0, target.keypoints[k][0], features.image_size)
            assert bounds[0] % 32 == 0 and bounds[1] % 32 == 0
            window = window_features(extractor, seen.images[k], bounds)  # type: ignore[index]
            assert window.image_size == features.image_size
            offsets = np.hypot(*(features.centred - expected[k]).T)
            for i in np.flatnonzero(offsets <= 32.0):  # the whole image's features near the prediction: in the window, alike
                d = np.hypot(*(window.xy - features.xy[i]).T)
                j = np.flatnonzero((d < 0.05) & (np.abs(window.angles - features.angles[i]) < 0.5))
                alike = bool(j.size) and float(np.linalg.norm(window.descriptors[j[0]] - features.descriptors[i])) < 1.0
                assert alike or offsets[i] > 1.5, "the target itself, as the whole image's SIFT sees it, differs in the window"
                same += alike
                near_total += 1
    assert same >= 0.85 * near_total, (same, near_total)  # neighbours larger than the target may reach beyond the window


def test_the_unseen_bound_is_crossed_by_a_new_sample_as_rarely_as_asked() -> None:
    """Distances with a lower tail F(d) ~ d^alpha: from one sample of 2000, the bound below which the nearest of another
    2000 falls with probability 1 %; over 3000 such pairs of samples it falls below about that often."""
    rng = np.random.default_rng(11)
    crossed = []
    for alpha in (8.0, 16.0):
        for _ in range(1500):
            seen, unseen = 300.0 * rng.uniform(0, 1, (2, 2000)) ** (1 / alpha)
            crossed.append(unseen.min() < unseen_bound(seen, 0.01))
    assert 0.004 < np.mean(crossed) < 0.02, np.mean(crossed)
    assert unseen_bound([]) == math.inf and unseen_bound([5.0, 7.0]) == 5.0
    with pytest.raises(ValueError, match="probability must lie in"):
        unseen_bound([1.0, 2.0, 3.0], 1.0)


def test_distinctiveness_bounds_the_other_features_of_the_images_seen_after(views) -> None:  # type: ignore[no-untyped-def]
    """The bound from the view before the saccade, against the features of the view after it that its window does not
    hold (what the window rule stands in for): crossed on at most a few of the 48 sides (1 % asked)."""
    head, home, after = views
    crossed = 0
    for target, seen in after:
        i, j = (int(v) for v in home.stereo_matches(MATCH).indices[target.index])
        d = distinctiveness(home, i, j)
        others = np.hypot(*(home.left.centred - home.left.centred[i]).T) > SAME_PLACE_PX
        nearest = float(np.linalg.norm(home.left.descriptors[others] - home.left.descriptors[i], axis=1).min())
        assert 0.5 * nearest < d.left < nearest and d.right > 0 and d.stereo > 0  # below the nearest seen, not far
        expected = _truth(head, _point(head, target), seen.state)
        for k, (features, query, bound) in enumerate(((seen.left, target.left_descriptor, d.left), (seen.right, target.right_descriptor, d.right))):
            x0, y0, x1, y1 = window_bounds(expected[k], 32.0, target.keypoints[k][0], features.image_size)  # type: ignore[index]
            xy = features.xy
            outside = ~((xy[:, 0] >= x0) & (xy[:, 0] < x1) & (xy[:, 1] >= y0) & (xy[:, 1] < y1))
            crossed += float(np.linalg.norm(features.descriptors[outside] - query, axis=1).min()) < bound
    assert crossed <= 2, crossed
    assert d.moved_by(30.0, 10.0) == Distinctiveness(max(d.left - 30, 0), max(d.right - 10, 0), max(d.stereo - 30, 0))
    with pytest.raises(ValueError, match="distinctiveness left must be a distance"):
        Distinctiveness(float("nan"), 1.0, 1.0)
    with pytest.raises(IndexError, match="outside the pair"):
        distinctiveness(home, len(home.left), 0)


def test_the_window_rule_accepts_nothing_the_whole_image_rule_refuses(views) -> None:  # type: ignore[no-untyped-def]
    """The same targets and pairs, predictions 0.5 px off the truth: both rules, and where they differ, the window's
    is the stricter. A look-alike the window cannot see, but the image before the saccade held, is a reason to refuse."""
    head, _, after = views
    extractor = FeatureExtractor()
    options = RedetectionOptions(match_options=REDETECT)
    found = {"image": 0, "window": 0}
    for target, seen in after:
        expected = [p + 0.5 for p in _truth(head, _point(head, target), seen.state)]
        assert target.keypoints is not None and target.distinctiveness is not None
        window = windowed_pair(extractor, _pair(seen), expected, 32.0, (target.keypoints[0][0], target.keypoints[1][0]))
        assert window is not None and len(window.left) < len(seen.left) / 3  # a small part of the image
        whole = redetect(target, seen, *expected, options, images=seen.images, extractor=extractor)
        windowed = redetect(target, window, *expected, options, images=window.images, extractor=extractor, windowed=True)
        found["image"] += whole.found
        found["window"] += windowed.found
        assert whole.found or not windowed.found, windowed.message  # a window accept is a whole-image accept
        if windowed.found:  # the same place (a stricter descriptor test may leave it to a fallback: sub-pixel apart)
            assert np.hypot(*(windowed.left - whole.left)) < 1.0 and np.hypot(*(windowed.right - whole.right)) < 1.0  # type: ignore[operator]
    assert found["window"] >= 20, found
    # a look-alike of the target far from it in the image before the saccade (a repeated texture): the window cannot
    # see where it went, so the target's distinctiveness, measured with it, refuses the window's descriptors (its
    # appearance within the radius, the same fallback as the whole-image rule's, is left out here)
    target, seen = after[0]
    _, home, _ = views
    i, j = (int(v) for v in home.stereo_matches(MATCH).indices[target.index])
    twin = home.left.descriptors[i] + np.random.default_rng(0).normal(0, 2.0, 128).astype(np.float32)
    far = home.left.xy[i] + [0.0, 150.0] if home.left.xy[i][1] < 240 else home.left.xy[i] - [0.0, 150.0]
    left = Features(
        np.vstack([home.left.xy, far]),
        np.vstack([home.left.descriptors, twin]),
        np.r_[home.left.sizes, 4.0],
        np.r_[home.left.angles, 0.0],
        home.left.image_size,
        np.r_[home.left.octaves, 0],
    )  # type: ignore[arg-type]
    margins = distinctiveness(StereoFeatures(left, home.right, home.state), i, j)
    assert margins.left < 30.0 and margins.right == target.distinctiveness.right  # type: ignore[union-attr]
    expected = [p + 0.5 for p in _truth(head, _point(head, target), seen.state)]
    window = windowed_pair(extractor, _pair(seen), expected, 32.0, (target.keypoints[0][0], target.keypoints[1][0]))  # type: ignore[index]
    assert window is not None
    assert redetect(
        target, window, *expected, dataclasses.replace(options, match_appearance=False), images=window.images, extractor=extractor, windowed=True
    ).found
    no_appearance = dataclasses.replace(options, match_appearance=False)
    refused = redetect(
        dataclasses.replace(target, distinctiveness=margins), window, *expected, no_appearance, images=window.images, extractor=extractor, windowed=True
    )
    assert not refused.found and "not nearer than the bound on the features the window does not see" in refused.message


def _pair(seen: StereoFeatures):  # type: ignore[no-untyped-def]
    from saccade_core.head import StereoPair

    assert seen.images is not None
    return StereoPair(seen.images[0], seen.images[1], seen.stamp, seen.state)


@pytest.mark.parametrize("world", ["exposure+jpeg", "occluded+exposure+jpeg"])
def test_centring_survives_exposure_and_jpeg_and_loses_a_covered_target(world: str) -> None:
    """Each camera's gain and offset drawn afresh for every pair, JPEG at quality 70-85: re-detected within 1.5 px
    of the truth and centred. A textured square over the target after the move: lost, never taken for the target (a
    second look a moment later sees the square again)."""
    sim = SimulatedHead(scene="lab", seed=6)
    head = PerturbedHead(sim, WORLDS[world], random_state=7)
    planner = truth_planner(sim)
    extractor = FeatureExtractor()
    home = extractor.stereo(head.capture())
    rng = np.random.default_rng(8)
    statuses = []
    for _ in range(8):
        head.move_to(0.0, 0.0)
        target = random_target(home, rng, match_options=MATCH)
        point = _point(sim, target)
        head.hide(point)
        result = centre_feature(
            head, planner, target, redetection=RedetectionOptions(match_options=REDETECT), extractor=extractor, options=CentringOptions(relooks=1)
        )
        head.hide(None)
        statuses.append(result.status)
        first = result.saccades[0]
        assert first.found is not None
        if WORLDS[world].occluder_px:  # refused in the window, then looked for in the whole pair: not there either
            assert not first.windowed and "in the whole pair (the window's rule: " in first.found.message, first.found.message
        else:
            assert first.windowed or "in the whole pair" in first.found.message
        for step in result.saccades:
            if step.found is not None and step.found.found:
                assert WORLDS[world].occluder_px == 0, f"taken for the target behind the occluder: {step.found.message}"
                truth = _truth(sim, point, step.reached)  # type: ignore[arg-type]
                assert np.hypot(*(step.found.left - truth[0])) < 1.5 and np.hypot(*(step.found.right - truth[1])) < 1.5  # type: ignore[operator]
    if WORLDS[world].occluder_px:
        assert statuses == [CentringStatus.LOST] * 8
    else:
        assert statuses.count(CentringStatus.CENTRED) >= 7, statuses


def test_features_near_a_cut_edge_of_a_window_are_dropped() -> None:
    image = np.zeros((200, 300), np.uint8)
    for x, y in ((20, 100), (150, 100), (287, 100)):  # blobs: near the left cut, inside, near the image's right edge
        image[y - 3 : y + 4, x - 3 : x + 4] = 255
    window = window_features(FeatureExtractor(), image, (16, 32, 300, 180))
    xs = window.xy[:, 0]
    assert np.all(xs - 16 >= 8) and np.any(np.abs(xs - 150) < 3) and np.any(xs > 280)
    assert isinstance(window, Features) and window.image_size == (300, 200)
