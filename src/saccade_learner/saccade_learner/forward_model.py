"""The forward model of feature motion: prototypes plus locally weighted regression (paper sec. 4.1, eqs. 6-10).

Inputs ``a = (s(t), s(t+1), p_l(t), p_r(t))`` (8-D: degrees, then centred pixels), outputs
``u = (p_l(t+1), p_r(t+1))`` (4-D, centred pixels). :meth:`ForwardModel.fit` picks prototypes by
K-means in the 12-D joint space (:mod:`saccade_learner.prototypes`) and arranges their inputs in a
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

The least-squares systems carry a small relative ridge on ``C`` (``ridge * sum(w)`` in coordinates
scaled by ``sigma``), so degenerate neighbourhoods (identical or collinear prototypes, ``D < 9``,
zero distances) give finite predictions; the offset is never penalised. All queries of a batch are
solved together (``numpy`` batched ``matmul``/``solve`` on chunks, chunks spread over threads).
"""

from __future__ import annotations

import json
import os
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, BinaryIO, Literal

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from saccade_learner._atomic import atomic_write
from saccade_learner.prototypes import PrototypeResult, kmeans_prototypes

__all__ = ["FORMAT_VERSION", "N_INPUTS", "N_OUTPUTS", "ForwardModel", "ModelFileError", "NotFittedError"]

FORMAT_VERSION = 2  # 2: the neighbour metric (input_space, disparity_weight, gain)
N_INPUTS = 8
N_OUTPUTS = 4
_FORMAT_NAME = "saccade_learner.ForwardModel"
_LOCAL_MODELS = ("affine", "linear", "average")
_INPUT_SPACES = ("paper", "motion")
_REPLACE_BLOCK = 256

FloatArray = npt.NDArray[np.float64]
LocalModel = Literal["affine", "linear", "average"]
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


def estimate_gain(inputs: FloatArray, outputs: FloatArray) -> float:
    """Pixels of feature motion per degree of gaze shift: median ``|p_l(t+1) - p_l(t)|`` over median ``|s(t+1) - s(t)|``."""
    shift = np.median(np.linalg.norm(inputs[:, 2:4] - inputs[:, 0:2], axis=1))
    motion = np.median(np.linalg.norm(outputs[:, 0:2] - inputs[:, 4:6], axis=1))
    return float(motion / shift) if shift > 0 and motion > 0 else 1.0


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


class ForwardModel:
    """Prototype-based locally weighted regression of feature motion (paper eq. 3).

    Parameters
    ----------
    n_prototypes:
        K-means prototypes ``K`` [16 000]; 0 keeps every training sample. Must not exceed the number of samples.
    n_neighbours:
        Prototypes ``D`` per query [40] (fewer if the model has fewer prototypes).
    kernel_scale:
        ``r`` of eq. 8 [1.0].
    local_model:
        ``"affine"`` (offset plus 4x8 ``C``, centred at the query), ``"linear"`` (the paper's ``C a``) or ``"average"`` (eq. 10).
    input_space:
        ``"motion"`` (default) or ``"paper"``: the neighbour metric (module docstring).
    disparity_weight:
        ``w`` of the ``"motion"`` metric [6.0], dimensionless.
    standardize:
        Divide each of the 12 joint features by its training standard deviation for K-means and the
        neighbour search (distances, ``sigma``); prototypes are kept in the original units.
    ridge:
        Relative regularisation of ``C`` (> 0), dimensionless.
    max_iter, tol, kmeans_method:
        Passed to :func:`saccade_learner.prototypes.kmeans_prototypes`.
    leafsize:
        kd-tree leaf size (speed only).
    chunk_size, n_jobs:
        Queries per batched solve, and threads for the chunks (-1: all cores) (speed only).
    random_state:
        Seed or ``numpy.random.Generator`` for the K-means start.

    Fitted attributes: ``prototype_inputs_ (K, 8)``, ``prototype_outputs_ (K, 4)``, ``scale_ (12,)``,
    ``metric_ (8, 8)`` and ``gain_`` (the neighbour metric ``z = M a``; ``gain_`` in px/deg),
    ``tree_`` (over ``(M a) / scale_[:8]`` of the prototypes), ``n_features_in_``, ``n_outputs_``,
    ``n_prototypes_``, ``kmeans_`` (the :class:`PrototypeResult` of the last ``fit``; ``None`` after ``load``).
    """

    def __init__(
        self,
        n_prototypes: int = 16000,
        n_neighbours: int = 40,
        kernel_scale: float = 1.0,
        local_model: LocalModel = "affine",
        standardize: bool = False,
        ridge: float = 1e-8,
        input_space: InputSpace = "motion",
        disparity_weight: float = 6.0,
        *,
        max_iter: int = 300,
        tol: float = 0.0,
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
        self.max_iter = max_iter
        self.tol = tol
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
                 "disparity_weight", "max_iter",
                 "tol", "kmeans_method", "leafsize", "chunk_size", "n_jobs", "random_state")  # fmt: skip
        return {name: getattr(self, name) for name in names}

    def _validate_params(self) -> None:
        def positive_int(name: str, minimum: int) -> None:
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < minimum:
                raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")

        positive_int("n_prototypes", 0)
        positive_int("n_neighbours", 1)
        positive_int("max_iter", 1)
        positive_int("leafsize", 1)
        positive_int("chunk_size", 1)
        if not (np.isfinite(self.kernel_scale) and self.kernel_scale > 0):
            raise ValueError(f"kernel_scale must be > 0, got {self.kernel_scale!r}")
        if not (np.isfinite(self.ridge) and self.ridge > 0):
            raise ValueError(f"ridge must be > 0 (it keeps degenerate neighbourhoods solvable), got {self.ridge!r}")
        if self.input_space not in _INPUT_SPACES:
            raise ValueError(f"input_space must be one of {_INPUT_SPACES}, got {self.input_space!r}")
        if not (np.isfinite(self.disparity_weight) and self.disparity_weight > 0):
            raise ValueError(f"disparity_weight must be > 0, got {self.disparity_weight!r}")
        if self.local_model not in _LOCAL_MODELS:
            raise ValueError(f"local_model must be one of {_LOCAL_MODELS}, got {self.local_model!r}")
        if isinstance(self.n_jobs, bool) or int(self.n_jobs) != self.n_jobs or self.n_jobs == 0 or self.n_jobs < -1:
            raise ValueError(f"n_jobs must be a positive integer or -1, got {self.n_jobs!r}")

    # --- learning ---------------------------------------------------------------------------

    def fit(self, inputs: npt.ArrayLike, outputs: npt.ArrayLike) -> ForwardModel:
        """Pick prototypes from ``inputs (N, 8)``, ``outputs (N, 4)`` by K-means in the joint space; build the tree."""
        self._validate_params()
        a = _check_array(inputs, N_INPUTS, "inputs")
        u = _check_array(outputs, N_OUTPUTS, "outputs")
        if a.shape[0] != u.shape[0]:
            raise ValueError(f"inputs {a.shape} and outputs {u.shape} must have the same number of rows")
        if a.shape[0] == 0:
            raise ValueError("cannot fit a forward model on 0 samples")
        self.gain_ = estimate_gain(a, u) if self.input_space == "motion" else 1.0
        self.metric_ = metric_matrix(self.input_space, self.gain_, float(self.disparity_weight))
        joint = np.hstack([a @ self.metric_.T, u])
        scale = joint.std(axis=0) if self.standardize else np.ones(N_INPUTS + N_OUTPUTS)
        scale = np.where(scale > 0, scale, 1.0)
        result = kmeans_prototypes(
            joint / scale, int(self.n_prototypes), max_iter=int(self.max_iter), tol=float(self.tol),
            method=self.kmeans_method, random_state=self.random_state,
        )  # fmt: skip
        prototypes = result.prototypes * scale
        self.scale_ = scale
        self.kmeans_: PrototypeResult | None = result
        self._set_prototypes(self._from_metric(prototypes[:, :N_INPUTS]), prototypes[:, N_INPUTS:])
        return self

    def _to_metric(self, inputs: FloatArray) -> FloatArray:
        """Inputs ``(n, 8)`` in the neighbour metric: ``z = M a``, divided by ``scale_``."""
        return (inputs @ self.metric_.T) / self.scale_[:N_INPUTS]

    def _from_metric(self, z: FloatArray) -> FloatArray:
        """Inverse of ``M a`` (without the scale): metric-space inputs back to ``(s(t), s(t+1), p_l, p_r)``."""
        return np.linalg.solve(self.metric_, z.T).T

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
        written earlier in the same call; the memory size stays fixed. The tree is rebuilt.
        """
        self._check_fitted()
        a = _check_array(inputs, N_INPUTS, "inputs")
        u = _check_array(outputs, N_OUTPUTS, "outputs")
        if a.shape[0] != u.shape[0]:
            raise ValueError(f"inputs {a.shape} and outputs {u.shape} must have the same number of rows")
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
            return self._predict_chunk(queries)
        chunks = [queries[i : i + size] for i in range(0, queries.shape[0], size)]
        threads = (os.cpu_count() or 1) if self.n_jobs == -1 else int(self.n_jobs)
        if threads == 1:
            return np.vstack([self._predict_chunk(c) for c in chunks])
        with ThreadPoolExecutor(max_workers=min(threads, len(chunks))) as pool:
            return np.vstack(list(pool.map(self._predict_chunk, chunks)))

    def _predict_chunk(self, queries: FloatArray) -> FloatArray:
        """Batched eqs. 6-10 for scaled ``queries (m, 8)``."""
        d = min(int(self.n_neighbours), self.n_prototypes_)
        dist, idx = self.tree_.query(queries, k=d)
        dist, idx = dist.reshape(queries.shape[0], d), idx.reshape(queries.shape[0], d)
        w, sigma = _kernel_weights(dist, float(self.kernel_scale))
        m = queries.shape[0]
        if self.local_model == "average":
            average: FloatArray = np.matmul(w[:, None, :], self.prototype_outputs_[idx])[:, 0]
            return average
        x = self._scaled_inputs[idx]
        if self.local_model == "affine":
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
            if self.local_model == "average":
                out[m] = w @ responses / w.sum()
                continue
            if self.local_model == "affine":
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
            out[m] = beta[0] if self.local_model == "affine" else (query / spread) @ beta
        return out

    # --- persistence ------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write hyper-parameters, prototypes and scale to one ``.npz`` file, atomically; returns the path."""
        self._check_fitted()
        params = self.get_params()
        if not (params["random_state"] is None or isinstance(params["random_state"], int)):
            params["random_state"] = None  # a Generator has no portable form; it only seeded the K-means start
        arrays = {
            "format": np.array(_FORMAT_NAME),
            "format_version": np.array(FORMAT_VERSION),
            "params": np.array(json.dumps(params, sort_keys=True)),
            "prototype_inputs": self.prototype_inputs_,
            "prototype_outputs": self.prototype_outputs_,
            "scale": self.scale_,
            "gain": np.array(self.gain_),
        }

        def write(stream: BinaryIO) -> None:
            np.savez(stream, **arrays)  # type: ignore[arg-type]

        return atomic_write(path, write)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ForwardModel:
        """Read a model written by :meth:`save`; raises :class:`ModelFileError` naming the file and the problem."""
        file = Path(path)
        try:
            with np.load(file, allow_pickle=False) as archive:
                contents = {name: archive[name] for name in archive.files}
        except (OSError, EOFError, ValueError, zipfile.BadZipFile, zipfile.LargeZipFile) as err:
            raise ModelFileError(f"{file}: cannot read a forward-model file: {err}") from err
        for name in ("format", "format_version", "params", "prototype_inputs", "prototype_outputs", "scale"):
            if name not in contents:
                raise ModelFileError(f"{file}: not a forward-model file (no '{name}' array)")
        if contents["format"].shape != () or str(contents["format"]) != _FORMAT_NAME:
            raise ModelFileError(f"{file}: not a forward-model file (format {contents['format']!r})")
        version = contents["format_version"]
        if version.shape != () or int(version) != FORMAT_VERSION:
            raise ModelFileError(f"{file}: forward-model format version {version}, this reader supports {FORMAT_VERSION}")
        try:
            model = cls(**json.loads(str(contents["params"])))
        except (ValueError, TypeError) as err:
            raise ModelFileError(f"{file}: invalid hyper-parameters: {err}") from err
        pin, pout, scale = contents["prototype_inputs"], contents["prototype_outputs"], contents["scale"]
        k = pin.shape[0] if pin.ndim == 2 else -1
        if pin.shape != (k, N_INPUTS) or pout.shape != (k, N_OUTPUTS) or scale.shape != (N_INPUTS + N_OUTPUTS,) or k < 1:
            raise ModelFileError(
                f"{file}: inconsistent arrays: prototype_inputs {pin.shape}, prototype_outputs {pout.shape}, scale {scale.shape}"
            )
        if not (np.all(np.isfinite(pin)) and np.all(np.isfinite(pout)) and np.all(np.isfinite(scale)) and np.all(scale > 0)):
            raise ModelFileError(f"{file}: prototypes or scale contain NaN, inf or non-positive scales")
        model.scale_ = scale.astype(np.float64)
        gain = float(contents["gain"]) if "gain" in contents else 1.0
        if not (np.isfinite(gain) and gain > 0):
            raise ModelFileError(f"{file}: the motion gain must be a positive number, got {gain!r}")
        model.gain_ = gain
        model.metric_ = metric_matrix(model.input_space, gain, float(model.disparity_weight))
        model.kmeans_ = None
        model._set_prototypes(pin, pout)
        return model

    def __repr__(self) -> str:
        fitted = f", n_prototypes_={self.n_prototypes_}" if hasattr(self, "tree_") else ""
        return f"ForwardModel(n_prototypes={self.n_prototypes}, n_neighbours={self.n_neighbours}, " \
               f"kernel_scale={self.kernel_scale}, local_model={self.local_model!r}{fitted})"  # fmt: skip
