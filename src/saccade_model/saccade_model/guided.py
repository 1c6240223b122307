"""Guided matching: the motion vectors that a saccade's own geometry says where to look for.

:func:`~saccade_model.matching.match_saccade` asks each feature's nearest descriptor in the **whole**
other image to be unique (Lowe's ratio), which a feature passes only when nothing anywhere looks like
it: two cameras exposed differently, a compressed frame or blur make the true partner less alike, and
a repeated texture across the room then wins the comparison. Yet where the partner can be is known:

* **in the other camera of the pair**, on the stereo curve of its left position: the rig is rigid, so
  the right image of a left feature lies, for every depth, on one smooth curve. :class:`StereoCurve` is
  that curve fitted to the pair's own unique matches (no calibration): along the stereo direction the
  offset is the disparity, across it a polynomial of the left position plus a term in the disparity
  (lens distortion and camera rotation bend and tilt the curves);
* **after the saccade**, at the position the saccade's map predicts
  (:class:`~saccade_model.consensus.SaccadeMap`, fitted to the unique motion vectors by
  :func:`~saccade_model.consensus.saccade_consensus`), within the residual limit of that map.

:func:`guided_saccade` matches a second time with the partner restricted to those places: the
nearest possible descriptor, unique among the **possible** ones by ``ratio`` (Lowe's 0.8, the value his
paper recommends for unconstrained matching, here applied among far fewer candidates) and mutual. A
thing that moves on its own does not move as the map says, so its features find no partner where the
map looks; the consensus then judges the result as it judges every saccade's vectors
(:func:`explained_vectors`: the learner's whole matching of a saccade after the unique matches).

Units: centred pixels. Pure: numpy and scipy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from saccade_core.validation import integer, number_in_range
from saccade_model.consensus import DEFAULT_CONSENSUS, ConsensusOptions, ConsensusResult, saccade_consensus
from saccade_model.matching import Features, MatchOptions, MotionVectors, StereoFeatures

__all__ = ["DEFAULT_GUIDED", "GuidedOptions", "StereoCurve", "explained_vectors", "guided_saccade", "guided_stereo"]

FloatArray = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]
_MAD = 1.4826
_TUKEY = 4.685
_HUBER = 1.345


@dataclass(frozen=True)
class GuidedOptions:
    """How the guided pass looks (module docstring).

    ``ratio``: Lowe's ratio among the candidates the geometry allows. ``tolerance_factor``: how many robust
    standard deviations of the stereo curve's residuals a candidate may lie off it (never less than
    ``min_tolerance_px``). ``disparity_margin``: how far beyond the unique matches' disparity range a
    candidate's disparity may be, as a share of that range. ``degree``: the stereo curve's polynomial degree.
    ``min_matches``: unique stereo matches below which no curve is fitted (no guided stereo matches).
    """

    ratio: float = 0.8
    tolerance_factor: float = 4.0
    min_tolerance_px: float = 1.0
    disparity_margin: float = 0.25
    degree: int = 3
    min_matches: int = 30

    def __post_init__(self) -> None:
        number_in_range("ratio", self.ratio, 0.0, 1.0, low_open=True)
        number_in_range("tolerance_factor", self.tolerance_factor, 1.0, 100.0)
        number_in_range("min_tolerance_px", self.min_tolerance_px, 0.0, math.inf)
        number_in_range("disparity_margin", self.disparity_margin, 0.0, 10.0)
        integer("degree", self.degree, 1, 4)
        integer("min_matches", self.min_matches, 10)


DEFAULT_GUIDED = GuidedOptions()


def _polynomial(left: FloatArray, degree: int, scale: float) -> FloatArray:
    """``(n, m)`` monomials of the normalised left positions up to ``degree``, then ``(1, x, y)`` (the disparity term's)."""
    x, y = left[:, 0] / scale, left[:, 1] / scale
    return np.column_stack([x**i * y ** (k - i) for k in range(degree + 1) for i in range(k, -1, -1)] + [np.ones_like(x), x, y])


def _design(left: FloatArray, along: FloatArray, degree: int, scale: float) -> FloatArray:
    """The stereo curve's design: the monomials, and the disparity times ``(1, x, y)``."""
    terms = _polynomial(left, degree, scale)
    return np.column_stack([terms[:, :-3], terms[:, -3:] * (along / scale)[:, None]])


@dataclass(frozen=True, eq=False)
class StereoCurve:
    """Where the right image of a left feature can be, fitted to one pair's unique stereo matches.

    ``direction``: the unit stereo direction (the principal direction of the matches' offsets ``right - left``);
    a right position's offset along it is its disparity, and across it the curve predicts
    ``coef . (monomials of the left position, disparity terms)``. ``tolerance_px``: how far across a candidate may
    lie; ``disparity_range``: the disparities a candidate may have [px].
    """

    direction: FloatArray  # (2,)
    coef: FloatArray  # (m,)
    degree: int
    scale: float
    tolerance_px: float
    disparity_range: tuple[float, float]
    n_inliers: int

    @classmethod
    def fit(cls, left: npt.ArrayLike, right: npt.ArrayLike, image_width: float, options: GuidedOptions = DEFAULT_GUIDED) -> StereoCurve | None:
        """The curve of the matches ``left, right (n, 2)`` (centred px), robust to a minority of false ones; None when
        there are fewer than ``options.min_matches``."""
        lp, rp = np.asarray(left, dtype=np.float64).reshape(-1, 2), np.asarray(right, dtype=np.float64).reshape(-1, 2)
        if lp.shape[0] < options.min_matches:
            return None
        offset, scale = rp - lp, 0.5 * float(image_width)
        inside = np.ones(lp.shape[0], bool)
        for _ in range(2):  # the direction of all the matches, then of those on the first curve
            _, _, vt = np.linalg.svd(offset[inside], full_matrices=False)
            u = vt[0] if float(np.median(offset[inside] @ vt[0])) <= 0 else -vt[0]  # the disparity along u is positive
            fitted = _fit_across(lp, -(offset @ u), offset @ np.array([-u[1], u[0]]), scale, options)
            if fitted is None:
                return None
            coef, residual, sigma = fitted
            tolerance = max(options.tolerance_factor * sigma, options.min_tolerance_px)
            inside = residual <= tolerance
        along = -(offset[inside] @ u)
        low, high = (float(q) for q in np.quantile(along, [0.005, 0.995]))  # a false match that lands on the curve sets no range
        margin = options.disparity_margin * max(high - low, 1.0) + tolerance
        return cls(u, coef, options.degree, scale, tolerance, (low - margin, high + margin), int(np.count_nonzero(inside)))

    def candidates(self, left: FloatArray, right: FloatArray) -> tuple[IndexArray, IndexArray]:
        """Index pairs ``(i, j)`` of the right positions ``right (m, 2)`` that lie on the curve of the left positions
        ``left (n, 2)`` (centred px)."""
        u, v = self.direction, np.array([-self.direction[1], self.direction[0]])
        low, high = self.disparity_range
        terms = _polynomial(left, self.degree, self.scale)
        base = terms[:, :-3] @ self.coef[:-3]  # the offset across at disparity 0
        slope = terms[:, -3:] @ self.coef[-3:] / self.scale  # and its change per pixel of disparity
        # the curve's segment of each left position, from disparity low to high: a ball around its middle holds it
        middle = 0.5 * (low + high)
        centre = left - middle * u[None, :] + (base + slope * middle)[:, None] * v[None, :]
        reach = np.hypot(0.5 * (high - low), np.abs(slope) * 0.5 * (high - low)) + self.tolerance_px
        rows, cols = _ball_pairs(cKDTree(right), centre, reach)
        offset = right[cols] - left[rows]
        along, across = -(offset @ u), offset @ v
        ok = (along >= low) & (along <= high) & (np.abs(across - base[rows] - slope[rows] * along) <= self.tolerance_px)
        return rows[ok], cols[ok]


def _fit_across(left: FloatArray, along: FloatArray, across: FloatArray, scale: float, options: GuidedOptions) -> tuple[FloatArray, FloatArray, float] | None:
    """The curve's coefficients, the absolute residuals across it and their robust scale: Tukey-biweight reweighted
    least squares from a Huber fit of all the matches (None: too few matches carry weight)."""
    design = _design(left, along, options.degree, scale)
    weights = np.ones(left.shape[0])
    sigma = math.inf
    for huber in (True,) * 4 + (False,) * 8:
        if np.count_nonzero(weights) < 3 * design.shape[1]:
            return None
        root = np.sqrt(weights)
        coef = np.asarray(np.linalg.lstsq(design * root[:, None], across * root, rcond=None)[0], dtype=np.float64)
        residual = np.abs(design @ coef - across)
        scale_now = max(_MAD * float(np.median(residual if huber else residual[weights > 0])), 0.05)
        sigma = scale_now if huber else max(scale_now, 0.5 * sigma)
        if huber:
            weights = np.minimum(1.0, _HUBER * sigma / np.maximum(residual, 1e-12))
        else:
            weights = np.clip(1.0 - (residual / (_TUKEY * sigma)) ** 2, 0.0, None) ** 2
    return coef, residual, sigma


def guided_stereo(view: StereoFeatures, options: MatchOptions, guided: GuidedOptions = DEFAULT_GUIDED) -> tuple[IndexArray, StereoCurve | None]:
    """``(n, 2)`` left/right feature indices of ``view`` matched on its stereo curve (fitted to its unique matches
    under ``options``), and the curve (None, and the unique matches alone, when too few to fit one). Computed once
    per view and options (kept in ``view.memo``): the view after one saccade is the view before the next."""
    key = ("guided_stereo", options, guided)
    if key not in view.memo:
        unique = view.stereo_matches(options)
        curve = StereoCurve.fit(unique.left, unique.right, view.left.image_size[0], guided)
        if curve is None:
            view.memo[key] = (unique.indices, None)
        else:
            rows, cols = curve.candidates(view.left.centred, view.right.centred)
            i, j = _sparse_unique_mutual(rows, cols, _pair_distances(view.left, view.right, rows, cols), guided.ratio)
            view.memo[key] = (np.column_stack([i, j]), curve)
    found: tuple[IndexArray, StereoCurve | None] = view.memo[key]
    return found


def guided_saccade(
    before: StereoFeatures,
    after: StereoFeatures,
    explained: ConsensusResult,
    motion: MotionVectors,
    options: MatchOptions,
    guided: GuidedOptions = DEFAULT_GUIDED,
) -> MotionVectors:
    """The motion vectors of the saccade from ``before`` to ``after``, looked for where its geometry says (module
    docstring): the stereo pairs on each view's curve, each pair before joined to the pair after at the position the
    consensus' map predicts, within its limit in both images; with them, each of the unique vectors ``motion`` the
    consensus ``explained`` whose features no guided vector took. Without a map (too few vectors to fit one):
    the explained vectors alone."""
    kept = motion.subset(explained.inliers)
    if explained.map is None or not np.isfinite(explained.limit_px):
        return kept
    pairs_before, _ = guided_stereo(before, options, guided)
    pairs_after, _ = guided_stereo(after, options, guided)
    seen_before = np.hstack([before.left.centred[pairs_before[:, 0]], before.right.centred[pairs_before[:, 1]]])
    seen_after = np.hstack([after.left.centred[pairs_after[:, 0]], after.right.centred[pairs_after[:, 1]]])
    predicted = explained.map.predict(seen_before)
    limit = explained.limit_px
    rows, cols = _ball_pairs(cKDTree(seen_after.reshape(-1, 4)), predicted, limit * math.sqrt(2.0))
    gap = np.abs(seen_after[cols] - predicted[rows])
    inside = (np.hypot(gap[:, 0], gap[:, 1]) <= limit) & (np.hypot(gap[:, 2], gap[:, 3]) <= limit)
    rows, cols = rows[inside], cols[inside]
    score = _pair_distances(before.left, after.left, pairs_before[rows, 0], pairs_after[cols, 0])
    score += _pair_distances(before.right, after.right, pairs_before[rows, 1], pairs_after[cols, 1])
    quad_rows, quad_cols = _sparse_unique_mutual(rows, cols, score, guided.ratio)
    quad = np.column_stack([pairs_before[quad_rows], pairs_after[quad_cols]])
    free = np.all([~np.isin(kept.indices[:, c], quad[:, c]) for c in range(4)], axis=0)
    quad = np.vstack([quad, kept.indices[free]])
    return MotionVectors(
        state_before=motion.state_before,
        state_after=motion.state_after,
        left_before=before.left.centred[quad[:, 0]],
        right_before=before.right.centred[quad[:, 1]],
        left_after=after.left.centred[quad[:, 2]],
        right_after=after.right.centred[quad[:, 3]],
        indices=quad.reshape(-1, 4).astype(np.int64),
        image_size=motion.image_size,
    )


def explained_vectors(
    before: StereoFeatures,
    after: StereoFeatures,
    motion: MotionVectors,
    consensus: ConsensusOptions = DEFAULT_CONSENSUS,
    options: MatchOptions | None = None,
    guided: GuidedOptions | None = DEFAULT_GUIDED,
) -> tuple[MotionVectors, int]:
    """The motion vectors of one saccade that it explains, and how many matches were left out: the consensus over the
    unique matches ``motion`` (of ``before`` and ``after`` under ``options``), then, unless ``guided`` is None, the
    guided look (:func:`guided_saccade`) and the consensus again over what it gives (with several times the vectors,
    its map is tighter, and a group that moved on its own stands out of it)."""
    shift = float(np.hypot(*(motion.state_after.as_array() - motion.state_before.as_array())))
    explained = saccade_consensus(motion.points, motion.image_size[0], shift, consensus)
    if guided is None:
        return motion.subset(explained.inliers), explained.n_rejected
    found = guided_saccade(before, after, explained, motion, options if options is not None else MatchOptions(), guided)
    again = saccade_consensus(found.points, found.image_size[0], shift, consensus)
    return found.subset(again.inliers), explained.n_rejected + again.n_rejected


def _ball_pairs(tree: cKDTree, centres: FloatArray, radius: float | FloatArray, k: int = 32) -> tuple[IndexArray, IndexArray]:
    """Index pairs ``(i, j)``: the tree's point ``j`` within ``radius`` of ``centres[i]`` (all of them: a centre with
    ``k`` or more is asked again for twice as many)."""
    reach = np.broadcast_to(np.asarray(radius, dtype=np.float64), centres.shape[:1])
    rows = np.arange(centres.shape[0]) if tree.n else np.empty(0, np.int64)
    found_rows, found_cols = [np.empty(0, np.int64)], [np.empty(0, np.int64)]
    while rows.size:
        k = min(k, tree.n)
        distance, index = tree.query(centres[rows], k=k, distance_upper_bound=float(reach[rows].max()))
        distance, index = distance.reshape(rows.size, k), index.reshape(rows.size, k)
        inside = distance <= reach[rows, None]
        r, c = np.nonzero(inside)
        full = inside[:, -1] if k < tree.n else np.zeros(rows.size, bool)
        done = ~full[r]
        found_rows.append(rows[r[done]])
        found_cols.append(index[r[done], c[done]].astype(np.int64))
        rows, k = rows[full], 2 * k
    return np.concatenate(found_rows), np.concatenate(found_cols)


def _pair_distances(a: Features, b: Features, i: IndexArray, j: IndexArray) -> FloatArray:
    da = np.asarray(a.descriptors, dtype=np.float32)[i]
    db = np.asarray(b.descriptors, dtype=np.float32)[j]
    return np.asarray(np.einsum("ij,ij->i", da - db, da - db), dtype=np.float64)


def _sparse_unique_mutual(rows: IndexArray, cols: IndexArray, score: FloatArray, ratio: float) -> tuple[IndexArray, IndexArray]:
    """Pairs ``(row, col)`` among the candidate entries that are each other's nearest by ``score`` (squared
    descriptor distances) and unique by ``ratio`` on it, both ways (a lone candidate is unique)."""
    limit = ratio * ratio
    keep = np.ones(rows.shape[0], bool)
    for key in (rows, cols):
        order = np.lexsort((score, key))  # by key, then by score
        k = key[order]
        start = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
        best = order[start]
        unique = np.ones(start.shape[0], bool)
        has_next = np.r_[start[1:], k.shape[0]] - start > 1
        unique[has_next] = score[best[has_next]] < limit * score[order[start[has_next] + 1]]
        ok = np.zeros(rows.shape[0], bool)
        ok[best[unique]] = True
        keep &= ok
    chosen = np.flatnonzero(keep)
    return rows[chosen], cols[chosen]
