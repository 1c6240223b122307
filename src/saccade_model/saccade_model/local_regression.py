"""The locally weighted regression of :class:`~saccade_model.forward_model.ForwardModel` (paper eqs. 6-10), batched.

:func:`metric_matrix` is the neighbour metric ``z = M a`` (the forward model's docstring).
:func:`predict_local` answers queries already in the neighbour metric from the ``D`` nearest prototypes:
Gaussian weights (eq. 7) with the kernel scale of eq. 8, then the local model (``"affine"``,
``"linear"`` or ``"average"``: the forward model's docstring). :func:`predict_local_reference` is the
same maths one query at a time in plain form, solved by SVD (tests and benchmarks only). Pure: numpy
and a ``scipy.spatial.cKDTree``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

__all__ = ["LOCAL_MODELS", "N_INPUTS", "N_OUTPUTS", "kernel_weights", "metric_matrix", "predict_local", "predict_local_reference"]

FloatArray = npt.NDArray[np.float64]
N_INPUTS = 8
N_OUTPUTS = 4
LOCAL_MODELS = ("affine", "linear", "average")


def metric_matrix(input_space: str, gain: float = 1.0, disparity_weight: float = 1.0) -> FloatArray:
    """The ``(8, 8)`` map from inputs ``a`` to the metric space ``z = M a``: the identity for ``"paper"``; for
    ``"motion"``, ``z = (s(t), g (s(t+1) - s(t)), (p_l + p_r) / 2, w (p_l - p_r))``."""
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


def kernel_weights(distances: FloatArray, kernel_scale: float) -> tuple[FloatArray, FloatArray]:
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


def predict_local(
    tree: cKDTree,
    inputs: FloatArray,
    outputs: FloatArray,
    queries: FloatArray,
    n_neighbours: int,
    kernel_scale: float,
    ridge: float,
    local_model: str,
) -> FloatArray:
    """Batched eqs. 6-10 for ``queries (m, 8)`` in the metric of the prototypes' ``inputs (K, 8)`` (indexed by ``tree``)
    with ``outputs (K, 4)``; ``n_neighbours`` at most ``K``."""
    d = n_neighbours
    dist, idx = tree.query(queries, k=d)
    dist, idx = dist.reshape(queries.shape[0], d), idx.reshape(queries.shape[0], d)
    w, sigma = kernel_weights(dist, kernel_scale)
    m = queries.shape[0]
    if local_model == "average":
        average: FloatArray = np.matmul(w[:, None, :], outputs[idx])[:, 0]
        return average
    x = inputs[idx]
    if local_model == "affine":
        # u_d ≈ b + C (a_d - a) / sigma, solved centred on the weighted means (well conditioned even
        # when the neighbours' states barely vary); the offset b, the prediction, is u_mean - x_mean C
        np.subtract(x, queries[:, None, :], out=x)
        x /= np.where(sigma > 0, sigma, 1.0)[:, None, None]
        u = outputs[idx]
        x_mean = np.matmul(w[:, None, :], x)  # (m, 1, 8)
        u_mean = np.matmul(w[:, None, :], u)  # (m, 1, 4)
        system = np.empty((m, d, N_INPUTS + N_OUTPUTS))
        np.subtract(x, x_mean, out=system[:, :, :N_INPUTS])
        np.subtract(u, u_mean, out=system[:, :, N_INPUTS:])
        c = _weighted_solve(system, w, N_INPUTS, ridge)
        offset: FloatArray = (u_mean - np.matmul(x_mean, c))[:, 0]
        return offset
    # rows [a_d / s | u_d], s the weighted RMS norm of the a_d: the paper's u = C a
    spread = np.sqrt(np.einsum("md,mdi,mdi->m", w, x, x))
    spread = np.where(spread > 0, spread, 1.0)
    system = np.empty((m, d, N_INPUTS + N_OUTPUTS))
    np.divide(x, spread[:, None, None], out=system[:, :, :N_INPUTS])
    system[:, :, N_INPUTS:] = outputs[idx]
    c = _weighted_solve(system, w, N_INPUTS, ridge)
    linear: FloatArray = np.matmul((queries / spread[:, None])[:, None, :], c)[:, 0]
    return linear


def predict_local_reference(
    tree: cKDTree,
    inputs: FloatArray,
    outputs: FloatArray,
    queries: FloatArray,
    n_neighbours: int,
    kernel_scale: float,
    ridge: float,
    local_model: str,
) -> FloatArray:
    """:func:`predict_local` one query at a time in plain form (tests and benchmarks only).

    Unnormalised weights of eq. 7 and, for the regressions, the weighted least-squares problem with
    its ridge rows (``"affine"``: offset unpenalised, 9 coefficients, not centred) solved per query by
    SVD (``numpy.linalg.lstsq``) rather than by normal equations.
    """
    d = n_neighbours
    out = np.empty((queries.shape[0], N_OUTPUTS))
    for m, query in enumerate(queries):
        dist, idx = tree.query(query, k=d)
        dist, idx = np.atleast_1d(dist), np.atleast_1d(idx)
        sigma = kernel_scale * np.mean(dist[: max(1, d // 2)])
        w = np.exp(-0.5 * dist**2 / sigma**2) if sigma > 0 else (dist == 0).astype(float)
        neighbours, responses = inputs[idx], outputs[idx]
        if local_model == "average":
            out[m] = w @ responses / w.sum()
            continue
        if local_model == "affine":
            spread = sigma if sigma > 0 else 1.0
            design = np.hstack([np.ones((d, 1)), (neighbours - query) / spread])
            penalised = np.arange(1, 1 + N_INPUTS)
        else:
            spread = np.sqrt(w @ np.sum(neighbours**2, axis=1) / w.sum()) or 1.0
            design = neighbours / spread
            penalised = np.arange(N_INPUTS)
        # weighted rows, plus one ridge row per penalised coefficient, solved by SVD least squares
        ridge_rows = np.zeros((penalised.size, design.shape[1]))
        ridge_rows[np.arange(penalised.size), penalised] = np.sqrt(ridge * w.sum())
        lhs = np.vstack([np.sqrt(w)[:, None] * design, ridge_rows])
        rhs = np.vstack([np.sqrt(w)[:, None] * responses, np.zeros((penalised.size, N_OUTPUTS))])
        beta = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        out[m] = beta[0] if local_model == "affine" else (query / spread) @ beta
    return out
