"""Verified centring saccades on the simulated head: learned model vs the pinhole baseline, re-detection, no-move rules."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from pinhole_head import PinholeMotionModel
from saccade_controller.baselines import GeometricBaseline
from saccade_controller.centring import (
    CentringStatus,
    CentringTarget,
    RedetectionOptions,
    SearchOptions,
    centre_feature,
    nearest_target,
    random_target,
    saccade_to,
)
from saccade_controller.objective import centring_error
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import ExplorationStep, explore
from saccade_learner.forward_model import ForwardModel
from saccade_learner.head import HeadState
from saccade_learner.matching import FeatureExtractor, MatchOptions, StereoFeatures
from saccade_learner.samples import SaccadeRecord, SampleSet, SampleSetMetadata
from saccade_sim.head import SimulatedHead

MATCH = MatchOptions(ratio=0.8)
HOME = (0.0, 0.0)


class StarPlanner(ExplorationPlanner):
    """Eq. 4-5 candidates around the home state, every other saccade back home: many saccades start at home."""

    def next_state(self, current: npt.ArrayLike, visited: npt.ArrayLike) -> tuple[float, float]:
        c = np.asarray(current, dtype=np.float64)
        if np.hypot(*(c - HOME)) > 0.1:
            return HOME
        return super().next_state(c, np.asarray(visited)[::2])


@pytest.fixture(scope="module")
def trained() -> tuple[ForwardModel, SampleSet]:
    """A forward model from 40 real saccades (rendered, SIFT-matched) of the ``lab`` scene, 20 starting at home."""
    head = SimulatedHead(scene="lab", seed=3)
    records: list[SaccadeRecord] = []

    def keep(step: ExplorationStep) -> None:
        records.append(step.record)

    explore(head, 40, StarPlanner(head.limits, box_side=70.0, random_state=3), match_options=MATCH, on_saccade=keep)
    samples = SampleSet(records, SampleSetMetadata(rig="bumblebee_ptu_d46", scene="lab", seed=3))
    model = ForwardModel(n_prototypes=4000, n_neighbours=150, standardize=True, random_state=0)
    return model.fit(samples.inputs, samples.outputs), samples


@pytest.fixture(scope="module")
def home_view() -> tuple[SimulatedHead, StereoFeatures]:
    head = SimulatedHead(scene="lab", seed=4)
    return head, FeatureExtractor().stereo(head.capture())


def _truth_error(head: SimulatedHead, target: CentringTarget, reached: HeadState) -> float:
    point = head.ground_truth.backproject(0, target.left, target.state, centred=True)
    left, right = head.ground_truth.project(point, reached, centred=True)
    return float(centring_error(left, right))


def test_learned_centring_beats_the_pinhole_baseline_and_redetects_the_right_feature(
    trained: tuple[ForwardModel, SampleSet], home_view: tuple[SimulatedHead, StereoFeatures]
) -> None:
    model, _ = trained
    head, before = home_view
    focal = 0.5 * (head.rig.cameras[0].intrinsics.fx + head.rig.cameras[1].intrinsics.fx)
    geometric = GeometricBaseline(focal, head.limits)
    extractor = FeatureExtractor()
    redetection = RedetectionOptions(match_options=MATCH)
    matches = before.stereo_matches(MATCH)
    eccentric = np.flatnonzero((np.hypot(*matches.left.T) > 230) & (np.hypot(*matches.left.T) < 320))
    rows = np.random.default_rng(5).permutation(eccentric)[:9]  # off-centre: where lens distortion matters
    assert rows.size == 9
    learned, pinhole, offsets = [], [], []
    for row in rows:
        target = random_target(before, 0, match_options=MATCH, exclude=set(range(len(matches))) - {int(row)})
        assert target.index == row
        head.move_to(*HOME)
        result = centre_feature(head, model, target, redetection=redetection, extractor=extractor)
        if result.reached is None:
            assert result.status == CentringStatus.DIVERGED
            learned.append(math.inf)
        else:
            truth = _truth_error(head, target, result.reached)
            learned.append(truth)
            if result.status == CentringStatus.CENTRED:
                assert result.left is not None and result.right is not None
                point = head.ground_truth.backproject(0, target.left, target.state, centred=True)
                true_left, true_right = head.ground_truth.project(point, result.reached, centred=True)
                offsets.append(max(np.hypot(*(result.left - true_left)), np.hypot(*(result.right - true_right))))
                assert result.achieved_error == pytest.approx(float(centring_error(result.left, result.right)))
                assert abs(result.achieved_error - truth) < 3.0
        head.move_to(*HOME)
        goal = geometric.target(target.state.as_array(), target.left, target.right)
        baseline = saccade_to(head, target, goal, model=model, redetection=redetection, extractor=extractor)
        assert baseline.reached is not None and baseline.search is None
        pinhole.append(_truth_error(head, target, baseline.reached))
    assert np.median(learned) < np.median(pinhole), (learned, pinhole)
    assert np.median(learned) < 10.0
    assert len(offsets) >= 3  # most targets are found again ...
    assert max(offsets) < 2.0  # ... and the re-detected feature is the target itself (ground truth)


def test_a_diverged_search_leaves_the_head_where_it_was() -> None:
    head = SimulatedHead(scene="lab", seed=6, initial_state=(80.0, 0.0))
    model = PinholeMotionModel(460.0)
    # Seen far left at pan 80 deg: centring needs about pan 113 deg, beyond the 90 deg limit.
    target = CentringTarget(HeadState(*head.state().as_array()), (-300.0, 0.0), (-310.0, 0.0), np.ones(128), np.ones(128))
    frames = head.frame_index
    result = centre_feature(head, model, target)
    assert result.status == CentringStatus.DIVERGED and not result.success and not result.moved
    assert result.reached is None and result.goal is None and math.isnan(result.achieved_error)
    assert result.search is not None and not result.search.success
    assert "not moved" in result.message
    assert head.state() == target.state and head.frame_index == frames  # no move, no capture


def test_plan_only_and_move_without_verification() -> None:
    head = SimulatedHead(scene="lab", seed=7)
    model = PinholeMotionModel(460.0)
    target = CentringTarget(head.state(), (92.0, -46.0), (80.0, -46.0), np.ones(128), np.ones(128), image_size=(640, 480))
    planned = centre_feature(head, model, target, execute=False)
    assert planned.status == CentringStatus.PLANNED and planned.goal is not None and not planned.moved
    assert head.state() == HeadState(0.0, 0.0) and head.frame_index == 0
    assert planned.predicted_error < 0.5
    assert planned.predicted_left is not None and planned.predicted_right is not None
    moved = centre_feature(head, model, target, verify=False, search=SearchOptions(xtol=0.0))
    assert moved.status == CentringStatus.MOVED and moved.reached is not None and head.frame_index == 0
    d = moved.displacement
    assert d is not None and d[0] > 0  # feature right of centre: turn right (pan decreases), d = s(t) - s(t+1) > 0
    assert moved.search is not None and moved.search.success and moved.search_seconds <= moved.total_seconds


def test_random_and_nearest_targets(home_view: tuple[SimulatedHead, StereoFeatures]) -> None:
    _, features = home_view
    matches = features.stereo_matches(MATCH)
    a = random_target(features, 11, match_options=MATCH)
    b = random_target(features, 11, match_options=MATCH)
    assert a.index == b.index and 0 <= a.index < len(matches)
    np.testing.assert_array_equal(a.left, matches.left[a.index])
    i, j = matches.indices[a.index]
    np.testing.assert_array_equal(a.left_descriptor, features.left.descriptors[i])
    np.testing.assert_array_equal(a.right_descriptor, features.right.descriptors[j])
    assert a.state == features.state and a.image_size == (640, 480)
    near = nearest_target(features, matches.left[7] + 0.4, match_options=MATCH)
    assert near.index == 7
    with pytest.raises(ValueError, match="no stereo correspondence within"):
        nearest_target(features, (319.0, 239.0), radius=1e-6, match_options=MATCH)
    with pytest.raises(ValueError, match="no stereo correspondence to choose"):
        random_target(features, 0, match_options=MATCH, exclude=set(range(len(matches))))


def test_bad_inputs_are_rejected_with_the_value() -> None:
    state = HeadState(0.0, 0.0)
    d = np.ones(128)
    with pytest.raises(ValueError, match="nan"):
        CentringTarget(state, (float("nan"), 0.0), (0.0, 0.0), d, d)
    with pytest.raises(ValueError, match=r"\(400\.0, 0\.0\) px lies outside the 640x480 image"):
        CentringTarget(state, (400.0, 0.0), (0.0, 0.0), d, d, image_size=(640, 480))
    with pytest.raises(ValueError, match="differ in length"):
        CentringTarget(state, (0.0, 0.0), (0.0, 0.0), d, np.ones(64))
    with pytest.raises(ValueError, match="radius must be a positive number of px, got -1"):
        RedetectionOptions(radius=-1.0)
    with pytest.raises(ValueError, match="scope must be"):
        RedetectionOptions(scope="everywhere")  # type: ignore[arg-type]
    head = SimulatedHead(scene="lab", seed=8, initial_state=(10.0, 0.0))
    target = CentringTarget(state, (10.0, 0.0), (0.0, 0.0), d, d)
    with pytest.raises(ValueError, match=r"the head is at \(9\.99.*but the target was seen at \(0\.0000, 0\.0000\)"):
        centre_feature(head, PinholeMotionModel(460.0), target)
    head.move_to(0.0, 0.0)
    with pytest.raises(ValueError, match="goal must be a finite"):
        saccade_to(head, target, (float("inf"), 0.0), model=PinholeMotionModel(460.0))
    with pytest.raises(TypeError, match="CentringTarget"):
        centre_feature(head, PinholeMotionModel(460.0), (0.0, 0.0))  # type: ignore[arg-type]
