"""A direct inverse learner of eq. 1 that gets one sample per saccade: the sample-efficiency baseline.

Learners of the inverse map ``(s(t), p_l(t), p_r(t)) -> s(t+1)`` (paper eq. 1), such as the
reinforcement learners the paper cites, obtain **one** observation per trial: the state that was
tried for one feature. To give such a learner the same exploratory saccades as the forward model,
:func:`inverse_samples` takes from each saccade of a sample set the one motion vector whose
after-position best centres its feature (smallest ``||p_l(t+1) + p_r(t+1)||``, eq. 2) and makes it
the sample ``(s(t), p_l(t), p_r(t)) -> s(t+1)``; the residual error of that vector is kept (the
sample is only as good as the best-centred feature of the saccade).

Regression (6-D -> 2-D), :class:`DirectInverseLearner`. Inputs are standardised (each of pan, tilt,
x_l, y_l, x_r, y_r divided by its training standard deviation after removing its mean) and the
regressor predicts the gaze displacement ``s(t+1) - s(t)``, which for a fixed feature depends
almost only on the pixels; the result is clipped to the head limits. Methods:

* ``"local_linear"`` (default): locally weighted affine least squares centred at the query over its
  ``D`` nearest samples, Gaussian weights with ``sigma = r * mean of the D/2 nearest distances``
  and a small ridge on the slopes: the same estimator as the forward model (eqs. 6-8), so the two
  learners differ only in what they learn from. With a few hundred samples in 6-D a weighted mean
  (``"knn"``) is biased by neighbours that are tens of pixels away; the local hyperplane follows the
  near-linear pixel-to-angle relation and extrapolates at the edges of the data. Trained on the 300
  DS1 saccades of the simulated head and tested on the samples of the held-out saccades 301-600, its
  median error was 1.8° against 2.1° (``"linear"``) and 3.7° (``"knn"``, D = 40; 3.3° with D = 10).
* ``"knn"``: scikit-learn ``KNeighborsRegressor(weights="distance")`` on the standardised inputs.
* ``"linear"``: one global ridge regression (scikit-learn ``Ridge``), the smallest model.

Units: states degrees, pixels centred (origin at the image centre), displacements degrees.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from saccade_controller.planning import PolicyPlanner
from saccade_core.head import HeadLimits
from saccade_core.validation import centred_pixel, finite_array, finite_state, integer, positive_number
from saccade_model.gain import estimate_gain
from saccade_model.samples import SampleSet

__all__ = ["DirectInverseLearner", "inverse_samples"]

FloatArray = npt.NDArray[np.float64]
Method = Literal["local_linear", "knn", "linear"]
_METHODS = ("local_linear", "knn", "linear")


def inverse_samples(samples: SampleSet) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One sample per saccade: ``inputs (N, 6) = (s(t), p_l(t), p_r(t))``, ``targets (N, 2) = s(t+1)``, ``residual (N,)`` px.

    Saccades without motion vectors give none (``N`` <= ``samples.n_saccades``).
    """
    if not isinstance(samples, SampleSet):
        raise TypeError(f"samples must be a SampleSet, got {type(samples).__name__}")
    inputs, targets, residual = [], [], []
    for record in samples.records:
        if record.n_samples == 0:
            continue
        after = record.points[:, 4:6] + record.points[:, 6:8]
        error = np.hypot(after[:, 0], after[:, 1])
        k = int(np.argmin(error))
        inputs.append(np.concatenate([record.start, record.points[k, :4]]))
        targets.append(np.array(record.end, dtype=np.float64))
        residual.append(float(error[k]))
    if not inputs:
        return np.empty((0, 6)), np.empty((0, 2)), np.empty(0)
    return np.array(inputs), np.array(targets), np.array(residual)


class DirectInverseLearner:
    """Regression of eq. 1 from one sample per saccade (see the module docstring).

    Parameters
    ----------
    limits
        Head limits; targets are clipped into them.
    method
        ``"local_linear"`` [default], ``"knn"`` or ``"linear"``.
    n_neighbours
        ``D`` for ``local_linear`` and ``knn`` [40] (fewer when there are fewer samples).
    kernel_scale
        ``r`` of the Gaussian weights of ``local_linear`` [1.0].
    ridge
        Ridge on the standardised slopes (``local_linear``, relative to the summed weights; ``linear``: sklearn ``alpha``) [1e-3].

    Fitted attributes: ``inputs_ (N, 6)``, ``displacements_ (N, 2)``, ``residual_ (N,)`` px,
    ``mean_ (6,)``, ``scale_ (6,)``, ``n_samples_``.
    """

    def __init__(
        self,
        limits: HeadLimits,
        method: Method = "local_linear",
        n_neighbours: int = 40,
        kernel_scale: float = 1.0,
        ridge: float = 1e-3,
    ) -> None:
        if not isinstance(limits, HeadLimits):
            raise TypeError(f"limits must be a HeadLimits, got {type(limits).__name__}")
        if method not in _METHODS:
            raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
        self.limits = limits
        self.method: Method = method
        self.n_neighbours = integer("n_neighbours", n_neighbours, minimum=1)
        self.kernel_scale = positive_number("kernel_scale", kernel_scale)
        self.ridge = positive_number("ridge", ridge)

    def fit(self, samples: SampleSet) -> DirectInverseLearner:
        """Fit on one sample per saccade of ``samples`` (:func:`inverse_samples`); ``pixels_per_degree_`` is the
        median image motion per degree of all their motion vectors."""
        inputs, targets, residual = inverse_samples(samples)
        self.fit_arrays(inputs, targets, residual)
        self.pixels_per_degree_ = estimate_gain(samples.inputs, samples.outputs) if samples.n_samples else math.nan
        return self

    def fit_arrays(self, inputs: npt.ArrayLike, targets: npt.ArrayLike, residual: npt.ArrayLike | None = None) -> DirectInverseLearner:
        """Fit on ``inputs (N, 6) = (s(t), p_l(t), p_r(t))`` and ``targets (N, 2) = s(t+1)``."""
        x = finite_array("inputs", inputs, 6, what="(s(t), p_l(t), p_r(t))")
        y = finite_array("targets", targets, 2, what="(s(t+1))")
        if y.shape[0] != x.shape[0]:
            raise ValueError(f"inputs (N, 6) and targets (N, 2) must have as many rows, got {x.shape} and {y.shape}")
        if x.shape[0] < 2:
            raise ValueError(f"need at least 2 samples (saccades with motion vectors), got {x.shape[0]}")
        self.inputs_ = x.copy()
        self.displacements_ = y - x[:, :2]
        self.residual_ = np.full(x.shape[0], np.nan) if residual is None else np.asarray(residual, dtype=np.float64).copy()
        self.mean_ = x.mean(axis=0)
        scale = x.std(axis=0)
        self.scale_ = np.where(scale > 0, scale, 1.0)
        self.n_samples_ = int(x.shape[0])
        self.pixels_per_degree_ = math.nan
        z = (x - self.mean_) / self.scale_
        if self.method == "local_linear":
            self._tree = cKDTree(z)
            self._z = z
        elif self.method == "knn":
            from sklearn.neighbors import KNeighborsRegressor  # noqa: PLC0415

            self._sk = KNeighborsRegressor(n_neighbors=min(self.n_neighbours, self.n_samples_), weights="distance").fit(z, self.displacements_)
        else:
            from sklearn.linear_model import Ridge  # noqa: PLC0415

            self._sk = Ridge(alpha=self.ridge).fit(z, self.displacements_)
        return self

    def _local_linear(self, z: FloatArray) -> FloatArray:
        d = min(self.n_neighbours, self.n_samples_)
        dist, idx = self._tree.query(z, k=d)
        dist, idx = dist.reshape(z.shape[0], d), idx.reshape(z.shape[0], d)
        sigma = self.kernel_scale * dist[:, : max(1, d // 2)].mean(axis=1)
        sigma = np.where(sigma > 0, sigma, 1.0)
        w = np.exp(-0.5 * (dist**2 - dist[:, :1] ** 2) / sigma[:, None] ** 2)
        w /= w.sum(axis=1, keepdims=True)
        x = (self._z[idx] - z[:, None, :]) / sigma[:, None, None]  # (m, d, 6)
        y = self.displacements_[idx]  # (m, d, 2)
        x_mean = np.einsum("md,mdi->mi", w, x)
        y_mean = np.einsum("md,mdi->mi", w, y)
        xc, yc = x - x_mean[:, None, :], y - y_mean[:, None, :]
        gram = np.einsum("md,mdi,mdj->mij", w, xc, xc) + self.ridge * np.eye(6)
        cross = np.einsum("md,mdi,mdj->mij", w, xc, yc)
        slope = np.linalg.solve(gram, cross)  # (m, 6, 2)
        out: FloatArray = y_mean - np.einsum("mi,mij->mj", x_mean, slope)
        return out

    def predict_displacement(self, inputs: npt.ArrayLike) -> FloatArray:
        """Predicted ``s(t+1) - s(t)`` ``(M, 2)`` degrees for ``inputs (M, 6)`` (unclipped)."""
        if not hasattr(self, "n_samples_"):
            raise ValueError("this DirectInverseLearner is not fitted yet: call fit(sample_set) first")
        x = np.asarray(inputs, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != 6 or not np.all(np.isfinite(x)):
            raise ValueError(f"inputs must be a finite (M, 6) array (s(t), p_l(t), p_r(t)), got shape {x.shape}")
        z = (x - self.mean_) / self.scale_
        if self.method == "local_linear":
            return self._local_linear(z)
        return np.asarray(self._sk.predict(z), dtype=np.float64).reshape(-1, 2)

    def target(self, state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike) -> tuple[float, float]:
        """Target ``(pan, tilt)`` degrees, clipped to the limits, for a feature at centred ``p_left``, ``p_right`` px seen at ``state``."""
        s = finite_state("state", state)
        x = np.concatenate([s, centred_pixel("p_left", p_left), centred_pixel("p_right", p_right)])[None, :]
        goal = s + self.predict_displacement(x)[0]
        return self.limits.clip(float(goal[0]), float(goal[1]))

    @staticmethod
    def expect(state: npt.ArrayLike, p_left: npt.ArrayLike, p_right: npt.ArrayLike, states: npt.ArrayLike) -> FloatArray:
        """Where the learner expects the feature after its saccade: centred, ``p_l = -p_r``, the disparity kept
        (it predicts no motion, only the goal): ``(M, 4)`` px for each of ``states (M, 2)``."""
        half = 0.5 * (np.asarray(p_left, dtype=np.float64).reshape(2) - np.asarray(p_right, dtype=np.float64).reshape(2))
        n = np.asarray(states, dtype=np.float64).reshape(-1, 2).shape[0]
        return np.tile(np.concatenate([half, -half]), (n, 1))

    def planner(self) -> PolicyPlanner:
        """This learner as a planner for :func:`saccade_controller.centring.centre_feature` (corrections included)."""
        if not math.isfinite(getattr(self, "pixels_per_degree_", math.nan)):
            raise ValueError("the planner needs pixels_per_degree_: fit(samples) on a sample set with motion vectors")
        return PolicyPlanner(self.target, self.expect, self.pixels_per_degree_)

    def __repr__(self) -> str:
        fitted = f", n_samples_={self.n_samples_}" if hasattr(self, "n_samples_") else ""
        return f"DirectInverseLearner(method={self.method!r}, n_neighbours={self.n_neighbours}{fitted})"
