"""Life-long learning (paper sec. 7): observations of verified centring saccades go into the prototype memory."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
from pinhole_head import PinholeMotionModel

from saccade_controller.centring import CentringResult, CentringStatus, SaccadeStep
from saccade_controller.lifelong import LifelongLearner, observations
from saccade_controller.planning import Plan
from saccade_controller.redetection import Redetection
from saccade_controller.targets import CentringTarget
from saccade_core.head import HeadState
from saccade_model.forward_model import ForwardModel
from saccade_model.matching import Features, StereoFeatures

FloatArray = npt.NDArray[np.float64]
TRUE_FOCAL = 460.0
SIZE = (640, 480)


def _pinhole_vectors(n_saccades: int, focal: float, seed: int) -> tuple[FloatArray, FloatArray]:
    """Motion vectors (eq. 3) of an ideal pinhole head with focal length ``focal``: 30 features per saccade."""
    rng = np.random.default_rng(seed)
    s0 = rng.uniform([-40.0, -20.0], [40.0, 20.0], (n_saccades, 2))
    s1 = s0 + rng.uniform(-25.0, 25.0, (n_saccades, 2))
    rows = []
    for a, b in zip(s0, s1):
        p = rng.uniform([-250.0, -180.0], [250.0, 180.0], (30, 2))
        rows.append(np.column_stack([np.tile(a, (30, 1)), np.tile(b, (30, 1)), p, p - [8.0, 0.0]]))
    inputs = np.vstack(rows)
    return inputs, PinholeMotionModel(focal).predict(inputs)


@pytest.fixture()
def biased_model() -> ForwardModel:
    """The paper's model (no geometry) learnt from a head with the wrong focal length (400 px): off by pixels."""
    inputs, outputs = _pinhole_vectors(300, 400.0, 0)
    return ForwardModel(n_prototypes=3000, n_neighbours=40, geometry="none", local_model="affine", random_state=0).fit(inputs, outputs)


def _result(status: CentringStatus, query: FloatArray, outcome: FloatArray, steps: int = 1) -> CentringResult:
    """A centring result for the query ``(s(t), s(t+1), p_l(t), p_r(t))`` with re-detected ``outcome (4,)``;
    ``steps`` > 1 repeats the same saccade (a request with corrections)."""
    target = CentringTarget(HeadState(*query[0:2]), query[4:6], query[6:8], np.ones(128), np.ones(128), image_size=SIZE)
    moved = status in (CentringStatus.CENTRED, CentringStatus.LOST, CentringStatus.NOT_CENTRED)
    found = status != CentringStatus.LOST
    plan = Plan(goal=query[2:4], predicted_error=0.0, accepted=moved, partial=False, message="", expected=lambda s: np.tile(outcome, (len(s), 1)))
    saccade = SaccadeStep(
        start=target.state,
        left=target.left,
        right=target.right,
        plan=plan,
        reached=HeadState(*query[2:4]),
        predicted_left=outcome[0:2],
        predicted_right=outcome[2:4],
        found=Redetection(found, outcome[0:2] if found else None, outcome[2:4] if found else None, None, (0.0, 0.0), status.name),
        achieved_error=float(np.hypot(*(outcome[0:2] + outcome[2:4]))) if found else math.nan,
    )
    return CentringResult(target, status, status.name, (saccade,) * steps if moved else (), 1.0 / 8.0, plan)


QUERY = np.array([5.0, -3.0, 17.0, 4.0, 120.0, -60.0, 112.0, -60.0])


def test_observation_is_the_targets_motion_vector() -> None:
    outcome = PinholeMotionModel(TRUE_FOCAL).predict(QUERY[None, :])[0]
    a, u = observations(_result(CentringStatus.CENTRED, QUERY, outcome))
    np.testing.assert_array_equal(a, QUERY[None, :])
    np.testing.assert_array_equal(u, outcome[None, :])
    for status in (CentringStatus.LOST, CentringStatus.DIVERGED):
        a, u = observations(_result(status, QUERY, outcome))
        assert a.shape == (0, 8) and u.shape == (0, 4)
    # every re-detected saccade of a request counts, corrections and requests that missed the bound included
    a, u = observations(_result(CentringStatus.NOT_CENTRED, QUERY, outcome, steps=3))
    assert a.shape == (3, 8) and u.shape == (3, 4)


def test_append_grows_the_memory_and_improves_the_prediction_at_the_query(biased_model: ForwardModel) -> None:
    truth = PinholeMotionModel(TRUE_FOCAL).predict(QUERY[None, :])[0]
    before = float(np.abs(biased_model.predict(QUERY[None, :])[0] - truth).max())
    assert before > 1.0  # the focal-length bias shows
    k = biased_model.n_prototypes_
    learner = LifelongLearner(biased_model, mode="append")
    slots = learner.observe(_result(CentringStatus.CENTRED, QUERY, truth))
    np.testing.assert_array_equal(slots, [k])
    assert biased_model.n_prototypes_ == k + 1
    np.testing.assert_array_equal(biased_model.prototype_inputs_[k], QUERY)
    np.testing.assert_array_equal(biased_model.prototype_outputs_[k], truth)
    after = float(np.abs(biased_model.predict(QUERY[None, :])[0] - truth).max())
    assert after < 0.98 * before  # one prototype among the query's D = 40 neighbours: a small, real step
    assert (learner.n_observed, learner.n_learned, learner.n_vectors) == (1, 1, 1)
    assert learner.observe(_result(CentringStatus.LOST, QUERY, truth)).size == 0  # lost: nothing learnt
    assert biased_model.n_prototypes_ == k + 1 and learner.n_observed == 2 and learner.n_learned == 1
    # Twenty more centring saccades near this one (as 500 trials give across the state space) fix it mostly.
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = QUERY + np.r_[rng.normal(0, 1.0, 4), rng.normal(0, 5.0, 2)[[0, 1, 0, 1]]]
        learner.observe(_result(CentringStatus.CENTRED, q, PinholeMotionModel(TRUE_FOCAL).predict(q[None, :])[0]))
    assert biased_model.n_prototypes_ == k + 21
    assert float(np.abs(biased_model.predict(QUERY[None, :])[0] - truth).max()) < 0.5 * before


def test_replace_overwrites_the_most_similar_prototype(biased_model: ForwardModel) -> None:
    truth = PinholeMotionModel(TRUE_FOCAL).predict(QUERY[None, :])[0]
    k = biased_model.n_prototypes_
    joint = np.hstack([biased_model.prototype_inputs_, biased_model.prototype_outputs_]) / biased_model.scale_
    nearest = int(np.argmin(np.linalg.norm(joint - np.r_[QUERY, truth] / biased_model.scale_, axis=1)))
    others = np.delete(np.arange(k), nearest)
    kept_inputs = biased_model.prototype_inputs_[others].copy()
    slots = LifelongLearner(biased_model, mode="replace").observe(_result(CentringStatus.CENTRED, QUERY, truth))
    np.testing.assert_array_equal(slots, [nearest])
    assert biased_model.n_prototypes_ == k
    np.testing.assert_allclose(biased_model.prototype_inputs_[nearest], QUERY, atol=1e-9)  # through the scaled memory
    np.testing.assert_allclose(biased_model.prototype_outputs_[nearest], truth, atol=1e-9)
    np.testing.assert_allclose(biased_model.prototype_inputs_[others], kept_inputs, rtol=1e-12, atol=1e-9)  # the rest unchanged


def test_off_changes_nothing(biased_model: ForwardModel) -> None:
    inputs = biased_model.prototype_inputs_.copy()
    truth = PinholeMotionModel(TRUE_FOCAL).predict(QUERY[None, :])[0]
    learner = LifelongLearner(biased_model, mode="off")
    assert learner.observe(_result(CentringStatus.CENTRED, QUERY, truth)).size == 0
    np.testing.assert_array_equal(biased_model.prototype_inputs_, inputs)
    assert learner.n_observed == 1 and learner.n_learned == 0


def _features(xy: FloatArray, descriptors: npt.NDArray[np.float32]) -> Features:
    n = xy.shape[0]
    return Features(xy=xy, descriptors=descriptors, sizes=np.full(n, 3.0), angles=np.zeros(n), image_size=SIZE)


def test_all_vectors_of_the_saccade_with_the_target_once(biased_model: ForwardModel) -> None:
    rng = np.random.default_rng(1)
    n = 30
    descriptors = rng.uniform(0, 255, (n, 128)).astype(np.float32)
    left0 = rng.uniform([40, 40], [600, 440], (n, 2))
    shift = np.array([-25.0, 12.0])
    perm = rng.permutation(n)  # feature order differs after the saccade
    s0, s1 = HeadState(5.0, -3.0), HeadState(8.0, -4.5)
    before = StereoFeatures(_features(left0, descriptors), _features(left0 - [9.0, 0.0], descriptors), s0)
    after = StereoFeatures(_features((left0 + shift)[perm], descriptors[perm]), _features((left0 - [9.0, 0.0] + shift)[perm], descriptors[perm]), s1)
    centre = np.array([(SIZE[0] - 1) / 2, (SIZE[1] - 1) / 2])
    query = np.r_[s0.as_array(), s1.as_array(), left0[4] - centre, left0[4] - [9.0, 0.0] - centre]
    outcome = np.r_[query[4:6] + shift, query[6:8] + shift]
    result = _result(CentringStatus.CENTRED, query, outcome)
    a, u = observations(result, before, after, use_all_vectors=True)
    assert a.shape == (n, 8) and u.shape == (n, 4)
    np.testing.assert_allclose(a[0], query)
    np.testing.assert_allclose(u[0], outcome)
    np.testing.assert_allclose(u - a[:, 4:8], np.tile(np.r_[shift, shift], (n, 1)))  # every vector moved by the shift
    np.testing.assert_array_equal(a[:, 0:4], np.tile(query[0:4], (n, 1)))  # measured states of the result
    assert np.unique(a[:, 4:6].round(6), axis=0).shape[0] == n  # the target's vector appears once
    k = biased_model.n_prototypes_
    learner = LifelongLearner(biased_model, mode="append", use_all_vectors=True)
    assert learner.observe(result, before, after).size == n
    assert biased_model.n_prototypes_ == k + n and learner.n_vectors == n
    with pytest.raises(ValueError, match="needs the stereo features before and after"):
        observations(result, use_all_vectors=True)


def test_with_a_head_geometry_the_memory_holds_residuals() -> None:
    """A model on a fitted geometry stores what the geometry leaves unexplained; its prediction follows the observation."""
    inputs, outputs = _pinhole_vectors(200, 400.0, 4)
    model = ForwardModel(n_prototypes=2000, geometry="fit", local_model="average", random_state=0).fit(inputs, outputs)
    assert model.geometry_ is not None
    truth = PinholeMotionModel(TRUE_FOCAL).predict(QUERY[None, :])[0]
    before = float(np.abs(model.predict(QUERY[None, :])[0] - truth).max())
    assert before > 1.0
    k = model.n_prototypes_
    learner = LifelongLearner(model, mode="append")
    learner.observe(_result(CentringStatus.CENTRED, QUERY, truth))
    residual = truth - model.geometry_.predict(QUERY[None, :])[0]
    np.testing.assert_allclose(model.prototype_outputs_[k], residual)
    assert float(np.abs(model.predict(QUERY[None, :])[0] - truth).max()) < before


def test_bad_arguments() -> None:
    model = ForwardModel(n_prototypes=0, geometry="none").fit(*_pinhole_vectors(5, TRUE_FOCAL, 2))
    with pytest.raises(ValueError, match="mode must be one of .* got 'sometimes'"):
        LifelongLearner(model, mode="sometimes")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="add_prototypes"):
        LifelongLearner(object())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="CentringResult"):
        observations("result")  # type: ignore[arg-type]


def test_a_target_that_moved_on_its_own_is_not_learned(biased_model: ForwardModel) -> None:
    """A re-detected target farther from the model's prediction than the bound (it walked off, or a mismatch) adds nothing;
    one within it is learned."""
    predicted = biased_model.predict(QUERY[None, :])[0]
    k = biased_model.n_prototypes_
    learner = LifelongLearner(biased_model, mode="append", max_surprise_px=5.0)
    walked = predicted + np.array([30.0, -4.0, 30.0, -4.0])  # carried 30 px to the right during the saccade
    assert learner.observe(_result(CentringStatus.CENTRED, QUERY, walked)).size == 0
    assert biased_model.n_prototypes_ == k and learner.n_surprising == 1 and learner.n_learned == 0
    assert learner.observe(_result(CentringStatus.CENTRED, QUERY, predicted + 2.0)).size == 1
    assert biased_model.n_prototypes_ == k + 1 and learner.n_surprising == 1
    with pytest.raises(ValueError, match="max_surprise_px"):
        LifelongLearner(biased_model, max_surprise_px=0.0)


def test_with_all_vectors_those_the_saccade_does_not_explain_are_left_out(biased_model: ForwardModel) -> None:
    """A group of matched features that moved by another shift than the view (a person walking) is not learned."""
    rng = np.random.default_rng(2)
    n, movers = 60, 15
    descriptors = rng.uniform(0, 255, (n, 128)).astype(np.float32)
    left0 = rng.uniform([40, 40], [600, 440], (n, 2))
    shift = np.tile([-25.0, 12.0], (n, 1))
    shift[-movers:] += [40.0, 5.0]  # the last ones walked 40 px right while the head turned
    s0, s1 = HeadState(5.0, -3.0), HeadState(8.0, -4.5)
    before = StereoFeatures(_features(left0, descriptors), _features(left0 - [9.0, 0.0], descriptors), s0)
    after = StereoFeatures(_features(left0 + shift, descriptors), _features(left0 - [9.0, 0.0] + shift, descriptors), s1)
    centre = np.array([(SIZE[0] - 1) / 2, (SIZE[1] - 1) / 2])
    query = np.r_[s0.as_array(), s1.as_array(), left0[0] - centre, left0[0] - [9.0, 0.0] - centre]
    outcome = np.r_[query[4:6] + shift[0], query[6:8] + shift[0]]
    a, u = observations(_result(CentringStatus.CENTRED, query, outcome), before, after, use_all_vectors=True)
    assert a.shape == (n - movers, 8)  # the target once, the static features, none of the walkers
    np.testing.assert_allclose(u - a[:, 4:8], np.tile(np.r_[shift[0], shift[0]], (n - movers, 1)))
