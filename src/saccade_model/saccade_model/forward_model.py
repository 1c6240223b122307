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

import json
import math
import os
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO, Literal

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from saccade_core.atomic import atomic_write
from saccade_model.gain import estimate_gain
from saccade_model.head_geometry import HeadGeometry
from saccade_model.prototypes import PrototypeResult, kmeans_prototypes

if TYPE_CHECKING:
    from saccade_model.fast_predict import FeaturePredictor

__all__ = ["FORMAT_VERSION", "N_INPUTS", "N_OUTPUTS", "ForwardModel", "ModelFileError", "NotFittedError"]

FORMAT_VERSION = 3  # 2: the neighbour metric (input_space, disparity_weight, gain); 3: head geometry, chosen local model
_READABLE_VERSIONS = (2, 3)
N_INPUTS = 8
N_OUTPUTS = 4
_FORMAT_NAME = "saccade_learner.ForwardModel"
_LOCAL_MODELS = ("affine", "linear", "average")
_LOCAL_CHOICES = ("auto", *_LOCAL_MODELS)
_GEOMETRIES = ("auto", "fit", "none")
_INPUT_SPACES = ("paper", "motion")
_AUTO_LOCAL_MODELS = ("affine", "average")  # what local_model="auto" compares (linear is never better than affine here)
_TRIM = 0.99  # validation score: RMS of the 99 % best-predicted vectors (a few false matches must not decide)
_REPLACE_BLOCK = 256

FloatArray = npt.NDArray[np.float64]
LocalModel = Literal["auto", "affine", "linear", "average"]
Geometry = Literal["auto", "fit", "none"]
InputSpace = Literal["paper", "motion"]


def metric_matrix(input_space: str, gain: float = 1.0, disparity_weight: float = 1.0) -> FloatArray:
    """The ``(8, 8)`` map from inputs ``a`` to the metric space ``z = M a`` (see the module docstring)."""
    if input_space == "paper":
        return np.eye(N_INPUTS)
    m = np.zeros((N_INPUTS, N_INPUTS))
    m[0, 0] = m[1, 1] = 1.0  # s(t)
    m[2, 2] = m[3, 3] = gain  # g s(t+1)
    m[2, 0] = m[3, 1] = -gain  # - g s(t)
    m[4, 4] = m[4, 6] = m[5, 5] = m[5, 7] = 0.5  # (p_l + p_r) / 2
    m[6, 4] = m[7, 5] = disparity_weight  # w p_l
    m[6, 6] = m[7, 7] = -disparity_weight  # - w p_r
    return m


class ModelFileError(ValueError):
    """A forward-model file is unreadable, damaged, of another kind or of another format version."""


class NotFittedError(ValueError, AttributeError):
    """The model has no prototypes yet: call ``fit`` (or ``load`` a model file) first."""


def _check_array(value: npt.ArrayLike, n_columns: int, name: str) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != n_columns:
        raise ValueError(f"{name} must have shape (n, {n_columns}), got {array.shape}")
    if not np.all(np.isfinite(array)):
        bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
        raise ValueError(f"{name} of shape {array.shape} has NaN or inf in {bad.size} rows (first: row {bad[0]})")
    return array


def _kernel_weights(distances: FloatArray, kernel_scale: float) -> tuple[FloatArray, FloatArray]:
    """Weights (eq. 7) normalised to sum 1 per query, and ``sigma`` (eq. 8); ``distances (m, D)`` ascending.

    The weights are computed relative to the nearest neighbour (a common factor that leaves every
    local model unchanged), so they never all underflow; ``sigma = 0`` (the query coincides with
    its D/2 nearest prototypes) is the limit: weight 1 at zero distance, 0 elsewhere.
    """
    half = max(1, distances.shape[1] // 2)
    sigma = kernel_scale * distances[:, :half].mean(axis=1)
    sigma2 = sigma**2
    relative = distances**2 - distances[:, :1] ** 2
    positive = sigma2 > 0
    with np.errstate(over="ignore", divide="ignore", under="ignore"):
        w = np.exp(relative * (-0.5 / np.where(positive, sigma2, 1.0))[:, None])
    if not positive.all():
        w[~positive] = relative[~positive] == 0
    w /= w.sum(axis=1, keepdims=True)
    return w, sigma


def _weighted_solve(system: FloatArray, w: FloatArray, p: int, ridge: float) -> FloatArray:
    """Batched weighted ridge least squares on ``system (m, D, p + 4)`` = ``[design | responses]``; returns ``C (m, p, 4)``.

    Minimises ``sum_d w_d ||u_d - C^T x_d||^2 + ridge * sum(w) * ||C||^2`` by the normal equations
    (``w`` sums to 1, so the ridge is relative); ``system`` is overwritten.
    """
    system *= np.sqrt(w)[:, :, None]
    gram = np.matmul(system.transpose(0, 2, 1), system)
    diagonal = np.arange(p)
    gram[:, diagonal, diagonal] += ridge
    return np.linalg.solve(gram[:, :p, :p], gram[:, :p, p:])


def _derived_seed(random_state: int | np.random.Generator | None, stream: int) -> int | np.random.Generator | None:
    """An independent, reproducible seed for one use of ``random_state`` (a Generator is shared as it is)."""
    if isinstance(random_state, (int, np.integer)):
        return int(np.random.SeedSequence([int(random_state), stream]).generate_state(1)[0])
    return random_state


def _saccade_groups(inputs: FloatArray) -> npt.NDArray[np.int64]:
    """Group index of each row: rows with the same ``(s(t), s(t+1))`` belong to one saccade."""
    _, groups = np.unique(inputs[:, 0:4], axis=0, return_inverse=True)
    return np.asarray(groups, dtype=np.int64).reshape(-1)


def _trimmed_rms(predicted: FloatArray, actual: FloatArray) -> float:
    """RMS over the four coordinates of the ``_TRIM`` best-predicted rows (the validation score)."""
    e2 = np.sum((predicted - actual) ** 2, axis=1)
    keep = max(1, int(np.ceil(_TRIM * e2.size)))
    return float(np.sqrt(np.mean(np.partition(e2, keep - 1)[:keep]) / N_OUTPUTS))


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
        names = ("n_prototypes", "n_neighbours", "kernel_scale", "local_model", "standardize", "ridge", "input_space",
                 "disparity_weight", "geometry", "validation_fraction", "max_iter",
                 "tol", "max_samples", "kmeans_method", "leafsize", "chunk_size", "n_jobs", "random_state")  # fmt: skip
        return {name: getattr(self, name) for name in names}

    def _validate_params(self) -> None:
        def positive_int(name: str, minimum: int) -> None:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
                raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")

        positive_int("n_prototypes", 0)
        positive_int("n_neighbours", 1)
        positive_int("max_iter", 1)
        positive_int("max_samples", 0)
        positive_int("leafsize", 1)
        positive_int("chunk_size", 1)
        if not (isinstance(self.kernel_scale, (int, float)) and np.isfinite(self.kernel_scale) and self.kernel_scale > 0):
            raise ValueError(f"kernel_scale must be > 0, got {self.kernel_scale!r}")
        if not (np.isfinite(self.ridge) and self.ridge > 0):
            raise ValueError(f"ridge must be > 0 (it keeps degenerate neighbourhoods solvable), got {self.ridge!r}")
        if self.input_space not in _INPUT_SPACES:
            raise ValueError(f"input_space must be one of {_INPUT_SPACES}, got {self.input_space!r}")
        if not (np.isfinite(self.disparity_weight) and self.disparity_weight > 0):
            raise ValueError(f"disparity_weight must be > 0, got {self.disparity_weight!r}")
        if self.local_model not in _LOCAL_CHOICES:
            raise ValueError(f"local_model must be one of {_LOCAL_CHOICES}, got {self.local_model!r}")
        if self.geometry not in _GEOMETRIES:
            raise ValueError(f"geometry must be one of {_GEOMETRIES}, got {self.geometry!r}")
        if not (isinstance(self.validation_fraction, (int, float)) and 0.0 < self.validation_fraction < 1.0):
            raise ValueError(f"validation_fraction must be in (0, 1), got {self.validation_fraction!r}")
        if isinstance(self.n_jobs, bool) or int(self.n_jobs) != self.n_jobs or self.n_jobs == 0 or self.n_jobs < -1:
            raise ValueError(f"n_jobs must be a positive integer or -1, got {self.n_jobs!r}")

    # --- learning ---------------------------------------------------------------------------

    def _candidates(self) -> list[tuple[bool, str]]:
        geometries = (True, False) if self.geometry == "auto" else (self.geometry == "fit",)
        local_models = _AUTO_LOCAL_MODELS if self.local_model == "auto" else (str(self.local_model),)
        out = [(g, m) for g in geometries for m in local_models]
        if self.local_model == "auto":  # without a geometry the weighted average is the paper's weakest (eq. 10)
            out = [(g, m) for g, m in out if g or m != "average"]
        return out

    def _fit_geometry(self, a: FloatArray, u: FloatArray) -> HeadGeometry:
        return HeadGeometry(random_state=_derived_seed(self.random_state, 1)).fit(a, u)

    def fit(self, inputs: npt.ArrayLike, outputs: npt.ArrayLike) -> ForwardModel:
        """Fit on ``inputs (N, 8)``, ``outputs (N, 4)``: the geometry (if any), then prototypes by K-means in the
        joint space of inputs and what the geometry leaves unexplained; the ``"auto"`` choices on held-out saccades."""
        self._validate_params()
        a = _check_array(inputs, N_INPUTS, "inputs")
        u = _check_array(outputs, N_OUTPUTS, "outputs")
        if a.shape[0] != u.shape[0]:
            raise ValueError(f"inputs {a.shape} and outputs {u.shape} must have the same number of rows")
        if a.shape[0] == 0:
            raise ValueError("cannot fit a forward model on 0 samples")
        if int(self.n_prototypes) > a.shape[0]:
            raise ValueError(f"n_prototypes={self.n_prototypes} exceeds the {a.shape[0]} samples")
        cap = max(int(self.max_samples), int(self.n_prototypes)) if self.max_samples else 0  # never fewer than K
        self.n_samples_seen_, self.n_samples_used_ = a.shape[0], a.shape[0]
        if 0 < cap < a.shape[0]:  # a random share of a huge set (the parameter's docstring)
            thin = np.sort(np.random.default_rng(_derived_seed(self.random_state, 4)).choice(a.shape[0], cap, replace=False))
            a, u = a[thin], u[thin]
            self.n_samples_used_ = cap
        candidates = self._candidates()
        self.selection_: dict[str, float] = {}
        problems: list[str] = []
        validated = None
        if len(candidates) > 1:
            candidates, problems, validated = self._select(a, u, candidates)
        use_geometry, local_model = candidates[0]
        geometry = None
        if use_geometry:
            try:
                geometry = self._fit_geometry(a, u)
            except ValueError as error:
                if self.geometry == "fit" and validated is None:
                    raise ValueError(f"cannot fit the head geometry: {error}") from error
                problems.append(f"geometry on all the data: {error}")
            if validated is not None and (geometry is None or _trimmed_rms(geometry.predict(a), u) > 1.5 * _trimmed_rms(validated.predict(a), u)):
                problems.append("the geometry refitted on all the data predicts them worse than the one fitted on the "
                                "training part: kept that one")  # fmt: skip
                geometry = validated
            if geometry is None:
                local_model = "affine" if self.local_model == "auto" else local_model
        self.selection_problems_ = tuple(problems)
        self._fit_core(a, u, geometry, local_model)
        return self

    def _select(
        self, a: FloatArray, u: FloatArray, candidates: list[tuple[bool, str]]
    ) -> tuple[list[tuple[bool, str]], list[str], HeadGeometry | None]:
        """Score each candidate on held-out saccades; returns the candidates best first, any problems, and the
        geometry fitted on the training part (None if none was)."""
        groups = _saccade_groups(a)
        n_groups = int(groups.max()) + 1
        rng = np.random.default_rng(_derived_seed(self.random_state, 2))
        n_val = int(round(self.validation_fraction * n_groups))
        if n_groups < 5 or n_val < 1:
            return candidates, [f"{n_groups} saccades: too few to hold some out, took {candidates[0]}"], None
        held = np.isin(groups, rng.choice(n_groups, n_val, replace=False))
        train, val = ~held, held
        problems: list[str] = []
        geometry = None
        if any(g for g, _ in candidates):
            try:
                geometry = self._fit_geometry(a[train], u[train])
            except ValueError as error:
                if self.geometry == "fit":
                    raise ValueError(f"cannot fit the head geometry: {error}") from error
                problems.append(f"geometry: {error}")
                candidates = [c for c in candidates if not c[0]] or [(False, "affine")]
        scores = []
        trials: dict[bool, ForwardModel] = {}  # the local model does not change the prototypes: one K-means per geometry
        for use_geometry, local_model in candidates:
            trial = trials.get(use_geometry)
            if trial is None:
                trial = ForwardModel(**(self.get_params() | {"geometry": "fit" if use_geometry else "none", "local_model": local_model}))
                trial.n_prototypes = min(int(self.n_prototypes), int(train.sum()))
                trial._fit_core(a[train], u[train], geometry if use_geometry else None, local_model)
                trials[use_geometry] = trial
            trial.local_model_ = local_model
            score = _trimmed_rms(trial.predict(a[val]), u[val])
            self.selection_[f"{'geometry + ' if use_geometry else ''}{local_model}"] = score
            scores.append(score)
        order = np.argsort(scores, kind="stable")
        return [candidates[int(i)] for i in order], problems, geometry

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
            joint / scale, k, max_iter=int(self.max_iter), tol=float(self.tol),
            method=self.kmeans_method, random_state=self.random_state,
        )  # fmt: skip
        prototypes = result.prototypes * scale
        self.scale_ = scale
        self.kmeans_: PrototypeResult | None = result
        self._set_prototypes(self._from_metric(prototypes[:, :N_INPUTS]), prototypes[:, N_INPUTS:])
        rng = np.random.default_rng(_derived_seed(self.random_state, 3))
        spread = self._neighbourhood(a[rng.permutation(a.shape[0])[:5000]])
        self.novelty_scale_ = float(np.percentile(spread, 95)) if spread.size else 1.0
        if not (math.isfinite(self.novelty_scale_) and self.novelty_scale_ > 0):
            self.novelty_scale_ = 1.0

    def _neighbourhood(self, a: FloatArray) -> FloatArray:
        """Mean distance of each query to its ``D/2`` nearest prototypes in the neighbour metric (eq. 8 without ``r``)."""
        half = max(1, min(int(self.n_neighbours), self.n_prototypes_) // 2)
        dist = self.tree_.query(self._to_metric(a), k=half)[0]
        return np.asarray(dist, dtype=np.float64).reshape(a.shape[0], half).mean(axis=1)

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

    def add_prototypes(
        self, inputs: npt.ArrayLike, outputs: npt.ArrayLike, mode: Literal["append", "replace"] = "append"
    ) -> npt.NDArray[np.int64]:
        """Life-long learning (paper sec. 7): add observations to the prototype memory; returns the slots written.

        ``"append"`` grows the memory. ``"replace"`` overwrites, for each observation in turn, the most
        similar prototype in the 12-D joint space (inputs in the neighbour metric, all scaled by
        ``scale_``), which may be an observation
        written earlier in the same call; the memory size stays fixed. The tree is rebuilt. With a head
        geometry, the prototypes hold what the geometry leaves unexplained, so observations are stored
        as residuals ``u - g(a)``.
        """
        self._check_fitted()
        a = _check_array(inputs, N_INPUTS, "inputs")
        u = _check_array(outputs, N_OUTPUTS, "outputs")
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
        new = np.hstack([self._to_metric(a), u / out_scale])
        slots = np.empty(a.shape[0], dtype=np.int64)
        for start in range(0, new.shape[0], _REPLACE_BLOCK):
            slots[start : start + _REPLACE_BLOCK] = self._replace_block(memory, new[start : start + _REPLACE_BLOCK])
        self._set_prototypes(self._from_metric(memory[:, :N_INPUTS] * self.scale_[:N_INPUTS]), memory[:, N_INPUTS:] * out_scale)
        return slots

    @staticmethod
    def _replace_block(memory: FloatArray, block: FloatArray) -> npt.NDArray[np.int64]:
        """Write each row of ``block`` over its nearest row of ``memory`` (in place), in order."""
        k = min(block.shape[0] + 1, memory.shape[0])  # at most len(block) slots change: one candidate survives
        dist, idx = cKDTree(memory).query(block, k=k)
        dist, idx = dist.reshape(block.shape[0], k), idx.reshape(block.shape[0], k)
        written: list[int] = []  # slots overwritten within this block, in order
        slots = np.empty(block.shape[0], dtype=np.int64)
        for i, row in enumerate(block):
            fresh = ~np.isin(idx[i], written)
            best, best_d = (int(idx[i][fresh][0]), float(dist[i][fresh][0])) if fresh.any() else (-1, np.inf)
            if written:
                d_new = np.sqrt(np.sum((memory[written] - row) ** 2, axis=1))
                j = int(np.argmin(d_new))
                if d_new[j] < best_d:
                    best = written[j]
            memory[best] = row
            if best not in written:
                written.append(best)
            slots[i] = best
        return slots

    # --- prediction -------------------------------------------------------------------------

    def predict(self, inputs: npt.ArrayLike) -> FloatArray:
        """Predicted ``(M, 4)`` positions ``(p_l(t+1), p_r(t+1))`` [centred px] for ``inputs (M, 8)``."""
        self._check_fitted()
        a = _check_array(inputs, N_INPUTS, "inputs")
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
        a = _check_array(inputs, N_INPUTS, "inputs")
        if a.shape[0] == 0:
            return np.empty(0)
        return self._neighbourhood(a) / self.novelty_scale_

    def feature_predictor(self, state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike) -> FeaturePredictor:
        """:meth:`predict` for one feature seen at ``state`` (degrees) at ``p_left``, ``p_right`` (centred px), as a
        function of the candidate state alone, compiled (:class:`~saccade_model.fast_predict.FeaturePredictor`):
        what a centring search evaluates; equal to :meth:`predict` to round-off."""
        self._check_fitted()
        from saccade_model.fast_predict import FeaturePredictor  # noqa: PLC0415 (numba compiles on first use)

        return FeaturePredictor(self, state, p_left, p_right)

    @property
    def pixels_per_degree(self) -> float:
        """Image motion per degree of gaze at the image centre (px/deg), learned: the geometry's focal length, or
        the median motion per degree of the training data (``gain_``) without one. Converts errors in px to degrees."""
        self._check_fitted()
        if self.geometry_ is not None:
            return self.geometry_.focal_px * math.pi / 180.0
        return float(self.gain_)

    def _predict_chunk(self, queries: FloatArray) -> FloatArray:
        """Batched eqs. 6-10 for scaled ``queries (m, 8)``."""
        d = min(int(self.n_neighbours), self.n_prototypes_)
        dist, idx = self.tree_.query(queries, k=d)
        dist, idx = dist.reshape(queries.shape[0], d), idx.reshape(queries.shape[0], d)
        w, sigma = _kernel_weights(dist, float(self.kernel_scale))
        m = queries.shape[0]
        if self.local_model_ == "average":
            average: FloatArray = np.matmul(w[:, None, :], self.prototype_outputs_[idx])[:, 0]
            return average
        x = self._scaled_inputs[idx]
        if self.local_model_ == "affine":
            # u_d ≈ b + C (a_d - a) / sigma, solved centred on the weighted means (well conditioned even
            # when the neighbours' states barely vary); the offset b, the prediction, is u_mean - x_mean C
            np.subtract(x, queries[:, None, :], out=x)
            x /= np.where(sigma > 0, sigma, 1.0)[:, None, None]
            u = self.prototype_outputs_[idx]
            x_mean = np.matmul(w[:, None, :], x)  # (m, 1, 8)
            u_mean = np.matmul(w[:, None, :], u)  # (m, 1, 4)
            system = np.empty((m, d, N_INPUTS + N_OUTPUTS))
            np.subtract(x, x_mean, out=system[:, :, :N_INPUTS])
            np.subtract(u, u_mean, out=system[:, :, N_INPUTS:])
            c = _weighted_solve(system, w, N_INPUTS, float(self.ridge))
            offset: FloatArray = (u_mean - np.matmul(x_mean, c))[:, 0]
            return offset
        # rows [a_d / s | u_d], s the weighted RMS norm of the a_d: the paper's u = C a
        spread = np.sqrt(np.einsum("md,mdi,mdi->m", w, x, x))
        spread = np.where(spread > 0, spread, 1.0)
        system = np.empty((m, d, N_INPUTS + N_OUTPUTS))
        np.divide(x, spread[:, None, None], out=system[:, :, :N_INPUTS])
        system[:, :, N_INPUTS:] = self.prototype_outputs_[idx]
        c = _weighted_solve(system, w, N_INPUTS, float(self.ridge))
        linear: FloatArray = np.matmul((queries / spread[:, None])[:, None, :], c)[:, 0]
        return linear

    def _predict_reference(self, inputs: npt.ArrayLike) -> FloatArray:
        """The same maths as :meth:`predict`, one query at a time in plain form (tests and benchmarks only).

        Unnormalised weights of eq. 7 and, for the regressions, the weighted least-squares problem with
        its ridge rows (``"affine"``: offset unpenalised, 9 coefficients, not centred) solved per query by
        SVD (``numpy.linalg.lstsq``) rather than by normal equations.
        """
        self._check_fitted()
        a = self._to_metric(_check_array(inputs, N_INPUTS, "inputs"))
        d = min(int(self.n_neighbours), self.n_prototypes_)
        out = np.empty((a.shape[0], N_OUTPUTS))
        for m, query in enumerate(a):
            dist, idx = self.tree_.query(query, k=d)
            dist, idx = np.atleast_1d(dist), np.atleast_1d(idx)
            sigma = self.kernel_scale * np.mean(dist[: max(1, d // 2)])
            w = np.exp(-0.5 * dist**2 / sigma**2) if sigma > 0 else (dist == 0).astype(float)
            neighbours, responses = self._scaled_inputs[idx], self.prototype_outputs_[idx]
            if self.local_model_ == "average":
                out[m] = w @ responses / w.sum()
                continue
            if self.local_model_ == "affine":
                spread = sigma if sigma > 0 else 1.0
                design = np.hstack([np.ones((d, 1)), (neighbours - query) / spread])
                penalised = np.arange(1, 1 + N_INPUTS)
            else:
                spread = np.sqrt(w @ np.sum(neighbours**2, axis=1) / w.sum()) or 1.0
                design = neighbours / spread
                penalised = np.arange(N_INPUTS)
            # weighted rows, plus one ridge row per penalised coefficient, solved by SVD least squares
            ridge_rows = np.zeros((penalised.size, design.shape[1]))
            ridge_rows[np.arange(penalised.size), penalised] = np.sqrt(self.ridge * w.sum())
            lhs = np.vstack([np.sqrt(w)[:, None] * design, ridge_rows])
            rhs = np.vstack([np.sqrt(w)[:, None] * responses, np.zeros((penalised.size, N_OUTPUTS))])
            beta = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
            out[m] = beta[0] if self.local_model_ == "affine" else (query / spread) @ beta
        if self.geometry_ is not None:
            out += self.geometry_.predict(_check_array(inputs, N_INPUTS, "inputs"))
        return out

    # --- persistence ------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write hyper-parameters, prototypes, scale and geometry to one ``.npz`` file, atomically; returns the path."""
        self._check_fitted()
        params = self.get_params()
        if not (params["random_state"] is None or isinstance(params["random_state"], int)):
            params["random_state"] = None  # a Generator has no portable form; it only seeded the K-means start
        arrays = {
            "format": np.array(_FORMAT_NAME),
            "format_version": np.array(FORMAT_VERSION),
            "params": np.array(json.dumps(params, sort_keys=True)),
            "fitted": np.array(json.dumps({"local_model": self.local_model_, "selection": self.selection_}, sort_keys=True)),
            "prototype_inputs": self.prototype_inputs_,
            "prototype_outputs": self.prototype_outputs_,
            "scale": self.scale_,
            "gain": np.array(self.gain_),
            "novelty_scale": np.array(self.novelty_scale_),
            "shift_range": self.shift_range_,
        }
        if self.geometry_ is not None:
            arrays["geometry"] = self.geometry_.state_arrays()

        def write(stream: BinaryIO) -> None:
            np.savez(stream, **arrays)  # type: ignore[arg-type]

        return atomic_write(path, write)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ForwardModel:
        """Read a model written by :meth:`save` (format 2 or 3); raises :class:`ModelFileError` naming the file and
        the problem for anything else: unreadable, damaged, foreign, or with arrays of the wrong shape or kind."""
        file = Path(path)
        try:
            archive = np.load(file, allow_pickle=False)
        except (OSError, EOFError, ValueError, zipfile.BadZipFile, zipfile.LargeZipFile) as err:
            raise ModelFileError(f"{file}: cannot read a forward-model file: {err}") from err
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise ModelFileError(f"{file}: not a forward-model file (a single array, not an .npz archive)")
        try:
            with archive:
                contents = {name: archive[name] for name in archive.files}
        except (OSError, EOFError, ValueError, zipfile.BadZipFile, zipfile.LargeZipFile) as err:
            raise ModelFileError(f"{file}: cannot read a forward-model file: {err}") from err
        try:
            return cls._from_arrays(contents)
        except ModelFileError as err:
            raise ModelFileError(f"{file}: {err}") from err

    @classmethod
    def _from_arrays(cls, contents: dict[str, np.ndarray]) -> ForwardModel:
        for name in ("format", "format_version", "params", "prototype_inputs", "prototype_outputs", "scale"):
            if name not in contents:
                raise ModelFileError(f"not a forward-model file (no '{name}' array)")

        def text(name: str) -> str:
            value = contents[name]
            if value.shape != () or value.dtype.kind != "U":
                raise ModelFileError(f"'{name}' must be a text scalar, got {value.dtype} of shape {value.shape}")
            return str(value)

        def number(name: str, default: float | None = None) -> float:
            if name not in contents:
                if default is None:
                    raise ModelFileError(f"no '{name}' array")
                return default
            value = contents[name]
            if value.shape != () or value.dtype.kind not in "fiu" or not np.isfinite(value) or not float(value) > 0:
                raise ModelFileError(f"'{name}' must be a positive number, got {value.dtype} of shape {value.shape}: {value!r}")
            return float(value)

        def floats(name: str, shape: tuple[int, ...]) -> FloatArray:
            value = contents[name]
            if value.dtype.kind not in "fiu" or value.shape != shape:
                raise ModelFileError(f"'{name}' must be numbers of shape {shape}, got {value.dtype} of shape {value.shape}")
            array = value.astype(np.float64)
            if not np.all(np.isfinite(array)):
                raise ModelFileError(f"'{name}' contains NaN or inf")
            return array

        if text("format") != _FORMAT_NAME:
            raise ModelFileError(f"not a forward-model file (format {contents['format']!r})")
        version = contents["format_version"]
        if version.shape != () or version.dtype.kind not in "iu" or int(version) not in _READABLE_VERSIONS:
            shown = version.item() if version.shape == () else version.tolist()
            raise ModelFileError(f"forward-model format version {shown!r}, this reader supports "
                                 f"{' and '.join(str(v) for v in _READABLE_VERSIONS)}")  # fmt: skip
        try:
            params = json.loads(text("params"))
            if not isinstance(params, dict):
                raise TypeError(f"the hyper-parameters are a {type(params).__name__}, not a mapping")
            if int(version) == 2:  # before the geometry: the paper's model with the chosen local model
                params["geometry"] = "none"
            model = cls(**params)
        except (ValueError, TypeError) as err:
            raise ModelFileError(f"invalid hyper-parameters: {err}") from err
        pin = contents["prototype_inputs"]
        k = pin.shape[0] if pin.ndim == 2 else -1
        if k < 1:
            raise ModelFileError(f"prototype_inputs must be (K, {N_INPUTS}) with K >= 1, got shape {pin.shape}")
        pin = floats("prototype_inputs", (k, N_INPUTS))
        pout = floats("prototype_outputs", (k, N_OUTPUTS))
        scale = floats("scale", (N_INPUTS + N_OUTPUTS,))
        if not np.all(scale > 0):
            raise ModelFileError("the scale must be positive")
        model.scale_ = scale
        model.gain_ = number("gain", 1.0)
        model.metric_ = metric_matrix(model.input_space, model.gain_, float(model.disparity_weight))
        model.kmeans_ = None
        model.selection_ = {}
        model.local_model_ = str(model.local_model)
        if "fitted" in contents:
            try:
                fitted = json.loads(text("fitted"))
                model.local_model_ = str(fitted["local_model"])
                model.selection_ = {str(k): float(v) for k, v in dict(fitted.get("selection", {})).items()}
            except (ValueError, TypeError, KeyError, AttributeError) as err:
                raise ModelFileError(f"invalid fitted settings: {err}") from err
        if model.local_model_ not in _LOCAL_MODELS:
            raise ModelFileError(f"the fitted local model must be one of {_LOCAL_MODELS}, got {model.local_model_!r}")
        model.geometry_ = None
        if "geometry" in contents:
            try:
                model.geometry_ = HeadGeometry.from_state_array(floats("geometry", contents["geometry"].shape))
            except ValueError as err:
                raise ModelFileError(f"invalid head geometry: {err}") from err
        model._set_prototypes(pin, pout)
        model.novelty_scale_ = number("novelty_scale", 1.0)
        model.shift_range_ = floats("shift_range", (2,)) if "shift_range" in contents else np.full(2, np.inf)
        model.selection_problems_ = ()
        return model

    def __repr__(self) -> str:
        fitted = f", n_prototypes_={self.n_prototypes_}" if hasattr(self, "tree_") else ""
        if hasattr(self, "tree_"):
            fitted += f", local_model_={self.local_model_!r}, geometry_={'fitted' if self.geometry_ is not None else None}"
        return f"ForwardModel(n_prototypes={self.n_prototypes}, n_neighbours={self.n_neighbours}, " \
               f"kernel_scale={self.kernel_scale}, local_model={self.local_model!r}, geometry={self.geometry!r}{fitted})"  # fmt: skip
