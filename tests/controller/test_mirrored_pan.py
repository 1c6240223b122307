"""A flipped pan axis is just another head: exploration, the head geometry, the forward model, the search, the
centring, the direct inverse learner and the geometric baseline, on the simulated head seen through a driver that
inverts the pan (rendered images, real SIFT, ground truth from the simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from saccade_controller.baselines import GeometricBaseline
from saccade_controller.centring import CentringOptions, CentringStatus, centre_feature
from saccade_controller.direct_inverse import DirectInverseLearner
from saccade_controller.objective import centring_error
from saccade_controller.redetection import RedetectionOptions
from saccade_controller.targets import CentringTarget, random_target
from saccade_core.head import HeadLimits, HeadState, StereoPair
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import ExplorationStep, explore
from saccade_model.forward_model import ForwardModel
from saccade_model.head_geometry import HeadGeometry
from saccade_model.matching import FeatureExtractor, MatchOptions
from saccade_model.samples import SaccadeRecord, SampleSet
from saccade_sim.head import SimulatedHead

MATCH = MatchOptions(ratio=0.8)
HOME = (0.0, 0.0)


class MirroredPan:
    """The simulated head through a driver that negates the pan both ways (flir_ptu's ``invert_pan``)."""

    def __init__(self, inner: SimulatedHead) -> None:
        self.inner = inner
        lim = inner.limits
        self.limits = HeadLimits(-lim.pan_max, -lim.pan_min, lim.tilt_min, lim.tilt_max, lim.resolution)
        self.image_size = inner.image_size

    @staticmethod
    def _flip(state: HeadState) -> HeadState:
        return HeadState(-state.pan, state.tilt)

    def state(self) -> HeadState:
        return self._flip(self.inner.state())

    def move_to(self, pan: float, tilt: float) -> HeadState:
        return self._flip(self.inner.move_to(-pan, tilt))

    def capture(self) -> StereoPair:
        pair = self.inner.capture()
        return StereoPair(pair.left, pair.right, pair.stamp, self._flip(pair.state))


@pytest.fixture(scope="module")
def explored() -> tuple[MirroredPan, SampleSet, ForwardModel]:
    head = MirroredPan(SimulatedHead(scene="lab", seed=3))
    records: list[SaccadeRecord] = []

    def keep(step: ExplorationStep) -> None:
        records.append(step.record)

    explore(head, 30, ExplorationPlanner(head.limits, random_state=3), match_options=MATCH, on_saccade=keep)
    samples = SampleSet(records)
    return head, samples, ForwardModel(n_prototypes=3000, random_state=0).fit(samples.inputs, samples.outputs)


def _truth_error_deg(head: MirroredPan, target: CentringTarget, reached: HeadState, model: ForwardModel) -> float:
    """The target's centring error after the move, from the simulator's geometry at the unit's own states [deg]."""
    gt = head.inner.ground_truth
    point = gt.backproject(0, target.left, MirroredPan._flip(target.state), centred=True)
    left, right = gt.project(point, MirroredPan._flip(reached), centred=True)
    return float(centring_error(left, right)) / model.pixels_per_degree


def _eccentric_targets(head: MirroredPan, n: int) -> list[CentringTarget]:
    head.move_to(*HOME)
    features = FeatureExtractor().stereo(head.capture())
    matches = features.stereo_matches(MATCH)
    radius = np.hypot(*matches.left.T)
    rows = np.random.default_rng(5).permutation(np.flatnonzero((radius > 150) & (radius < 280)))[:n]
    every = set(range(len(matches)))
    return [random_target(features, 0, match_options=MATCH, exclude=every - {int(r)}) for r in rows]


def test_the_geometry_learns_the_flipped_pan_and_the_model_centres_against_ground_truth(
    explored: tuple[MirroredPan, SampleSet, ForwardModel],
) -> None:
    head, samples, model = explored
    assert model.geometry_ is not None and model.geometry_.command_signs == (-1.0, 1.0)
    # the same motion vectors with the pan as the unit's: the convention's signs
    unflipped = samples.inputs.copy()
    unflipped[:, [0, 2]] *= -1.0
    assert HeadGeometry(random_state=0).fit(unflipped, samples.outputs).command_signs == (1.0, 1.0)
    truth = []
    for target in _eccentric_targets(head, 6):
        head.move_to(*HOME)
        result = centre_feature(head, model, target, redetection=RedetectionOptions(match_options=MATCH), options=CentringOptions())
        assert result.status == CentringStatus.CENTRED, result.message
        assert result.reached is not None
        truth.append(_truth_error_deg(head, target, result.reached, model))
    assert max(truth) <= 0.6 and float(np.median(truth)) <= 0.2, truth


def test_the_baselines_turn_the_way_the_head_does(explored: tuple[MirroredPan, SampleSet, ForwardModel]) -> None:
    head, samples, model = explored
    assert model.geometry_ is not None
    focal = model.pixels_per_degree * 180.0 / np.pi
    learned = GeometricBaseline(focal, head.limits, model.geometry_.command_signs)
    conventional = GeometricBaseline(focal, head.limits)
    inverse = DirectInverseLearner(head.limits).fit(samples)
    for target in _eccentric_targets(head, 4):
        before = target.error / model.pixels_per_degree
        for planner, better in ((learned, True), (conventional, False)):
            head.move_to(*HOME)
            reached = head.move_to(*planner.target(target.state.as_array(), target.left, target.right))
            after = _truth_error_deg(head, target, reached, model)
            assert (after < 0.3 * before) if better else (after > before), (planner, before, after)
        goal = np.asarray(inverse.target(target.state.as_array(), target.left, target.right))
        ideal = np.asarray(learned.target(target.state.as_array(), target.left, target.right))
        assert np.sign(goal[0]) == np.sign(ideal[0]) and abs(goal[0] - ideal[0]) < 0.5 * abs(ideal[0]), (goal, ideal)
