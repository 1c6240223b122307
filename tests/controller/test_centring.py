"""Closed-loop centring on the simulated head (rendered images, real SIFT): corrections, reach, confidence, statuses."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt
import pytest
from pinhole_head import PinholeMotionModel

from saccade_controller.baselines import GeometricBaseline
from saccade_controller.centring import CentringOptions, CentringStatus, centre_feature, reachable_random_target, saccade_to
from saccade_controller.objective import centring_error
from saccade_controller.planning import ModelPlanner
from saccade_controller.redetection import RedetectionOptions
from saccade_controller.search import SearchOptions
from saccade_controller.targets import CentringTarget, nearest_target, random_target
from saccade_core.head import HeadState, StereoPair
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import ExplorationStep, explore
from saccade_model.forward_model import ForwardModel
from saccade_model.matching import FeatureExtractor, MatchOptions, StereoFeatures
from saccade_model.samples import SaccadeRecord, SampleSet, SampleSetMetadata
from saccade_sim.head import SimulatedHead

MATCH = MatchOptions(ratio=0.8)
HOME = (0.0, 0.0)
REDETECT = RedetectionOptions(match_options=MATCH)


class StarPlanner(ExplorationPlanner):
    """Eq. 4-5 candidates around the home state, every other saccade back home: many saccades start at home."""

    def next_state(self, current: npt.ArrayLike, visited: npt.ArrayLike) -> tuple[float, float]:
        c = np.asarray(current, dtype=np.float64)
        if np.hypot(*(c - HOME)) > 0.1:
            return HOME
        return super().next_state(c, np.asarray(visited)[::2])


def _explore(n: int, box_side: float | str, seed: int) -> SampleSet:
    head = SimulatedHead(scene="lab", seed=seed)
    records: list[SaccadeRecord] = []

    def keep(step: ExplorationStep) -> None:
        records.append(step.record)

    explore(head, n, StarPlanner(head.limits, box_side=box_side, random_state=seed), match_options=MATCH, on_saccade=keep)
    return SampleSet(records, SampleSetMetadata(rig="bumblebee_ptu_d46", scene="lab", seed=seed))


@pytest.fixture(scope="module")
def model() -> ForwardModel:
    """The default forward model (it fits the head geometry) from 30 real saccades of the ``lab`` scene."""
    samples = _explore(30, "auto", 3)
    return ForwardModel(n_prototypes=3000, random_state=0).fit(samples.inputs, samples.outputs)


@pytest.fixture(scope="module")
def home_view() -> tuple[SimulatedHead, StereoFeatures]:
    head = SimulatedHead(scene="lab", seed=4)
    return head, FeatureExtractor().stereo(head.capture())


def _truth_error(head: SimulatedHead, target: CentringTarget, reached: HeadState) -> float:
    point = head.ground_truth.backproject(0, target.left, target.state, centred=True)
    left, right = head.ground_truth.project(point, reached, centred=True)
    return float(centring_error(left, right))


def _eccentric(features: StereoFeatures, n: int, seed: int) -> list[CentringTarget]:
    matches = features.stereo_matches(MATCH)
    radius = np.hypot(*matches.left.T)
    rows = np.random.default_rng(seed).permutation(np.flatnonzero((radius > 200) & (radius < 300)))[:n]
    assert rows.size == n
    every = set(range(len(matches)))
    return [random_target(features, 0, match_options=MATCH, exclude=every - {int(r)}) for r in rows]


class ScaledMotion:
    """A forward model whose predicted image motion is ``gain`` times the true one's: a biased map."""

    def __init__(self, model: ForwardModel, gain: float) -> None:
        self.model, self.gain = model, gain

    def predict(self, inputs: np.ndarray) -> np.ndarray:
        start = inputs[:, 4:8]
        return start + self.gain * (self.model.predict(inputs) - start)

    @property
    def pixels_per_degree(self) -> float:
        return self.gain * self.model.pixels_per_degree


def test_eccentric_targets_are_centred_within_the_bounds_against_ground_truth(model: ForwardModel, home_view: tuple[SimulatedHead, StereoFeatures]) -> None:
    head, features = home_view
    options = CentringOptions()
    deg_per_px = 1.0 / model.pixels_per_degree
    truth, saccades = [], []
    for target in _eccentric(features, 8, 5):  # 200-300 px off-centre: where lens distortion and parallax matter
        head.move_to(*HOME)
        result = centre_feature(head, model, target, redetection=REDETECT, options=options)
        assert result.status == CentringStatus.CENTRED, result.message
        assert result.reached is not None and result.left is not None and result.right is not None
        last = result.saccades[-1]
        assert result.achieved_error == pytest.approx(float(centring_error(result.left, result.right)))
        assert result.achieved_error_deg <= options.success_deg
        assert [s.start for s in result.saccades[1:]] == [s.reached for s in result.saccades[:-1]]  # each corrects the last
        assert last.found is not None and last.found.found
        truth.append(_truth_error(head, target, result.reached) * deg_per_px)
        saccades.append(len(result.saccades))
    assert max(truth) <= options.success_deg and np.median(truth) <= 0.2, truth
    assert np.mean(saccades) <= 2.0 and max(saccades) <= options.max_saccades


def test_corrective_saccades_make_up_for_a_biased_model(model: ForwardModel, home_view: tuple[SimulatedHead, StereoFeatures]) -> None:
    """A map that predicts 5 % too little motion overshoots; the corrections bring the target to the centre."""
    head, features = home_view
    biased = ScaledMotion(model, 0.95)
    target = _eccentric(features, 1, 9)[0]
    head.move_to(*HOME)
    one = centre_feature(head, biased, target, redetection=REDETECT, options=CentringOptions(max_saccades=1))
    assert len(one.saccades) == 1
    first = _truth_error(head, target, one.saccades[0].reached)  # type: ignore[arg-type]
    assert first * one.degrees_per_px > 0.6  # one saccade alone misses ...
    assert one.status == CentringStatus.NOT_CENTRED and "above the success bound" in one.message
    head.move_to(*HOME)
    loop = centre_feature(head, biased, target, redetection=REDETECT, options=CentringOptions(max_saccades=4))
    assert loop.status == CentringStatus.CENTRED, loop.message  # ... the closed loop does not
    assert len(loop.saccades) >= 2
    errors = [s.achieved_error for s in loop.saccades]
    assert errors[-1] < 0.25 * errors[0]
    # truly centred within the success bound (the truth follows the target's left pixel; its right match may lie a pixel
    # or two from that point's true right image, and the loop centres the pair it was given)
    assert _truth_error(head, target, loop.reached) * loop.degrees_per_px <= CentringOptions().success_deg  # type: ignore[arg-type]


def test_only_a_target_out_of_reach_diverges_and_the_head_then_stays() -> None:
    head = SimulatedHead(scene="lab", seed=6, initial_state=(80.0, 0.0))
    model = PinholeMotionModel(460.0)
    # Seen far left at pan 80 deg: centring needs about pan 113 deg, beyond the 90 deg limit.
    target = CentringTarget(HeadState(*head.state().as_array()), (-300.0, 0.0), (-310.0, 0.0), np.ones(128), np.ones(128))
    frames = head.frame_index
    result = centre_feature(head, model, target)
    assert result.status == CentringStatus.DIVERGED and not result.success and not result.moved
    assert result.reached is None and result.goal is None and math.isnan(result.achieved_error)
    assert result.search is not None and not result.search.success and "out of reach" in result.message
    assert head.state() == target.state and head.frame_index == frames  # no move, no capture
    # the same feature seen from 40 deg needs pan 73 deg: within reach, found by the coarse look from 33 deg away
    near = SimulatedHead(scene="lab", seed=6, initial_state=(40.0, 0.0))
    seen = CentringTarget(near.state(), (-300.0, 0.0), (-310.0, 0.0), np.ones(128), np.ones(128))
    planned = centre_feature(near, model, seen, execute=False)
    assert planned.status == CentringStatus.PLANNED and planned.goal is not None
    assert planned.goal[0] == pytest.approx(40.0 + math.degrees(math.atan(305.0 / 460.0)), abs=0.05)
    assert planned.search is not None and planned.search.n_coarse > 0 and planned.predicted_error < 0.1


def test_a_random_feature_is_one_the_head_can_reach(model: ForwardModel) -> None:
    """Seen from pan 80 deg, features on one side of the image need a pan beyond the 90 deg limit: a plain random pick
    often lands on one; the reachable pick draws again until the planner accepts, and that target is centred."""
    head = SimulatedHead(scene="lab", seed=7, initial_state=(80.0, 0.0))
    features = FeatureExtractor().stereo(head.capture())
    planner = ModelPlanner(model)
    size = features.left.image_size
    plain = [random_target(features, s, match_options=MATCH) for s in range(40)]
    out_of_reach = sum(not planner.plan(t, head.limits, size, correction=False).accepted for t in plain)
    assert 5 <= out_of_reach < 40, out_of_reach  # the case exists here, and reachable features too
    refusals = []
    for s in range(12):
        target, refused = reachable_random_target(features, planner, head.limits, random_state=s, match_options=MATCH)
        assert planner.plan(target, head.limits, size, correction=False).accepted
        refusals.append(refused)
    assert max(refusals) > 0  # some draws were refused and drawn again
    # one pick allowed: the plain pick, refused or not, with nothing counted before it
    first = random_target(features, np.random.default_rng(3), match_options=MATCH)
    only, refused = reachable_random_target(features, planner, head.limits, random_state=3, match_options=MATCH, max_picks=1)
    assert only.index == first.index and refused == 0
    with pytest.raises(ValueError, match="max_picks must be an integer >= 1, got 0"):
        reachable_random_target(features, planner, head.limits, max_picks=0)
    result = centre_feature(head, planner, target, redetection=REDETECT)
    assert result.reached is not None and _truth_error(head, target, result.reached) < 0.60 * model.pixels_per_degree


def test_a_model_that_knows_no_geometry_steps_towards_a_far_target_then_corrects(
    home_view: tuple[SimulatedHead, StereoFeatures],
) -> None:
    """Trained on small saccades only, the paper's model would extrapolate; it makes partial saccades instead."""
    samples = _explore(24, 14.0, 12)  # gaze shifts of at most 7 deg per axis
    small = ForwardModel(n_prototypes=0, geometry="none", local_model="affine", random_state=0).fit(samples.inputs, samples.outputs)
    assert np.all(small.shift_range_ <= 7.0)
    head, features = home_view
    target = _eccentric(features, 1, 13)[0]  # needs 25-35 deg
    head.move_to(*HOME)
    result = centre_feature(head, small, target, redetection=REDETECT, options=CentringOptions(max_saccades=8))
    steps = result.saccades
    assert steps[0].plan.partial and "partial saccade" in steps[0].plan.message
    assert np.all(np.abs(steps[0].goal - HOME) <= small.shift_range_ + 1e-6)
    assert result.first_plan is not None and result.first_plan.novelty > 0
    truth = [_truth_error(head, target, s.reached) for s in steps if s.reached is not None]  # type: ignore[arg-type]
    assert truth[0] < 0.8 * target.error and truth[-1] < 0.2 * target.error  # each step gets closer
    assert result.status in (CentringStatus.CENTRED, CentringStatus.NOT_CENTRED, CentringStatus.LOST)


def test_the_baseline_runs_the_same_loop_with_its_own_expectations(home_view: tuple[SimulatedHead, StereoFeatures]) -> None:
    head, features = home_view
    focal = 0.5 * (head.rig.cameras[0].intrinsics.fx + head.rig.cameras[1].intrinsics.fx)
    planner = GeometricBaseline(focal, head.limits).planner()
    target = _eccentric(features, 1, 21)[0]
    head.move_to(*HOME)
    result = centre_feature(head, planner, target, redetection=REDETECT)
    assert result.saccades and all(math.isnan(s.predicted_error) and s.plan.search is None for s in result.saccades)
    first = result.saccades[0]
    assert first.predicted_left is not None  # where the pinhole head expects the target: near the centre
    assert np.hypot(*first.predicted_left) < 20.0
    assert result.status in (CentringStatus.CENTRED, CentringStatus.NOT_CENTRED, CentringStatus.LOST)


def test_plan_only_and_move_without_verification() -> None:
    head = SimulatedHead(scene="lab", seed=7)
    model = PinholeMotionModel(460.0)
    target = CentringTarget(head.state(), (92.0, -46.0), (80.0, -46.0), np.ones(128), np.ones(128), image_size=(640, 480))
    planned = centre_feature(head, model, target, execute=False)
    assert planned.status == CentringStatus.PLANNED and planned.goal is not None and not planned.moved
    assert head.state() == HeadState(0.0, 0.0) and head.frame_index == 0
    assert planned.predicted_error < 0.5 and planned.saccades == ()
    moved = centre_feature(head, model, target, verify=False)
    assert moved.status == CentringStatus.MOVED and moved.reached is not None and head.frame_index == 0
    assert len(moved.saccades) == 1 and moved.predicted_left is not None
    d = moved.displacement
    assert d is not None and d[0] > 0  # feature right of centre: turn right (pan decreases), d = s(t) - s(t+1) > 0
    assert moved.search is not None and moved.search.success and moved.search_seconds <= moved.total_seconds


def test_a_target_that_is_not_there_is_lost_after_the_move() -> None:
    head = SimulatedHead(scene="lab", seed=8)
    rng = np.random.default_rng(0)
    target = CentringTarget(
        head.state(),
        (120.0, 40.0),
        (108.0, 40.0),
        rng.uniform(0, 100, 128),
        rng.uniform(0, 100, 128),
        image_size=(640, 480),
        keypoints=((4.0, 30.0, 0), (4.0, 30.0, 0)),
    )
    result = centre_feature(head, PinholeMotionModel(460.0), target)
    assert result.status == CentringStatus.LOST and result.moved and "lost after saccade 1" in result.message
    assert len(result.saccades) == 1 and math.isnan(result.achieved_error)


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
    with pytest.raises(ValueError, match="radius must be a positive number of px"):
        RedetectionOptions(radius=-1.0)
    with pytest.raises(ValueError, match="scope must be"):
        RedetectionOptions(scope="everywhere")  # type: ignore[arg-type]
    for bad in ({"tolerance_deg": 0.0}, {"success_deg": float("nan")}, {"max_saccades": 0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            CentringOptions(**bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="coarse_points"):
        SearchOptions(coarse_points=1)
    head = SimulatedHead(scene="lab", seed=8, initial_state=(10.0, 0.0))
    target = CentringTarget(state, (10.0, 0.0), (0.0, 0.0), d, d)
    with pytest.raises(ValueError, match=r"the head is at \(9\.99.*but the target was seen at \(0\.0000, 0\.0000\)"):
        centre_feature(head, PinholeMotionModel(460.0), target)
    head.move_to(0.0, 0.0)
    with pytest.raises(ValueError, match="goal must be a finite"):
        saccade_to(head, target, (float("inf"), 0.0), model=PinholeMotionModel(460.0))
    with pytest.raises(TypeError, match="CentringTarget"):
        centre_feature(head, PinholeMotionModel(460.0), (0.0, 0.0))  # type: ignore[arg-type]


class _HiddenAfterEachMove:
    """The simulated head, except that for ``hidden_s`` after each move (from the stamp of the first pair captured
    there) its pairs show nothing (a passer-by in front of both lenses): blank images."""

    def __init__(self, head: SimulatedHead, hidden_s: float) -> None:
        self._head, self._hidden_s, self.captures = head, hidden_s, 0
        self._until: float | None = None
        self.first_stamps: list[float] = []

    def __getattr__(self, name: str) -> object:
        return getattr(self._head, name)

    def move_to(self, pan: float, tilt: float) -> HeadState:
        self._until = None
        return self._head.move_to(pan, tilt)

    def capture(self) -> StereoPair:
        pair, self.captures = self._head.capture(), self.captures + 1
        if self._until is None:
            self._until = pair.stamp + self._hidden_s
            self.first_stamps.append(pair.stamp)
        if pair.stamp < self._until:
            return dataclasses.replace(pair, left=np.zeros_like(pair.left), right=np.zeros_like(pair.right))
        return pair


def test_a_target_hidden_for_a_moment_is_looked_for_again_later_and_centred(model: ForwardModel, home_view: tuple[SimulatedHead, StereoFeatures]) -> None:
    head, features = home_view
    target = _eccentric(features, 1, 13)[0]
    hidden = _HiddenAfterEachMove(head, 0.2)  # some frames at the head's 30 Hz
    head.move_to(*HOME)
    one_look = centre_feature(hidden, model, target, redetection=REDETECT, options=CentringOptions(relooks=0))  # type: ignore[arg-type]
    assert one_look.status == CentringStatus.LOST and [s.looks for s in one_look.saccades] == [1], one_look.message
    head.move_to(*HOME)
    next_pair = centre_feature(hidden, model, target, redetection=REDETECT, options=CentringOptions(relooks=1, relook_after_s=0.0))  # type: ignore[arg-type]
    assert next_pair.status == CentringStatus.LOST and [s.looks for s in next_pair.saccades] == [2], next_pair.message
    head.move_to(*HOME)
    captures = hidden.captures
    later = centre_feature(hidden, model, target, redetection=REDETECT, options=CentringOptions(relooks=1))  # type: ignore[arg-type]
    assert later.status == CentringStatus.CENTRED, later.message
    first = later.saccades[0]
    assert first.looks == 2 and first.after_stamp >= hidden.first_stamps[-len(later.saccades)] + CentringOptions().relook_after_s
    assert hidden.captures - captures > sum(s.looks for s in later.saccades)  # the pairs between the looks were not looked at
    assert _truth_error(head, target, later.reached) * later.degrees_per_px <= CentringOptions().success_deg  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="relooks must be an integer >= 0, got -1"):
        CentringOptions(relooks=-1)
    with pytest.raises(ValueError, match="relook_after_s must be .*-0.5"):
        CentringOptions(relook_after_s=-0.5)
