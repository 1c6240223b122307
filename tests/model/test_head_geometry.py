"""The self-calibrated head geometry: it contains the simulator's physics, fits it from motion vectors alone, and
extrapolates to nearer scenes and to a rig we never tuned for."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from truth_vectors import rig_parameters, truth_vectors

from saccade_model import geometry_kernel as kernel
from saccade_model.head_geometry import PARAMETER_NAMES, HeadGeometry
from saccade_sim.rig import load_rig

WIDE = str(Path(__file__).parent.parent / "data" / "rigs" / "wide_baseline_752.yaml")


def _rms(model: HeadGeometry, a: np.ndarray, u: np.ndarray) -> float:
    return float(np.sqrt(np.mean((model.predict(a) - u) ** 2)))


def test_the_model_family_contains_the_simulated_head_exactly() -> None:
    """With the rig's true parameters the model reproduces the ground truth to round-off, near and far, on two rigs."""
    for rig, scene in (("bumblebee_ptu_d46", "lab"), ("bumblebee_ptu_d46", "lab_near"), (WIDE, "lab_near")):
        model = load_rig(rig)
        geometry = HeadGeometry.from_params(rig_parameters(model), pan_sign=-1.0, tilt_sign=1.0, r2_max=[4.0, 4.0])
        a, u = truth_vectors(rig, scene, 30, seed=1)
        assert a.shape[0] > 500
        assert np.max(np.abs(geometry.predict(a) - u)) < 1e-6, rig
        # the parallax is real: at infinity (no depth) the same model misses by pixels
        far = geometry._predict(geometry.params_, a, parallax=False)
        assert np.sqrt(np.mean((far - u) ** 2)) > 1.0


@pytest.mark.parametrize("rig", ["bumblebee_ptu_d46", WIDE])
def test_fitted_from_noisy_vectors_it_extrapolates_to_a_near_scene(rig: str) -> None:
    """Fitted on noisy vectors of the far scene only, it predicts the near scene within a fraction of a pixel."""
    a, u = truth_vectors(rig, "lab", 120, noise_px=0.3, seed=2)
    near_a, near_u = truth_vectors(rig, "lab_near", 40, seed=3)
    geometry = HeadGeometry(max_samples=3000, random_state=0).fit(a, u)
    result = geometry.fit_result_
    assert result.success and result.n_samples == min(3000, a.shape[0]) and result.nfev > 0
    assert 4 <= result.nit <= 4 * 3  # one fit per stage at least, and at most its trimming rounds more
    assert 0.3 < result.rms_px < 0.6  # the noise level (0.3 px per coordinate, before and after)
    assert _rms(geometry, near_a, near_u) < 0.5
    truth = load_rig(rig)
    focal = np.mean([c.intrinsics.fx for c in truth.cameras] + [c.intrinsics.fy for c in truth.cameras])
    assert geometry.focal_px == pytest.approx(focal, rel=0.01)
    assert (geometry.pan_sign_, geometry.tilt_sign_) == (-1.0, 1.0)  # positive pan moves features right (REP 103)


@pytest.mark.parametrize("rig", ["bumblebee_ptu_d46", WIDE])
def test_vectors_no_head_explains_stop_the_fit_after_its_first_stage(rig: str) -> None:
    """After-positions shuffled among the vectors (a matcher's garbage): refused by the first stage, which a head's
    own vectors pass with a median error of a few percent of the focal length, near scene and far."""
    a, u = truth_vectors(rig, "lab_near", 30, noise_px=0.3, seed=6)
    shuffled = u[np.random.default_rng(7).permutation(u.shape[0])]
    geometry = HeadGeometry(max_samples=2000, random_state=0)
    with pytest.raises(ValueError, match=r"no head geometry explains the motion vectors: the first stage's fit leaves a median error of [0-9.]+ px"):
        geometry.fit(a, shuffled)
    assert not hasattr(geometry, "params_")
    assert geometry.fit(a, u).fit_result_.success  # the same vectors in their order: fitted
    with pytest.raises(ValueError, match=r"max_first_stage_error must be > 0, got -0.1"):
        HeadGeometry(max_first_stage_error=-0.1)


def test_a_fit_started_from_a_fitted_geometry_runs_the_last_stage_only_and_lands_where_the_full_fit_does() -> None:
    a, u = truth_vectors("bumblebee_ptu_d46", "lab_near", 60, noise_px=0.3, seed=8)
    part = HeadGeometry(max_samples=2000, random_state=0).fit(a[: a.shape[0] // 2], u[: u.shape[0] // 2])
    full = HeadGeometry(max_samples=2000, random_state=0).fit(a, u)
    started = HeadGeometry(max_samples=2000, random_state=0).fit(a, u, start=part)
    assert started.fit_result_.success and started.fit_result_.nit <= started.trim_rounds + 1 < full.fit_result_.nit
    assert started.fit_result_.nfev < full.fit_result_.nfev and (started.pan_sign_, started.tilt_sign_) == (part.pan_sign_, part.tilt_sign_)
    assert np.sqrt(np.mean((started.predict(a) - full.predict(a)) ** 2)) < 0.05  # px: the same minimum
    with pytest.raises(ValueError, match="start must be a fitted HeadGeometry"):
        HeadGeometry().fit(a, u, start=HeadGeometry())


def test_false_matches_do_not_pull_the_fit_and_are_flagged() -> None:
    a, u = truth_vectors("bumblebee_ptu_d46", "lab", 100, noise_px=0.2, seed=4)
    rng = np.random.default_rng(5)
    bad = rng.choice(a.shape[0], a.shape[0] // 20, replace=False)
    u_bad = u.copy()
    u_bad[bad] += rng.uniform(-150, 150, (bad.size, 4))  # 5 % gross false matches
    geometry = HeadGeometry(max_samples=3000, random_state=0).fit(a, u_bad)
    good = np.setdiff1d(np.arange(a.shape[0]), bad)
    assert _rms(geometry, a[good], u[good]) < 0.4
    flagged = ~geometry.inliers(a, u_bad)
    assert np.mean(flagged[bad]) > 0.97 and np.mean(flagged[good]) < 0.01
    assert geometry.fit_result_.n_inliers < geometry.fit_result_.n_samples


def test_far_outside_the_data_the_lens_never_folds_a_ray_back_into_the_image() -> None:
    """Beyond the radius the data reached, the distorted radius keeps growing (no spurious minima for the search)."""
    params = rig_parameters(load_rig("bumblebee_ptu_d46"))
    params[PARAMETER_NAMES.index("left_k1")] = -0.6  # a polynomial that folds over at about 45 deg
    geometry = HeadGeometry.from_params(params, -1.0, 1.0, r2_max=[0.5, 0.5])
    g = geometry._packed(geometry.params_)
    angles = np.radians(np.linspace(0.0, 85.0, 200))
    pixels = np.array([kernel.project(g, 0, math.tan(angle), 0.0, 1.0) for angle in angles])
    radius = np.hypot(*(pixels - geometry.params_[[PARAMETER_NAMES.index("left_cx"), PARAMETER_NAMES.index("left_cy")]]).T)
    assert np.all(np.diff(radius) > 0)


def test_state_round_trip_and_validation() -> None:
    a, u = truth_vectors("bumblebee_ptu_d46", "lab", 40, noise_px=0.2, seed=6)
    geometry = HeadGeometry(max_samples=1000, random_state=1).fit(a, u)
    again = HeadGeometry.from_state_array(geometry.state_arrays())
    np.testing.assert_array_equal(again.predict(a), geometry.predict(a))
    assert set(geometry.parameters()) == set(PARAMETER_NAMES)
    with pytest.raises(ValueError, match="shape"):
        HeadGeometry.from_state_array(np.zeros(5))
    with pytest.raises(ValueError, match="left_fx must be positive"):
        HeadGeometry.from_params(np.zeros(len(PARAMETER_NAMES)), -1.0, 1.0, [1.0, 1.0])
    with pytest.raises(ValueError, match="at least 50"):
        HeadGeometry().fit(a[:10], u[:10])
    with pytest.raises(ValueError, match="no tilt motion"):
        pan_only = a.copy()
        pan_only[:, 3] = pan_only[:, 1]
        HeadGeometry().fit(pan_only, u)
    with pytest.raises(ValueError, match="max_samples"):
        HeadGeometry(max_samples=3)
    with pytest.raises(ValueError, match="not fitted"):
        HeadGeometry().predict(a)


def test_a_live_exploration_that_misled_a_one_step_fit_is_fitted() -> None:
    """The training part of the first 36 saccades of a live graph's exploration (its first saccades small, the
    learned box still growing), with the seed the learner used: a two-stage fit ended in a wrong basin on
    exactly this (held-out RMS 6.8 px after 350 s)."""
    data = np.load(Path(__file__).parent.parent / "data" / "live_exploration_subset.npz")
    geometry = HeadGeometry(random_state=int(data["seed"])).fit(data["inputs"], data["outputs"])
    assert _rms(geometry, data["held_inputs"], data["held_outputs"]) < 0.5
    assert geometry.fit_result_.nfev < 1500
