"""The forward model of feature motion: prototypes plus locally weighted regression (paper sec. 4.1, eqs. 6-10).

Inputs ``a = (s(t), s(t+1), p_l(t), p_r(t))`` (8-D: degrees, then centred pixels), outputs
``u = (p_l(t+1), p_r(t+1))`` (4-D, centred pixels). :meth:`ForwardModel.fit` picks prototypes by
K-means in the 12-D joint space (:mod:`saccade_model.prototypes`) and arranges their inputs in a
kd-tree. :meth:`ForwardModel.predict` answers a batch of queries: the ``D`` nearest prototypes of
each query, Gaussian weights ``w_d = exp(-0.5 ||a_d - a||^2 / sigma^2)`` with
``sigma = r * mean of the D/2 nearest distances`` (eqs. 7-8), then one of three local models:

* ``"affine"`` (default): weighted least squares of ``u_d ≈ b + C (a_d - a)``; the prediction is ``b``;
* ``"linear"``: the paper's ``u_d ≈ C a_d`` (4x8 ``C``, no offset, eq. 6), prediction ``C a`` (eq. 9);
* ``"average"``: the weighted mean of the ``u_d`` (eq. 10).

The neighbour metric is a parameter. ``input_space="paper"`` measures distances between the raw
inputs (degrees and pixels side by side, as the paper). ``input_space="motion"`` (the default)
measures them between ``z = (s(t), g (s(t+1) - s(t)), (p_l + p_r) / 2, w (p_l - p_r))``: the gaze
shift weighted by ``g`` pixels per degree, which :meth:`ForwardModel.fit` estimates from the data
(median feature displacement over median gaze shift; no calibration), and the stereo disparity, which
carries the depth and hence the parallax, weighted by ``w``. ``z`` is an invertible linear map of
the inputs, so each local model family is the same; only which prototypes are neighbours, their
weights, and the K-means clusters change.

**Head geometry** (``geometry``). With ``"fit"`` the model first fits a global model of the head's
geometry to the motion vectors (:class:`~saccade_model.head_geometry.HeadGeometry`: cameras,
lens distortion, mounting, axes, self-calibrated from the data) and the prototypes then learn only
what it leaves unexplained: ``u ≈ g(a) + LWR(a)``, the regression run on the residuals
``u - g(a)`` of the vectors the geometry does not flag as outliers. The geometry extrapolates the
way the physics does (to nearer scenes, larger saccades); the prototypes keep the model honest where
the head departs from it, and take the life-long observations. ``"auto"`` (the default) and
``local_model="auto"`` choose among no geometry / geometry with each local model by the error on a
held-out part of the training data (a random fifth of its saccades, ``validation_fraction``), then
refit the choice on all of it; ``selection_`` keeps the scores.

The least-squares systems carry a small relative ridge on ``C`` (``ridge * sum(w)`` in coordinates
scaled by ``sigma``), so degenerate neighbourhoods (identical or collinear prototypes, ``D < 9``,
zero distances) give finite predictions; the offset is never penalised. All queries of a batch are
solved together (``numpy`` batched ``matmul``/``solve`` on chunks, chunks spread over threads).
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from saccade_core.units import pixels_per_degree
from saccade_core.validation import finite_array, integer, number_in_range, one_of, positive_number
from saccade_model.gain import estimate_gain
from saccade_model.head_geometry import HeadGeometry
from saccade_model.local_regression import LOCAL_MODELS, N_INPUTS, N_OUTPUTS, metric_matrix, predict_local, predict_local_reference
from saccade_model.model_files import FORMAT_VERSION, ModelFileError, load_model, save_model
from saccade_model.model_selection import candidates, derived_seed, refit_geometry, select
from saccade_model.prototypes import PrototypeResult, kmeans_prototypes, replace_nearest

if TYPE_CHECKING:
    from saccade_model.fast_predict import FeaturePredictor

__all__ = ["FORMAT_VERSION", "N_INPUTS", "N_OUTPUTS", "ForwardModel", "ModelFileError", "NotFittedError"]

_LOCAL_CHOICES = ("auto", *LOCAL_MODELS)
_GEOMETRIES = ("auto", "fit", "none")
_INPUT_SPACES = ("paper", "motion")
FloatArray = npt.NDArray[np.float64]
LocalModel = Literal["auto", "affine", "linear", "average"]
Geometry = Literal["auto", "fit", "none"]
InputSpace = Literal["paper", "motion"]


class NotFittedError(ValueError, AttributeError):
    """The model has no prototypes yet: call ``fit`` (or ``load`` a model file) first."""


class ForwardModel:
    """Prototype-based locally weighted regression of feature motion (paper eq. 3), on a fitted head geometry.

    Parameters
    ----------
    n_prototypes:
        K-means prototypes ``K`` [16 000]; 0 keeps every training sample. Must not exceed the number of samples.
    n_neighbours:
        Prototypes ``D`` per query [40] (fewer if the model has fewer prototypes).
    kernel_scale:
        ``r`` of eq. 8 [1.0].
    local_model:
        ``"affine"`` (offset plus 4x8 ``C``, centred at the query), ``"linear"`` (the paper's ``C a``),
        ``"average"`` (eq. 10), or ``"auto"`` [default]: chosen on held-out saccades (module docstring).
    standardize:
        Divide each of the 12 joint features by its training standard deviation for K-means and the
        neighbour search (distances, ``sigma``); prototypes are kept in the original units.
    ridge:
        Relative regularisation of ``C`` (> 0), dimensionless.
    input_space:
        ``"motion"`` (default) or ``"paper"``: the neighbour metric (module docstring).
    disparity_weight:
        ``w`` of the ``"motion"`` metric [6.0], dimensionless.
    geometry:
        ``"fit"``: learn the residuals of a fitted :class:`~saccade_model.head_geometry.HeadGeometry`;
        ``"none"``: the paper's model alone; ``"auto"`` [default]: chosen on held-out saccades.
    validation_fraction:
        Share of the training saccades held out to make the ``"auto"`` choices [0.2].
    max_iter, tol, kmeans_method:
        Passed to :func:`saccade_model.prototypes.kmeans_prototypes`.
    max_samples:
        ``fit`` uses at most this many motion vectors, drawn at random [200 000; 0: all of them]. Only
        large sample sets are thinned (beyond about 500 live saccades; the paper's 16 000 prototypes
        came from 31 715 vectors): a 10 000-saccade set (4 M vectors) then trains in well under a
        minute instead of hours of K-means iterations to a fixed assignment, for 16 000 centres that
        millions of vectors would place little better (``bench_learner.py --scale``).
    leafsize:
        kd-tree leaf size (speed only).
    chunk_size, n_jobs:
        Queries per batched solve, and threads for the chunks (-1: all cores) (speed only).
    random_state:
        Seed or ``numpy.random.Generator`` for the K-means start, the geometry's samples and the validation split.

    Fitted attributes: ``prototype_inputs_ (K, 8)``, ``prototype_outputs_ (K, 4)`` (what the prototypes
    predict: the outputs, or their residuals from the geometry), ``scale_ (12,)``, ``metric_ (8, 8)`` and
    ``gain_`` (the neighbour metric ``z = M a``; ``gain_`` in px/deg), ``tree_`` (over ``(M a) / scale_[:8]``
    of the prototypes), ``geometry_`` (the fitted :class:`HeadGeometry` or ``None``), ``local_model_``
    (the local model used), ``selection_`` (validation scores of the ``"auto"`` candidates, px; empty when
    nothing was chosen), ``novelty_scale_`` (see :meth:`novelty`), ``shift_range_ (2,)`` (the largest
    pan/tilt change of the training saccades, 99th percentile, degrees), ``n_features_in_``,
    ``n_outputs_``, ``n_prototypes_``, ``n_samples_seen_`` and ``n_samples_used_`` (motion vectors given to
    the last ``fit`` and kept after ``max_samples``), ``kmeans_`` (the :class:`PrototypeResult` of the last ``fit``;
    ``None`` after ``load``).
    """

    def __init__(
        self,
        n_prototypes: int = 16000,
        n_neighbours: int = 40,
        kernel_scale: float = 1.0,
        local_model: LocalModel = "auto",
        standardize: bool = False,
        ridge: float = 1e-8,
        input_space: InputSpace = "motion",
        disparity_weight: float = 6.0,
        geometry: Geometry = "auto",
        validation_fraction: float = 0.2,
        *,
        max_iter: int = 300,
        tol: float = 0.0,
        max_samples: int = 200_000,
        kmeans_method: Literal["kdtree", "sklearn"] = "kdtree",
        leafsize: int = 32,
        chunk_size: int = 512,
        n_jobs: int = -1,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        self.n_prototypes = n_prototypes
        self.n_neighbours = n_neighbours
        self.kernel_scale = kernel_scale
        self.local_model = local_model
        self.standardize = standardize
        self.ridge = ridge
        self.input_space = input_space
        self.disparity_weight = disparity_weight
        self.geometry = geometry
        self.validation_fraction = validation_fraction
        self.max_iter = max_iter
        self.tol = tol
        self.max_samples = max_samples
        self.kmeans_method = kmeans_method
        self.leafsize = leafsize
        self.chunk_size = chunk_size
        self.n_jobs = n_jobs
        self.random_state = random_state
        self._validate_params()

    # --- parameters -------------------------------------------------------------------------

    def get_params(self) -> dict[str, Any]:
        """Hyper-parameters (the constructor's arguments)."""
        names = (
            "n_prototypes",
            "n_neighbours",
            "kernel_scale",
            "local_model",
            "standardize",
            "ridge",
            "input_space",
            "disparity_weight",
            "geometry",
            "validation_fraction",
            "max_iter",
            "tol",
            "max_samples",
            "kmeans_method",
            "leafsize",
            "chunk_size",
            "n_jobs",
            "random_state",
        )
        return {name: getattr(self, name) for name in names}

    def _validate_params(self) -> None:
        for name, minimum in (("n_prototypes", 0), ("n_neighbours", 1), ("max_iter", 1), ("max_samples", 0), ("leafsize", 1), ("chunk_size", 1)):
            integer(name, getattr(self, name), minimum)
        positive_number("kernel_scale", self.kernel_scale)
        positive_number("ridge (it keeps degenerate neighbourhoods solvable)", self.ridge)
        one_of("input_space", self.input_space, _INPUT_SPACES)
        positive_number("disparity_weight", self.disparity_weight)
        one_of("local_model", self.local_model, _LOCAL_CHOICES)
        one_of("geometry", self.geometry, _GEOMETRIES)
        number_in_range("validation_fraction", self.validation_fraction, 0.0, 1.0, low_open=True, high_open=True)
        if integer("n_jobs (-1: all cores)", self.n_jobs, minimum=-1) == 0:
            raise ValueError(f"n_jobs must be a positive integer or -1, got {self.n_jobs!r}")

    # --- learning ---------------------------------------------------------------------------

    def fit(self, inputs: npt.ArrayLike, outputs: npt.ArrayLike) -> ForwardModel:
        """Fit on ``inputs (N, 8)``, ``outputs (N, 4)``: the geometry (if any), then prototypes by K-means in the
        joint space of inputs and what the geometry leaves unexplained; the ``"auto"`` choices on held-out saccades."""
        self._validate_params()
        a = finite_array("inputs", inputs, N_INPUTS)
        u = finite_array("outputs", outputs, N_OUTPUTS)
        if a.shape[0] != u.shape[0]:
            raise ValueError(f"inputs {a.shape} and outputs {u.shape} must have the same number of rows")
        if a.shape[0] == 0:
            raise ValueError("cannot fit a forward model on 0 samples")
        if int(self.n_prototypes) > a.shape[0]:
            raise ValueError(f"n_prototypes={self.n_prototypes} exceeds the {a.shape[0]} samples")
        cap = max(int(self.max_samples), int(self.n_prototypes)) if self.max_samples else 0  # never fewer than K
        self.n_samples_seen_, self.n_samples_used_ = a.shape[0], a.shape[0]
        if 0 < cap < a.shape[0]:  # a random share of a huge set (the parameter's docstring)
            thin = np.sort(np.random.default_rng(derived_seed(self.random_state, 4)).choice(a.shape[0], cap, replace=False))
            a, u = a[thin], u[thin]
            self.n_samples_used_ = cap
        choices = candidates(str(self.geometry), str(self.local_model))
        self.selection_: dict[str, float] = {}
        problems: list[str] = []
        validated = None
        if len(choices) > 1:
            choices, problems, validated, self.selection_ = select(self, a, u, choices)
        use_geometry, local_model = choices[0]
        geometry = None
        if use_geometry:
            geometry = refit_geometry(self, a, u, validated, problems)
            if geometry is None:
                local_model = "affine" if self.local_model == "auto" else local_model
        self.selection_problems_ = tuple(problems)
        self._fit_core(a, u, geometry, local_model)
        return self

    def _fit_geometry(self, a: FloatArray, u: FloatArray, start: HeadGeometry | None = None) -> HeadGeometry:
        """The head geometry fitted to ``(a, u)`` with the model's seed (from ``start``, a fitted geometry, if given).
        Deterministic in its arguments; a subclass may share fits between models of the same samples."""
        return HeadGeometry(random_state=derived_seed(self.random_state, 1)).fit(a, u, start=start)

    def _fit_core(self, a: FloatArray, u: FloatArray, geometry: HeadGeometry | None, local_model: str) -> None:
        """Set every fitted attribute from ``(a, u)`` with the given geometry and local model."""
        self.gain_ = estimate_gain(a, u) if self.input_space == "motion" else 1.0
        self.metric_ = metric_matrix(self.input_space, self.gain_, float(self.disparity_weight))
        self.geometry_ = geometry
        self.local_model_ = local_model
        target = u
        if geometry is not None:
            keep = geometry.inliers(a, u)
            a, target = a[keep], u[keep] - geometry.predict(a[keep])
        shifts = np.abs(a[:, 2:4] - a[:, 0:2])
        self.shift_range_ = np.percentile(shifts, 99, axis=0) if shifts.size else np.zeros(2)
        joint = np.hstack([a @ self.metric_.T, target])
        scale = joint.std(axis=0) if self.standardize else np.ones(N_INPUTS + N_OUTPUTS)
        scale = np.where(scale > 0, scale, 1.0)
        k = min(int(self.n_prototypes), a.shape[0])
        result = kmeans_prototypes(
            joint / scale,
            k,
            max_iter=int(self.max_iter),
            tol=float(self.tol),
            method=self.kmeans_method,
            random_state=self.random_state,
        )
        prototypes = result.prototypes * scale
        self.scale_ = scale
        self.kmeans_: PrototypeResult | None = result
        self._set_prototypes(self._from_metric(prototypes[:, :N_INPUTS]), prototypes[:, N_INPUTS:])
        rng = np.random.default_rng(derived_seed(self.random_state, 3))
        spread = self._neighbourhood(a[rng.permutation(a.shape[0])[:5000]])
        self.novelty_scale_ = float(np.percentile(spread, 95)) if spread.size else 1.0
        if not (math.isfinite(self.novelty_scale_) and self.novelty_scale_ > 0):
            self.novelty_scale_ = 1.0

    def _neighbourhood(self, a: FloatArray) -> FloatArray:
        """Mean distance of each query to its ``D/2`` nearest prototypes in the neighbour metric (eq. 8 without ``r``)."""
        half = max(1, min(int(self.n_neighbours), self.n_prototypes_) // 2)
        dist = self.tree_.query(self._to_metric(a), k=half)[0]
        return np.asarray(np.asarray(dist, dtype=np.float64).reshape(a.shape[0], half).mean(axis=1), dtype=np.float64)

    def _to_metric(self, inputs: FloatArray) -> FloatArray:
        """Inputs ``(n, 8)`` in the neighbour metric: ``z = M a``, divided by ``scale_``."""
        return (inputs @ self.metric_.T) / self.scale_[:N_INPUTS]

    def _from_metric(self, z: FloatArray) -> FloatArray:
        """Inverse of ``M a`` (without the scale): metric-space inputs back to ``(s(t), s(t+1), p_l, p_r)``."""
        return np.asarray(np.linalg.solve(self.metric_, z.T).T, dtype=np.float64)

    def _set_prototypes(self, inputs: FloatArray, outputs: FloatArray) -> None:
        self.prototype_inputs_ = np.ascontiguousarray(inputs, dtype=np.float64)
        self.prototype_outputs_ = np.ascontiguousarray(outputs, dtype=np.float64)
        self._scaled_inputs = self._to_metric(self.prototype_inputs_)
        self.tree_ = cKDTree(self._scaled_inputs, leafsize=int(self.leafsize))
        self.n_features_in_ = N_INPUTS
        self.n_outputs_ = N_OUTPUTS
        self.n_prototypes_ = int(self.prototype_inputs_.shape[0])

    def _check_fitted(self) -> None:
        if not hasattr(self, "tree_"):
            raise NotFittedError("this ForwardModel is not fitted yet: call fit(inputs, outputs) or ForwardModel.load(path)")

    def add_prototypes(self, inputs: npt.ArrayLike, outputs: npt.ArrayLike, mode: Literal["append", "replace"] = "append") -> npt.NDArray[np.int64]:
        """Life-long learning (paper sec. 7): add observations to the prototype memory; returns the slots written.

        ``"append"`` grows the memory. ``"replace"`` overwrites, for each observation in turn, the most
        similar prototype in the 12-D joint space (inputs in the neighbour metric, all scaled by
        ``scale_``), which may be an observation
        written earlier in the same call; the memory size stays fixed. The tree is rebuilt. With a head
        geometry, the prototypes hold what the geometry leaves unexplained, so observations are stored
        as residuals ``u - g(a)``.
        """
        self._check_fitted()
        a = finite_array("inputs", inputs, N_INPUTS)
        u = finite_array("outputs", outputs, N_OUTPUTS)
        if a.shape[0] != u.shape[0]:
            raise ValueError(f"inputs {a.shape} and outputs {u.shape} must have the same number of rows")
        if self.geometry_ is not None and a.shape[0]:
            u = u - self.geometry_.predict(a)
        if mode == "append":
            slots = np.arange(self.n_prototypes_, self.n_prototypes_ + a.shape[0], dtype=np.int64)
            self._set_prototypes(np.vstack([self.prototype_inputs_, a]), np.vstack([self.prototype_outputs_, u]))
            return slots
        if mode != "replace":
            raise ValueError(f"mode must be 'append' or 'replace', got {mode!r}")
        out_scale = self.scale_[N_INPUTS:]
        memory = np.hstack([self._scaled_inputs, self.prototype_outputs_ / out_scale])
        slots = replace_nearest(memory, np.hstack([self._to_metric(a), u / out_scale]))
        self._set_prototypes(self._from_metric(memory[:, :N_INPUTS] * self.scale_[:N_INPUTS]), memory[:, N_INPUTS:] * out_scale)
        return slots

    # --- prediction -------------------------------------------------------------------------

    def predict(self, inputs: npt.ArrayLike) -> FloatArray:
        """Predicted ``(M, 4)`` positions ``(p_l(t+1), p_r(t+1))`` [centred px] for ``inputs (M, 8)``."""
        self._check_fitted()
        a = finite_array("inputs", inputs, N_INPUTS)
        queries = self._to_metric(a)
        if queries.shape[0] == 0:
            return np.empty((0, N_OUTPUTS))
        size = int(self.chunk_size)
        if queries.shape[0] <= size:
            local = self._predict_chunk(queries)
        else:
            chunks = [queries[i : i + size] for i in range(0, queries.shape[0], size)]
            threads = (os.cpu_count() or 1) if self.n_jobs == -1 else int(self.n_jobs)
            if threads == 1:
                local = np.vstack([self._predict_chunk(c) for c in chunks])
            else:
                with ThreadPoolExecutor(max_workers=min(threads, len(chunks))) as pool:
                    local = np.vstack(list(pool.map(self._predict_chunk, chunks)))
        if self.geometry_ is not None:
            local += self.geometry_.predict(a)
        return local

    def novelty(self, inputs: npt.ArrayLike) -> FloatArray:
        """How far each query ``(M, 8)`` lies from what the model saw: the mean distance to its ``D/2`` nearest
        prototypes in the neighbour metric (the kernel scale of eq. 8), over the 95th percentile of that for the
        training samples (``novelty_scale_``).

        Around 1 or below: like the training data. Well above 1: the prototypes extrapolate (with a
        geometry, only its physics carries the prediction there).
        """
        self._check_fitted()
        a = finite_array("inputs", inputs, N_INPUTS)
        if a.shape[0] == 0:
            return np.empty(0)
        return self._neighbourhood(a) / self.novelty_scale_

    def feature_predictor(self, state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike) -> FeaturePredictor:
        """:meth:`predict` for one feature seen at ``state`` (degrees) at ``p_left``, ``p_right`` (centred px), as a
        function of the candidate state alone, compiled (:class:`~saccade_model.fast_predict.FeaturePredictor`):
        what a centring search evaluates; equal to :meth:`predict` to round-off."""
        self._check_fitted()
        from saccade_model.fast_predict import FeaturePredictor  # noqa: PLC0415

        return FeaturePredictor(self, state, p_left, p_right)

    @property
    def pixels_per_degree(self) -> float:
        """Image motion per degree of gaze at the image centre (px/deg), learned: the geometry's focal length, or
        the median motion per degree of the training data (``gain_``) without one. Converts errors in px to degrees."""
        self._check_fitted()
        if self.geometry_ is not None:
            return pixels_per_degree(self.geometry_.focal_px)
        return float(self.gain_)

    def _predict_chunk(self, queries: FloatArray) -> FloatArray:
        """Batched eqs. 6-10 for scaled ``queries (m, 8)`` (:func:`saccade_model.local_regression.predict_local`)."""
        return predict_local(
            self.tree_,
            self._scaled_inputs,
            self.prototype_outputs_,
            queries,
            min(int(self.n_neighbours), self.n_prototypes_),
            float(self.kernel_scale),
            float(self.ridge),
            str(self.local_model_),
        )

    def _predict_reference(self, inputs: npt.ArrayLike) -> FloatArray:
        """The same maths as :meth:`predict`, one query at a time in plain form, solved by SVD (tests and benchmarks
        only: :func:`saccade_model.local_regression.predict_local_reference`)."""
        self._check_fitted()
        a = finite_array("inputs", inputs, N_INPUTS)
        out = predict_local_reference(
            self.tree_,
            self._scaled_inputs,
            self.prototype_outputs_,
            self._to_metric(a),
            min(int(self.n_neighbours), self.n_prototypes_),
            float(self.kernel_scale),
            float(self.ridge),
            str(self.local_model_),
        )
        if self.geometry_ is not None:
            out += self.geometry_.predict(a)
        return out

    # --- persistence (saccade_model.model_files) ----------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write hyper-parameters, prototypes, scale and geometry to one ``.npz`` file, atomically; returns the path."""
        self._check_fitted()
        return save_model(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ForwardModel:
        """Read a model written by :meth:`save` (format 2 or 3); raises :class:`ModelFileError` naming the file and
        the problem for anything else: unreadable, damaged, foreign, or with arrays of the wrong shape or kind."""
        return load_model(cls, path)

    def __repr__(self) -> str:
        fitted = f", n_prototypes_={self.n_prototypes_}" if hasattr(self, "tree_") else ""
        if hasattr(self, "tree_"):
            fitted += f", local_model_={self.local_model_!r}, geometry_={'fitted' if self.geometry_ is not None else None}"
        return (
            f"ForwardModel(n_prototypes={self.n_prototypes}, n_neighbours={self.n_neighbours}, "
            f"kernel_scale={self.kernel_scale}, local_model={self.local_model!r}, geometry={self.geometry!r}{fitted})"
        )
