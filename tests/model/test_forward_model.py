"""Forward model (LWR over K-means prototypes): exactness, accuracy against baselines, equivalence, robustness, files."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from motion_model import synthetic_samples

from saccade_model import model_selection
from saccade_model.forward_model import FORMAT_VERSION, ForwardModel, ModelFileError, NotFittedError
from saccade_model.head_geometry import HeadGeometry


def _inputs(n: int, rng: np.random.Generator) -> np.ndarray:
    """Inputs spread like real ones: states in degrees, pixels in centred px."""
    states = rng.uniform([-90, -47, -90, -47], [90, 31, 90, 31], (n, 4))
    pixels = rng.uniform([-320, -240, -320, -240], [320, 240, 320, 240], (n, 4))
    return np.hstack([states, pixels])


@pytest.fixture(scope="module")
def motion() -> dict[str, np.ndarray]:
    a, u, _, _ = synthetic_samples(120, per_saccade=100, random_state=11)
    aq, uq, _, _ = synthetic_samples(20, per_saccade=100, random_state=12)
    return {"a": a, "u": u, "aq": aq, "uq": uq}


def _rms(p: np.ndarray, u: np.ndarray) -> float:
    return float(np.sqrt(np.mean((p - u) ** 2)))


@pytest.mark.parametrize("input_space", ["paper", "motion"])
@pytest.mark.parametrize("standardize", [False, True])
def test_affine_model_reproduces_an_affine_map_exactly(standardize: bool, input_space: str) -> None:
    rng = np.random.default_rng(0)
    c, b = rng.normal(0, 0.5, (4, 8)), rng.normal(0, 20, 4)
    a = _inputs(3000, rng)
    u = a @ c.T + b
    # K-means centres of samples of an affine map lie on the map, so the fit is exact up to the ridge bias
    model = ForwardModel(
        geometry="none",
        n_prototypes=800,
        standardize=standardize,
        ridge=1e-12,
        input_space=input_space,  # type: ignore[arg-type]
        random_state=1,
    ).fit(a, u)
    queries = _inputs(500, rng) * 0.8  # inside the data
    np.testing.assert_allclose(model.predict(queries), queries @ c.T + b, rtol=0, atol=1e-6)
    # the default ridge biases the fit by a negligible amount (well below the 0.01 px step of interest)
    default_ridge = ForwardModel(
        geometry="none",
        n_prototypes=800,
        standardize=standardize,
        input_space=input_space,  # type: ignore[arg-type]
        random_state=1,
    ).fit(a, u)
    np.testing.assert_allclose(default_ridge.predict(queries), queries @ c.T + b, rtol=0, atol=1e-2)
    # the paper's offset-free linear model reproduces a linear map; the weighted average does not
    linear = ForwardModel(geometry="none", n_prototypes=0, local_model="linear", ridge=1e-12, input_space=input_space).fit(a, a @ c.T)  # type: ignore[arg-type]
    np.testing.assert_allclose(linear.predict(queries), queries @ c.T, rtol=1e-7, atol=1e-6)
    average = ForwardModel(geometry="none", n_prototypes=0, local_model="average").fit(a, u)
    assert _rms(average.predict(queries), queries @ c.T + b) > 1.0


def test_beats_weighted_average_and_no_motion_on_a_nonlinear_motion_field(motion: dict[str, np.ndarray]) -> None:
    fit = {
        m: ForwardModel(geometry="none", n_prototypes=4000, local_model=m, random_state=0).fit(motion["a"], motion["u"])  # type: ignore[arg-type]
        for m in ("affine", "linear", "average")
    }
    rms = {m: _rms(model.predict(motion["aq"]), motion["uq"]) for m, model in fit.items()}
    no_motion = _rms(motion["aq"][:, 4:], motion["uq"])
    assert rms["affine"] < 0.5 * rms["average"], rms
    assert rms["affine"] < 0.2 * no_motion, (rms, no_motion)
    assert rms["linear"] < 0.5 * rms["average"], rms
    train = _rms(fit["affine"].predict(motion["a"][:2000]), motion["u"][:2000])
    assert train < rms["affine"]


@pytest.mark.parametrize("local_model", ["affine", "linear", "average"])
@pytest.mark.parametrize(("n_neighbours", "standardize", "ridge"), [(40, False, 1e-8), (40, True, 1e-8), (5, True, 1e-6)])
def test_batched_equals_per_query_loop(motion: dict[str, np.ndarray], local_model: str, n_neighbours: int, standardize: bool, ridge: float) -> None:
    model = ForwardModel(
        geometry="none",
        n_prototypes=3000,
        n_neighbours=n_neighbours,
        local_model=local_model,
        standardize=standardize,  # type: ignore[arg-type]
        ridge=ridge,
        chunk_size=97,
        random_state=2,
    ).fit(motion["a"], motion["u"])
    queries = motion["aq"][:600]
    batched, loop = model.predict(queries), model._predict_reference(queries)
    # agreement to 1e-9 relative to the output scale (~300 px). Neighbourhoods whose states barely vary, and
    # D = 5 < 9 unknowns, are ridge-conditioned (cond ~ 1/ridge): that bounds the digits two solvers share
    np.testing.assert_allclose(batched, loop, rtol=0, atol=1e-9 * np.abs(loop).max())
    model.n_jobs = 1
    np.testing.assert_array_equal(model.predict(queries), batched)


def test_degenerate_neighbourhoods_give_finite_predictions() -> None:
    rng = np.random.default_rng(3)
    x0, u0 = _inputs(1, rng), rng.normal(0, 50, (1, 4))
    # all prototypes identical (and the query on them: zero distances, sigma = 0)
    same = ForwardModel(geometry="none", n_prototypes=0).fit(np.repeat(x0, 50, 0), np.repeat(u0, 50, 0))
    for query in (x0, x0 + 3.0):
        np.testing.assert_allclose(same.predict(query), u0, atol=1e-6)
    # collinear prototypes, with D < 9 and D = 1
    t = np.linspace(-1, 1, 60)[:, None]
    line_a, line_u = x0 + t * rng.normal(size=(1, 8)) * 10, u0 + t * 5.0
    for d in (1, 4, 40):
        for m in ("affine", "linear", "average"):
            model = ForwardModel(geometry="none", n_prototypes=0, n_neighbours=d, local_model=m).fit(line_a, line_u)  # type: ignore[arg-type]
            out = model.predict(np.vstack([line_a[::7], _inputs(5, rng)]))
            assert np.all(np.isfinite(out)), (d, m)
    # a query coinciding with half of its neighbourhood: weight only there
    a = np.vstack([np.repeat(x0, 25, 0), _inputs(200, rng)])
    u = np.vstack([np.repeat(u0, 25, 0), rng.normal(0, 50, (200, 4))])
    np.testing.assert_allclose(ForwardModel(geometry="none", n_prototypes=0).fit(a, u).predict(x0), u0, atol=1e-6)
    # tiny kernel scale: every weight but the nearest underflows, still finite
    tiny = ForwardModel(geometry="none", n_prototypes=0, kernel_scale=1e-3).fit(a, u)
    assert np.all(np.isfinite(tiny.predict(_inputs(20, rng))))


def test_k_larger_than_n_and_bad_shapes_are_clear_errors() -> None:
    rng = np.random.default_rng(4)
    a, u = _inputs(30, rng), rng.normal(size=(30, 4))
    with pytest.raises(ValueError, match=r"n_prototypes=31 exceeds the 30 samples"):
        ForwardModel(geometry="none", n_prototypes=31).fit(a, u)
    with pytest.raises(NotFittedError, match="not fitted"):
        ForwardModel().predict(a)
    model = ForwardModel(geometry="none", n_prototypes=0).fit(a, u)
    with pytest.raises(ValueError, match=r"inputs must have shape \(n, 8\), got \(5, 7\)"):
        model.predict(np.zeros((5, 7)))
    with pytest.raises(ValueError, match=r"shape \(n, 8\), got \(8,\)"):
        model.predict(np.zeros(8))
    bad = a[:4].copy()
    bad[2, 3] = np.nan
    with pytest.raises(ValueError, match=r"inputs must be finite; 1 entries of \(4, 8\) are NaN or inf \(first in row 2\)"):
        model.predict(bad)
    with pytest.raises(ValueError, match=r"\(30, 8\) and outputs \(29, 4\)"):
        ForwardModel(geometry="none", n_prototypes=0).fit(a, u[:29])
    for kwargs in ({"n_neighbours": 0}, {"kernel_scale": -1.0}, {"ridge": 0.0}, {"local_model": "cubic"}, {"n_jobs": 0}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            ForwardModel(geometry="none", **kwargs)  # type: ignore[arg-type]
    assert model.predict(np.zeros((0, 8))).shape == (0, 4)


def test_standardize_makes_predictions_independent_of_input_units(motion: dict[str, np.ndarray]) -> None:
    a, u, q = motion["a"][:3000], motion["u"][:3000], motion["aq"][:300]
    units = np.array([1.0, 1.0, 1.0, 1.0, 100.0, 100.0, 0.01, 0.01])  # pixels of one camera in "centipixels" etc.
    for standardize, same in ((True, True), (False, False)):
        # per-coordinate units are a property of the paper's raw metric (the motion metric mixes coordinates)
        base = ForwardModel(geometry="none", n_prototypes=0, standardize=standardize, input_space="paper").fit(a, u).predict(q)
        scaled = ForwardModel(geometry="none", n_prototypes=0, standardize=standardize, input_space="paper").fit(a * units, u).predict(q * units)
        assert np.allclose(base, scaled, atol=1e-6) == same
    model = ForwardModel(geometry="none", n_prototypes=0, standardize=True).fit(a, u)  # scale_: std of the metric-space joint vectors
    np.testing.assert_allclose(model.scale_, np.hstack([a @ model.metric_.T, u]).std(axis=0))


def test_add_prototypes_append_and_replace() -> None:
    rng = np.random.default_rng(5)
    a, u = _inputs(400, rng), rng.normal(0, 30, (400, 4))
    model = ForwardModel(geometry="none", n_prototypes=0, n_neighbours=1).fit(a, u)
    new_a = _inputs(30, rng)
    new_u = rng.normal(0, 30, (30, 4))
    before = np.abs(model.predict(new_a) - new_u).mean()
    slots = model.add_prototypes(new_a, new_u)
    np.testing.assert_array_equal(slots, np.arange(400, 430))
    assert model.n_prototypes_ == 430 and model.tree_.n == 430
    np.testing.assert_array_equal(model.prototype_inputs_[400:], new_a)
    assert before > 1.0
    np.testing.assert_allclose(model.predict(new_a), new_u, atol=1e-9)  # the new observations are nearest there

    model = ForwardModel(geometry="none", n_prototypes=0, input_space="paper").fit(a, u)  # similarity in the raw joint space
    memory = np.hstack([a, u]).copy()
    near = np.hstack([a[7], u[7]])
    obs = np.vstack([near + 0.5, near + 0.6, np.hstack([_inputs(300, rng), rng.normal(0, 30, (300, 4))])])
    slots = model.add_prototypes(obs[:, :8], obs[:, 8:], mode="replace")
    expected = []
    for row in obs:  # sequential brute-force reference
        k = int(np.argmin(np.sum((memory - row) ** 2, axis=1)))
        memory[k] = row
        expected.append(k)
    np.testing.assert_array_equal(slots, expected)
    assert slots[0] == slots[1] == 7  # the second near-duplicate replaced the first
    np.testing.assert_array_equal(np.hstack([model.prototype_inputs_, model.prototype_outputs_]), memory)
    assert model.n_prototypes_ == 400
    with pytest.raises(ValueError, match="mode"):
        model.add_prototypes(obs[:1, :8], obs[:1, 8:], mode="merge")  # type: ignore[arg-type]


def test_save_load_round_trip(tmp_path: Path, motion: dict[str, np.ndarray]) -> None:
    model = ForwardModel(geometry="none", n_prototypes=1000, n_neighbours=30, kernel_scale=0.8, standardize=True, random_state=7)
    model.fit(motion["a"], motion["u"])
    path = model.save(tmp_path / "model.npz")
    loaded = ForwardModel.load(path)
    assert loaded.get_params() == model.get_params()
    np.testing.assert_array_equal(loaded.predict(motion["aq"]), model.predict(motion["aq"]))
    assert loaded.kmeans_ is None and model.kmeans_ is not None and not list(tmp_path.glob(".*.tmp"))


def test_corrupt_or_foreign_model_files_are_clear_errors(tmp_path: Path) -> None:
    rng = np.random.default_rng(6)
    model = ForwardModel(geometry="none", n_prototypes=0).fit(_inputs(50, rng), rng.normal(size=(50, 4)))
    good = model.save(tmp_path / "good.npz").read_bytes()
    cases = {
        "garbage.npz": b"this is not a zip file",
        "truncated.npz": good[: len(good) // 2],
        "empty.npz": b"",
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(ModelFileError, match=rf"{name}: cannot read"):
            ForwardModel.load(tmp_path / name)
    flipped = bytearray(good)
    member = zipfile.ZipFile(tmp_path / "good.npz").getinfo("prototype_inputs.npy")
    flipped[member.header_offset + 30 + len(member.filename) + member.extra.__len__() + 200] ^= 0xFF  # inside the data
    (tmp_path / "flipped.npz").write_bytes(bytes(flipped))
    with pytest.raises(ModelFileError, match=r"flipped\.npz: cannot read"):
        ForwardModel.load(tmp_path / "flipped.npz")
    np.savez(tmp_path / "foreign.npz", weights=np.zeros(3))
    with pytest.raises(ModelFileError, match="not a forward-model file"):
        ForwardModel.load(tmp_path / "foreign.npz")
    with np.load(tmp_path / "good.npz") as archive:
        contents = dict(archive)
    np.savez(tmp_path / "future.npz", **{**contents, "format_version": np.array(FORMAT_VERSION + 1)})
    with pytest.raises(ModelFileError, match=f"version {FORMAT_VERSION + 1}, this reader supports 2 and {FORMAT_VERSION}"):
        ForwardModel.load(tmp_path / "future.npz")
    np.savez(tmp_path / "shapes.npz", **{**contents, "prototype_outputs": np.zeros((49, 4))})
    with pytest.raises(ModelFileError, match=r"'prototype_outputs' must be numbers of shape \(50, 4\), got float64 of shape \(49, 4\)"):
        ForwardModel.load(tmp_path / "shapes.npz")
    # foreign contents under the right names: refused with the reason, never a TypeError
    damaged = {
        "gain.npz": ({"gain": np.zeros(3)}, r"'gain' must be a positive number, got float64 of shape \(3,\)"),
        "strings.npz": ({"prototype_inputs": np.array([["a"] * 8] * 50)}, r"'prototype_inputs' must be numbers"),
        "params.npz": ({"params": np.array("[1, 2]")}, r"invalid hyper-parameters: the hyper-parameters are a list"),
        "format.npz": ({"format": np.zeros(2)}, r"'format' must be a text scalar"),
        "geometry.npz": ({"geometry": np.zeros(7)}, r"invalid head geometry"),
    }
    for name, (change, message) in damaged.items():
        np.savez(tmp_path / name, **{**contents, **change})
        with pytest.raises(ModelFileError, match=message):
            ForwardModel.load(tmp_path / name)
    np.save(tmp_path / "plain.npy", np.zeros((3, 3)))
    with pytest.raises(ModelFileError, match=r"plain\.npy: not a forward-model file \(a single array"):
        ForwardModel.load(tmp_path / "plain.npy")
    with pytest.raises(ModelFileError, match=r"missing\.npz: cannot read"):
        ForwardModel.load(tmp_path / "missing.npz")


def test_the_model_chooses_the_geometry_on_held_out_saccades_when_the_data_come_from_a_head(motion: dict[str, np.ndarray]) -> None:
    """Motion vectors of a stereo pan-tilt head: the fitted geometry wins on held-out saccades, and extrapolates."""
    model = ForwardModel(n_prototypes=3000, random_state=0).fit(motion["a"], motion["u"])
    assert model.geometry_ is not None and set(model.selection_) == {"geometry + affine", "geometry + average", "affine"}
    assert min(model.selection_, key=model.selection_.get) == f"geometry + {model.local_model_}"
    paper = ForwardModel(geometry="none", n_prototypes=3000, random_state=0).fit(motion["a"], motion["u"])
    assert _rms(model.predict(motion["aq"]), motion["uq"]) < 0.5 * _rms(paper.predict(motion["aq"]), motion["uq"])
    assert model.pixels_per_degree == pytest.approx(model.geometry_.focal_px * np.pi / 180)
    # far from every training input the model says so
    far = motion["aq"][:50].copy()
    far[:, 2:4] = far[:, 0:2] + 60.0  # gaze shifts of 60 deg: beyond any exploratory saccade
    assert np.median(model.novelty(far)) > 3.0 * np.median(model.novelty(motion["aq"][:500]))


def test_without_head_motion_there_is_no_geometry_to_choose() -> None:
    rng = np.random.default_rng(8)
    a, u = _inputs(1000, rng), rng.normal(0, 50, (1000, 4))  # outputs unrelated to the inputs
    model = ForwardModel(n_prototypes=0, random_state=0).fit(a, u)
    assert model.geometry_ is None or model.selection_["affine"] <= min(model.selection_.values())
    with pytest.raises(ValueError, match="cannot fit the head geometry"):
        pan_only = a.copy()
        pan_only[:, 3] = pan_only[:, 1]
        ForwardModel(n_prototypes=0, geometry="fit").fit(pan_only, u)


def test_save_load_keeps_the_geometry_and_reads_format_2(tmp_path: Path, motion: dict[str, np.ndarray]) -> None:
    model = ForwardModel(n_prototypes=1000, geometry="fit", local_model="average", random_state=3).fit(motion["a"], motion["u"])
    loaded = ForwardModel.load(model.save(tmp_path / "geometry.npz"))
    assert loaded.geometry_ is not None and loaded.local_model_ == "average"
    np.testing.assert_array_equal(loaded.predict(motion["aq"]), model.predict(motion["aq"]))
    np.testing.assert_array_equal(loaded.novelty(motion["aq"][:20]), model.novelty(motion["aq"][:20]))
    # a file of format 2 (before the geometry): the paper's model with its local model
    paper = ForwardModel(n_prototypes=500, geometry="none", local_model="linear", random_state=3).fit(motion["a"], motion["u"])
    with np.load(paper.save(tmp_path / "paper.npz")) as archive:
        contents = {k: archive[k] for k in archive.files if k not in ("fitted", "novelty_scale", "shift_range")}
    params = json.loads(str(contents["params"]))
    for key in ("geometry", "validation_fraction"):
        params.pop(key)
    np.savez(tmp_path / "v2.npz", **{**contents, "format_version": np.array(2), "params": np.array(json.dumps(params))})
    old = ForwardModel.load(tmp_path / "v2.npz")
    assert old.geometry_ is None and old.local_model_ == "linear"
    np.testing.assert_array_equal(old.predict(motion["aq"][:50]), paper.predict(motion["aq"][:50]))


def test_a_geometry_refit_that_goes_astray_is_not_kept(motion: dict[str, np.ndarray], monkeypatch: pytest.MonkeyPatch) -> None:
    """The choice is made on held-out saccades with a geometry fitted on the rest; the refit on all the data is
    kept only if it predicts them about as well (a fit can land in a wrong basin: that must not reach a user)."""
    fits: list[object] = []
    real = model_selection.fit_geometry

    def second_goes_astray(self: ForwardModel, a: np.ndarray, u: np.ndarray, start: HeadGeometry | None = None) -> object:
        assert start is (fits[0] if fits else None)  # the refit starts from the validated geometry
        geometry = real(self, a, u, start)
        fits.append(geometry)
        if len(fits) == 2:
            geometry.params_ = geometry.params_.copy()
            geometry.params_[0] *= 1.3  # a focal length 30 % off
        return geometry

    monkeypatch.setattr(model_selection, "fit_geometry", second_goes_astray)
    model = ForwardModel(n_prototypes=2000, random_state=0).fit(motion["a"], motion["u"])
    assert len(fits) == 2 and model.geometry_ is fits[0]
    assert any("kept that one" in p for p in model.selection_problems_)
    assert _rms(model.predict(motion["aq"]), motion["uq"]) < 1.0


def test_a_large_sample_set_is_thinned_to_max_samples_and_predicts_as_well(motion: dict[str, np.ndarray]) -> None:
    a, u, aq, uq = motion["a"], motion["u"], motion["aq"], motion["uq"]
    params = {"n_prototypes": 400, "geometry": "none", "local_model": "affine", "random_state": 5}
    full = ForwardModel(max_samples=0, **params).fit(a, u)
    thinned = ForwardModel(max_samples=1600, **params).fit(a, u)
    assert (full.n_samples_seen_, full.n_samples_used_) == (a.shape[0], a.shape[0])
    assert (thinned.n_samples_seen_, thinned.n_samples_used_) == (a.shape[0], 1600)
    assert thinned.kmeans_ is not None and "N = 1600" in thinned.kmeans_.message
    again = ForwardModel(max_samples=1600, **params).fit(a, u)
    np.testing.assert_array_equal(again.prototype_inputs_, thinned.prototype_inputs_)  # the draw follows random_state
    assert _rms(thinned.predict(aq), uq) < 1.25 * _rms(full.predict(aq), uq)
    with pytest.raises(ValueError, match=r"max_samples must be an integer >= 0, got -1"):
        ForwardModel(max_samples=-1)
