"""Which motion vectors a saccade explains: a robust consensus of the whole view, per saccade.

One saccade turns the cameras rigidly, so every feature of the static scene moves by one smooth map
of its image position (the turn, seen through the lens), plus a parallax that grows with its inverse
depth, which its stereo disparity measures. Things that move on their own (people, doors, carried
objects), things fixed to the head (a cable, a gripper in view) and false matches do not follow that
map. This module fits the map of each camera robustly to all the motion vectors of one saccade and
keeps the vectors it explains, before they reach a sample set or the prototypes.

The map, per camera ``c`` (positions and disparity normalised by half the image width)::

    p_c(t+1) = P_k(p_c(t)) + d * (b_0 + b_1 x_c(t) + b_2 y_c(t))

with ``P_k`` a polynomial of degree ``k`` (1 to 3, the most the vectors support) in both coordinates and
``d = x_l(t) - x_r(t)`` the stereo disparity. The parallax coefficients ``b`` have a Gaussian prior of
standard deviation ``parallax_prior * theta`` (pixels of parallax per pixel of disparity; ``theta`` the
gaze shift in radians): a camera at distance ``r`` from the axes moves by about ``r * theta`` in a turn,
and its parallax per disparity is that over the baseline, so the prior says "cameras within about
``parallax_prior`` baselines of the axes", and the fit never lets it exceed ``parallax_bound`` times
that anywhere in the view. Without them, in a room whose disparity varies smoothly over the image,
the parallax terms could bend to a compact group moving on its own (a person walking past).

The fit starts twice, from least median of squares over random minimal samples (no threshold,
robust to almost half the vectors being wrong) and from a Huber fit of all the vectors (which spans
several depth layers); each is refined by Tukey-biweight reweighted least squares at rising degree,
and the map that explains more vectors is kept. A vector is explained when the largest of its four
residuals is within ``outlier_factor`` robust standard deviations of the explained ones (and always
within ``min_residual_px``).

Before the fit, a vector that stays put while the view moves is set aside: when the saccade moves
the vectors by a median ``M`` of at least ``10 * min_residual_px``, one moving less than
``stationary_fraction * M`` in either camera is on something fixed to the head (a static point keeps
still in the image only on a rotation axis, which does not pass through what a pan-tilt head sees).
Units: centred pixels, degrees. Pure: numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_core.units import radians
from saccade_core.validation import finite_array, integer, number_in_range

__all__ = ["DEFAULT_CONSENSUS", "ConsensusOptions", "ConsensusResult", "SaccadeMap", "saccade_consensus"]

FloatArray = npt.NDArray[np.float64]
_TUKEY = 4.685  # biweight constant for 95 % efficiency under Gaussian noise
_HUBER = 1.345  # Huber constant for 95 % efficiency under Gaussian noise
_MAD = 1.4826  # MAD -> standard deviation under Gaussian noise
_SAMPLES_PER_PARAMETER = 5  # vectors per fitted coefficient before a degree is used
_N_PARALLAX = 3
_CORNERS = np.array([[1.0, x, y] for x in (-1.0, 0.0, 1.0) for y in (-0.75, 0.0, 0.75)])  # (1, x, y) across a 4:3 view


@dataclass(frozen=True)
class ConsensusOptions:
    """How strict the consensus is (module docstring; the defaults are in robust standard deviations or
    relative to the saccade, so they hold for any rig).

    ``outlier_factor``: a vector whose largest residual exceeds this many robust standard deviations of
    the explained vectors is not explained. ``min_residual_px``: residuals within this are always
    explained (SIFT locates a keypoint to a fraction of a pixel; the map's own approximation error).
    ``stationary_fraction``: a vector moving less than this share of the saccade's median motion is on
    something fixed to the head. ``parallax_prior``: the prior scale of the parallax per disparity per
    radian of gaze shift (cameras within about this many baselines of the axes); ``parallax_bound``: its hard
    limit (no camera farther than this many baselines from the axes). ``max_degree``: the
    highest polynomial degree of the map. ``n_starts``: random minimal samples of the least-median start.
    ``iterations``: reweighting rounds. ``min_vectors``: below this many vectors nothing is judged (all kept).
    """

    outlier_factor: float = 5.0
    min_residual_px: float = 2.0
    stationary_fraction: float = 0.1
    parallax_prior: float = 1.0
    parallax_bound: float = 2.0
    max_degree: int = 3
    n_starts: int = 96
    iterations: int = 10
    min_vectors: int = 5

    def __post_init__(self) -> None:
        number_in_range("outlier_factor", self.outlier_factor, 1.0, 100.0)
        number_in_range("min_residual_px", self.min_residual_px, 0.0, math.inf)
        number_in_range("stationary_fraction", self.stationary_fraction, 0.0, 1.0)
        number_in_range("parallax_prior", self.parallax_prior, 0.0, math.inf, low_open=True)
        number_in_range("parallax_bound", self.parallax_bound, self.parallax_prior, math.inf)
        integer("max_degree", self.max_degree, 1, 3)
        integer("n_starts", self.n_starts, 1)
        integer("iterations", self.iterations, 1)
        integer("min_vectors", self.min_vectors, 4)


DEFAULT_CONSENSUS = ConsensusOptions()


@dataclass(frozen=True, eq=False)
class SaccadeMap:
    """One saccade's fitted map of each camera (module docstring): where a static feature seen at ``p_l(t), p_r(t)``
    is after the saccade."""

    degree: int
    parallax: bool
    scale: float  # half the image width [px]: positions and disparity are normalised by it
    left: FloatArray  # (m, 2) coefficients of the left camera's map
    right: FloatArray  # (m, 2) the right camera's

    def predict(self, before: npt.ArrayLike) -> FloatArray:
        """``(n, 4)`` predicted ``p_l(t+1), p_r(t+1)`` of the static features seen at ``before (n, 4)``
        (``p_l(t), p_r(t)``, centred px)."""
        p = finite_array("before", before, 4, what="(p_l(t), p_r(t))")
        left, right = _designs(p, self.scale, self.degree, self.parallax)
        return np.hstack([left @ self.left, right @ self.right])


@dataclass(frozen=True, eq=False)
class ConsensusResult:
    """Which vectors one saccade explains (``inliers``), and how well its map fits them."""

    inliers: npt.NDArray[np.bool_]  # (n,)
    residual_px: FloatArray  # (n,) largest of the four residuals of each vector (inf: set aside as stationary)
    scale_px: float  # robust standard deviation of the explained vectors' residuals
    degree: int  # polynomial degree of the map used (0: nothing judged)
    n_stationary: int  # vectors set aside as fixed to the head
    message: str
    map: SaccadeMap | None = None  # the fitted map (None: nothing judged)
    limit_px: float = math.inf  # the largest residual of an explained vector

    @property
    def n_vectors(self) -> int:
        return int(self.inliers.shape[0])

    @property
    def n_rejected(self) -> int:
        return int(self.n_vectors - np.count_nonzero(self.inliers))

    @property
    def rejected_fraction(self) -> float:
        return self.n_rejected / self.n_vectors if self.n_vectors else 0.0


def _monomials(x: FloatArray, y: FloatArray, degree: int) -> list[FloatArray]:
    return [x**i * y ** (d - i) for d in range(degree + 1) for i in range(d, -1, -1)]


def _designs(points: FloatArray, scale: float, degree: int, parallax: bool) -> tuple[FloatArray, FloatArray]:
    """Design matrices ``(n, m)`` of the left and the right camera's map at the positions before, ``points[:, :4]``
    (the monomials of each camera's normalised position, then the parallax columns: the disparity times ``(1, x, y)``)."""
    disparity = (points[:, 0] - points[:, 2]) / scale
    out = []
    for cam in (0, 2):
        x, y = points[:, cam] / scale, points[:, cam + 1] / scale
        columns = _monomials(x, y, degree)
        if parallax:
            columns += [disparity, disparity * x, disparity * y]
        out.append(np.column_stack(columns))
    return out[0], out[1]


class _View:
    """One saccade's vectors, normalised, with the map's design and its weighted fit."""

    def __init__(self, points: FloatArray, scale: float, parallax_sd_px: float, parallax_bound_px: float) -> None:
        self.points = points
        self.scale = scale
        self.parallax_sd_px = parallax_sd_px  # prior standard deviation of each parallax coefficient [px]
        self.parallax_bound_px = parallax_bound_px  # the most parallax per normalised disparity anywhere in view [px]
        self._designs: dict[tuple[int, bool], tuple[FloatArray, FloatArray]] = {}

    def designs(self, degree: int, parallax: bool) -> tuple[FloatArray, FloatArray]:
        """Design matrices ``(n, m)`` of the left and the right camera's map (parallax columns last), made once each."""
        key = (degree, parallax)
        if key not in self._designs:
            self._designs[key] = self._make_designs(degree, parallax)
        return self._designs[key]

    def _make_designs(self, degree: int, parallax: bool) -> tuple[FloatArray, FloatArray]:
        return _designs(self.points, self.scale, degree, parallax)

    def residuals(self, degree: int, parallax: bool, weights: FloatArray, sigma: float) -> FloatArray:
        """Largest absolute residual ``(n,)`` [px] of each vector under the map fitted by weighted least squares, the
        parallax coefficients shrunk by their prior (residual noise ``sigma`` px) and held within their bound."""
        return self.fitted(degree, parallax, weights, sigma)[0]

    def fitted(self, degree: int, parallax: bool, weights: FloatArray, sigma: float) -> tuple[FloatArray, SaccadeMap]:
        """:meth:`residuals` and the map they are residuals of."""
        root = np.sqrt(weights)[:, None]
        residual = np.empty((self.points.shape[0], 4))
        coefs = []
        for design, cols, out in zip(self.designs(degree, parallax), (slice(4, 6), slice(6, 8)), (slice(0, 2), slice(2, 4))):
            system, target = design * root, self.points[:, cols] * root
            coef = self._fit(system, target, parallax, sigma)
            coefs.append(coef)
            residual[:, out] = design @ coef - self.points[:, cols]
        return np.asarray(np.abs(residual).max(axis=1), dtype=np.float64), SaccadeMap(degree, parallax, self.scale, coefs[0], coefs[1])

    def _fit(self, system: FloatArray, target: FloatArray, parallax: bool, sigma: float) -> FloatArray:
        """Least squares with the parallax prior as extra rows (``sigma / prior_sd`` on each parallax coefficient, target
        0), its weight raised until the parallax per disparity stays within the bound everywhere in the view."""
        gram, moment = system.T @ system, system.T @ target  # normal equations: the designs are small and well scaled
        if not parallax:
            return _solve(gram, moment)
        strength = max(sigma, 1e-6) / self.parallax_sd_px
        for _ in range(8):
            prior = gram.copy()
            prior[-_N_PARALLAX:, -_N_PARALLAX:] += np.eye(_N_PARALLAX) * strength**2
            coef = _solve(prior, moment)
            b = coef[-_N_PARALLAX:]  # (3, 2): parallax per normalised disparity at (1, x, y)
            steepest = float(np.max(np.hypot(*(_CORNERS @ b).T)))  # over the view's corners and centre
            if steepest <= self.parallax_bound_px:
                break
            strength *= 2.0 * steepest / self.parallax_bound_px
        return coef

    def least_median_start(self, n_starts: int, rng: np.random.Generator) -> FloatArray:
        """Residuals ``(n,)`` of the affine map of the random minimal sample (three vectors) with the least median
        residual: robust to almost half the vectors being wrong, with no threshold."""
        designs = self.designs(1, False)
        n = self.points.shape[0]
        picks = np.array([rng.choice(n, 3, replace=False) for _ in range(n_starts)])  # (S, 3)
        residual = np.zeros((n_starts, n))
        usable = np.ones(n_starts, bool)
        for design, cols in zip(designs, (slice(4, 6), slice(6, 8))):
            a, b = design[picks], self.points[picks, cols]  # (S, 3, 3), (S, 3, 2)
            ok = np.abs(np.linalg.det(a)) > 1e-12  # three collinear features give no affine map
            usable &= ok
            coef = np.zeros((n_starts, 3, 2))
            coef[ok] = np.linalg.solve(a[ok], b[ok])
            gap = design @ coef  # (S, n, 2): every start's prediction, one batched GEMM (an einsum of it takes 20x as long)
            gap -= self.points[None, :, cols]
            np.abs(gap, out=gap)
            residual = np.maximum(residual, gap.max(axis=2))
        if not usable.any():
            return np.zeros(n)
        return np.asarray(residual[int(np.argmin(np.where(usable, np.median(residual, axis=1), np.inf)))], dtype=np.float64)

    def huber_start(self, opts: ConsensusOptions) -> FloatArray:
        """Residuals ``(n,)`` of the richest map the vectors support, fitted to all of them by Huber reweighting."""
        degree, parallax = _degree_for(self.points.shape[0], opts.max_degree)
        weights = np.ones(self.points.shape[0])
        residual = self.residuals(degree, parallax, weights, opts.min_residual_px)
        for _ in range(5):
            sigma = max(_MAD * float(np.median(residual)), 1e-6)
            weights = np.minimum(1.0, _HUBER * sigma / np.maximum(residual, 1e-12))
            residual = self.residuals(degree, parallax, weights, sigma)
        return residual

    def refine(self, residual: FloatArray, opts: ConsensusOptions) -> tuple[FloatArray, float, SaccadeMap | None]:
        """Tukey-biweight reweighted fits from ``residual``, the scale shrinking by at most half a round (so vectors the
        start explained badly, another depth layer or the lens' edge, stay in while the richer maps learn them;
        outliers get no weight). Returns the final residuals, scale and map (None: too few vectors to fit one)."""
        floor = opts.min_residual_px / opts.outlier_factor  # the smallest scale worth resolving
        sigma = max(_MAD * float(np.median(residual)), floor)
        fitted: SaccadeMap | None = None
        for _ in range(opts.iterations):
            weights = np.clip(1.0 - (residual / (_TUKEY * sigma)) ** 2, 0.0, None) ** 2
            support = int(np.count_nonzero(weights > 0))
            if support < 3:
                break
            residual, fitted = self.fitted(*_degree_for(support, opts.max_degree), weights, sigma)
            sigma = max(_MAD * float(np.median(residual[weights > 0])), 0.5 * sigma, floor)
        return residual, sigma, fitted


def _solve(gram: FloatArray, moment: FloatArray) -> FloatArray:
    """The least-squares coefficients from the normal equations ``gram x = moment`` (a tiny ridge keeps a degenerate
    view, e.g. features on one line, solvable)."""
    ridge = 1e-10 * max(float(np.trace(gram)), 1.0) / gram.shape[0]
    try:
        return np.asarray(np.linalg.solve(gram + ridge * np.eye(gram.shape[0]), moment))
    except np.linalg.LinAlgError:
        return np.asarray(np.linalg.lstsq(gram, moment, rcond=None)[0])


def _degree_for(n: int, max_degree: int) -> tuple[int, bool]:
    """The highest degree (and whether the parallax terms) that ``n`` vectors support."""
    for degree in range(max_degree, 0, -1):
        if n >= _SAMPLES_PER_PARAMETER * ((degree + 1) * (degree + 2) // 2 + _N_PARALLAX):
            return degree, True
    return 1, False


def _stationary(points: FloatArray, opts: ConsensusOptions) -> tuple[npt.NDArray[np.bool_], float]:
    """Which vectors keep still while the view moves (module docstring), and the view's median motion [px]."""
    left = np.hypot(*(points[:, 4:6] - points[:, 0:2]).T)
    right = np.hypot(*(points[:, 6:8] - points[:, 2:4]).T)
    median = float(np.median(np.maximum(left, right)))
    if median < 10.0 * opts.min_residual_px:
        return np.zeros(points.shape[0], bool), median
    return np.minimum(left, right) < opts.stationary_fraction * median, median


def saccade_consensus(
    points: npt.ArrayLike,
    image_width: float,
    shift_deg: float,
    options: ConsensusOptions | None = None,
    *,
    random_state: int | np.random.Generator | None = 0,
) -> ConsensusResult:
    """Which of one saccade's motion vectors ``points (n, 8)`` (``p_l(t), p_r(t), p_l(t+1), p_r(t+1)``, centred px)
    its map explains (module docstring). ``image_width`` [px] normalises the positions; ``shift_deg`` is the
    saccade's gaze shift ``|s(t+1) - s(t)|`` [deg], the scale of the parallax prior."""
    opts = options if options is not None else DEFAULT_CONSENSUS
    p = finite_array("points", points, 8, what="(p_l(t), p_r(t), p_l(t+1), p_r(t+1))")
    scale = 0.5 * number_in_range("image_width", image_width, 0.0, math.inf, low_open=True)
    theta = radians(number_in_range("shift_deg", shift_deg, 0.0, math.inf))
    n = p.shape[0]
    if n < opts.min_vectors:
        return ConsensusResult(np.ones(n, bool), np.zeros(n), 0.0, 0, 0, f"{n} motion vectors: too few to judge, all kept")
    stationary, median_motion = _stationary(p, opts)
    moving = ~stationary
    residual = np.full(n, np.inf)
    sigma, fitted = 0.0, None
    if np.count_nonzero(moving) >= opts.min_vectors:
        view = _View(p[moving], scale, max(opts.parallax_prior * theta * scale, 1e-9), max(opts.parallax_bound * theta * scale, 1e-9))
        rng = np.random.default_rng(random_state)
        fits = [view.refine(start, opts) for start in (view.least_median_start(opts.n_starts, rng), view.huber_start(opts))]
        # as RANSAC's score, under one limit for both: the tighter fit's (a map bent to a group that moved on its own
        # explains it loosely, and the static scene too: it explains fewer vectors within the tighter limit)
        common = max(opts.outlier_factor * min(f[1] for f in fits), opts.min_residual_px)
        best = max(fits, key=lambda f: (int(np.count_nonzero(f[0] <= common)), -f[1]))
        residual[moving], sigma, fitted = best
    limit = max(opts.outlier_factor * sigma, opts.min_residual_px)
    inliers = residual <= limit
    degree, parallax = (fitted.degree, fitted.parallax) if fitted is not None else (0, False)
    message = (
        f"{n - int(inliers.sum())} of {n} motion vectors not explained by the saccade ({int(stationary.sum())} "
        f"kept still while the view moved {median_motion:.0f} px; degree-{degree} map{' with parallax' if parallax else ''}, "
        f"residual scale {sigma:.2f} px, limit {limit:.2f} px)"
    )
    return ConsensusResult(inliers, residual, sigma, degree, int(stationary.sum()), message, fitted, limit)
