"""SIFT motion vectors across a saccade (paper sec. 3).

SIFT features are computed once per image (:class:`FeatureExtractor`), so the stereo pair after
saccade ``t`` serves again as the pair before saccade ``t+1`` (its stereo matches are cached in
:class:`StereoFeatures`). A correspondence is kept only when it is a **mutual** best match by
least-squares (L2) descriptor distance in all four pairings: left↔right before, left↔right after,
left-before↔left-after and right-before↔right-after, forming a consistent quadruple
``(L0 i, R0 j, L1 k, R1 m)``. No thresholds by default; a descriptor-distance bound and Lowe's ratio
test are available as options, off by default.

Positions: :class:`Features` keeps OpenCV image coordinates (origin at the centre of the top-left
pixel); :class:`MotionVectors` and :class:`StereoMatches` give **centred** pixels
(:mod:`saccade_core.pixels`), states in degrees.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.head import HeadState, StereoPair
from saccade_core.pixels import to_centred
from saccade_core.saccade_record import KIND_EXPLORE, SaccadeRecord
from saccade_core.validation import optional, positive_number

__all__ = [
    "FeatureExtractor",
    "Features",
    "MatchOptions",
    "MotionVectors",
    "SiftParameters",
    "StereoFeatures",
    "StereoMatches",
    "contrast_stretch",
    "is_mutual_match",
    "match_saccade",
    "match_stereo",
    "mutual_matches",
    "normalized_contrast",
    "why_no_motion",
]

FloatArray = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]
_BLOCK = 2048  # descriptor rows per distance block (bounds memory to _BLOCK x n floats)


@dataclass(frozen=True)
class SiftParameters:
    """``cv2.SIFT_create`` parameters (OpenCV's defaults, which are Lowe's), and the image's contrast normalisation.

    SIFT's contrast threshold is absolute (on grey levels over 255): a camera whose auto-exposure or gain
    made its image darker or flatter than its partner's finds fewer keypoints, and different ones. With
    ``normalize_contrast`` (default) each image is first stretched linearly to mid-grey and a standard
    deviation of ``NORMALIZED_STD`` grey levels, so the threshold applies to the image's own contrast:
    both cameras find the same keypoints whatever their exposures. Descriptors are normalised anyway, so
    they do not change (but for clipping).
    """

    n_features: int = 0  # 0: keep all
    n_octave_layers: int = 3
    contrast_threshold: float = 0.04
    edge_threshold: float = 10.0
    sigma: float = 1.6
    normalize_contrast: bool = True

    def create(self) -> Any:
        """A new ``cv2.SIFT`` detector with these parameters."""
        return cv2.SIFT_create(  # type: ignore[attr-defined]
            nfeatures=self.n_features,
            nOctaveLayers=self.n_octave_layers,
            contrastThreshold=self.contrast_threshold,
            edgeThreshold=self.edge_threshold,
            sigma=self.sigma,
        )


@dataclass(frozen=True, eq=False)
class Features:
    """SIFT features of one image: positions in image coordinates [px], sizes [px], angles [deg], descriptors."""

    xy: FloatArray  # (n, 2) image coordinates (x right, y down; origin at the centre of the top-left pixel)
    descriptors: npt.NDArray[np.float32]  # (n, 128)
    sizes: FloatArray  # (n,) keypoint diameters [px]
    angles: FloatArray  # (n,) orientations [deg]
    image_size: tuple[int, int]  # (width, height)
    octaves: npt.NDArray[np.int64] | None = None  # (n,) OpenCV's packed octave/layer of each keypoint

    def __len__(self) -> int:
        return int(self.xy.shape[0])

    @property
    def centred(self) -> FloatArray:
        """``(n, 2)`` positions in centred pixels."""
        return to_centred(self.xy, self.image_size)


@dataclass(frozen=True)
class MatchOptions:
    """Optional match filters, all off by default (the paper uses none)."""

    max_distance: float | None = None  # reject matches whose L2 descriptor distance exceeds this
    ratio: float | None = None  # Lowe's test: best < ratio * second best, checked in both directions

    def __post_init__(self) -> None:
        optional(positive_number, "max_distance", self.max_distance)

        if self.ratio is not None and not 0 < self.ratio <= 1:
            raise ValueError(f"ratio must be in (0, 1] or None, got {self.ratio!r}")


NORMALIZED_MEAN = 128.0  # grey level of an image's mean after the contrast normalisation
NORMALIZED_STD = 48.0  # its standard deviation [grey levels]: a well-exposed, well-lit scene's


def contrast_stretch(gray: npt.NDArray[np.uint8]) -> tuple[float, float]:
    """``(gain, offset)`` that map ``gray``'s grey levels to mean :data:`NORMALIZED_MEAN` and standard deviation
    :data:`NORMALIZED_STD` (``(1, 0)`` for a flat image)."""
    mean, std = cv2.meanStdDev(gray)
    spread = float(std[0, 0])
    if spread < 1.0:
        return 1.0, 0.0
    gain = NORMALIZED_STD / spread
    return gain, NORMALIZED_MEAN - gain * float(mean[0, 0])


def normalized_contrast(gray: npt.NDArray[np.uint8], stretch: tuple[float, float] | None = None) -> npt.NDArray[np.uint8]:
    """``gray`` stretched linearly by ``stretch`` (default: its own :func:`contrast_stretch`; a part of an image takes
    the whole image's), 8-bit and saturating."""
    gain, offset = contrast_stretch(gray) if stretch is None else stretch
    if gain == 1.0 and offset == 0.0:
        return gray
    return np.asarray(cv2.addWeighted(gray, gain, gray, 0.0, offset), dtype=np.uint8)


def _gray(image: npt.ArrayLike, name: str) -> npt.NDArray[np.uint8]:
    array = np.asarray(image)
    if array.dtype != np.uint8:
        raise ValueError(f"{name} must be 8-bit (uint8), got dtype {array.dtype}")
    if array.ndim == 2:
        return array
    if array.ndim == 3 and array.shape[2] == 3:
        return np.asarray(cv2.cvtColor(array, cv2.COLOR_BGR2GRAY), dtype=np.uint8)
    raise ValueError(f"{name} must be (height, width) mono or (height, width, 3) BGR, got shape {array.shape}")


class FeatureExtractor:
    """Computes :class:`Features` with one reusable ``cv2.SIFT`` instance."""

    def __init__(self, params: SiftParameters | None = None) -> None:
        self.params = params if params is not None else SiftParameters()
        self._sift = self.params.create()

    def _prepared(self, image: npt.ArrayLike, name: str, stretch: tuple[float, float] | None = None) -> npt.NDArray[np.uint8]:
        gray = _gray(image, name)
        return normalized_contrast(gray, stretch) if self.params.normalize_contrast else gray

    def __call__(self, image: npt.ArrayLike, name: str = "image", *, stretch: tuple[float, float] | None = None) -> Features:
        """SIFT features of a mono or BGR 8-bit image. ``stretch``: the contrast normalisation to use (a window of an
        image takes the whole image's :func:`contrast_stretch`, so that its features are the whole image's)."""
        gray = self._prepared(image, name, stretch)
        keypoints, descriptors = self._sift.detectAndCompute(gray, None)
        n = len(keypoints)
        xy = cv2.KeyPoint_convert(keypoints).astype(np.float64).reshape(n, 2) if n else np.empty((0, 2))  # type: ignore[attr-defined]
        return Features(
            xy=xy,
            descriptors=(descriptors if descriptors is not None else np.empty((0, 128))).astype(np.float32).reshape(n, 128),
            sizes=np.fromiter((k.size for k in keypoints), np.float64, n),
            angles=np.fromiter((k.angle for k in keypoints), np.float64, n),
            image_size=(int(gray.shape[1]), int(gray.shape[0])),
            octaves=np.fromiter((k.octave for k in keypoints), np.int64, n),
        )

    def describe(self, image: npt.ArrayLike, xy: npt.ArrayLike, size: float, angle: float, octave: int = 0) -> npt.NDArray[np.float32]:
        """SIFT descriptors ``(n, 128)`` of keypoints placed at ``xy (n, 2)`` image coordinates (not detected).

        Every keypoint gets the given ``size`` [px], ``angle`` [deg] and packed ``octave``, e.g. those
        of a feature detected in another image, so the descriptors are comparable with its descriptor.
        """
        gray = self._prepared(image, "image")
        points = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        keypoints = [cv2.KeyPoint(float(x), float(y), float(size), float(angle), 0.0, int(octave)) for x, y in points]
        _, descriptors = self._sift.compute(gray, keypoints)
        if descriptors is None or len(descriptors) != len(keypoints):
            raise ValueError(f"SIFT could not describe {len(keypoints)} keypoints of size {size:g} px (too close to the border?)")
        return np.asarray(descriptors, dtype=np.float32)

    def stereo(self, pair: StereoPair) -> StereoFeatures:
        """Features of both images of a pair, with the pair's state and stamp (and its mono images)."""
        left, right = _gray(pair.left, "left image"), _gray(pair.right, "right image")
        return StereoFeatures(self(left, "left image"), self(right, "right image"), pair.state, pair.stamp, images=(left, right))


def _nearest(queries: npt.NDArray[np.float32], reference: npt.NDArray[np.float32], second: bool) -> tuple[IndexArray, FloatArray, FloatArray]:
    """For each query row: index of the nearest reference row by L2 (first on ties), squared distance, second smallest.

    ``argmin |q - r|^2 = argmax (q.r - |r|^2 / 2)``, so one float32 GEMM of ``[q, 1]`` with
    ``[r, -|r|^2 / 2]`` and one ``argmax`` pass answer a block of ``_BLOCK`` queries (bounded memory;
    SIFT descriptors are bytes stored as floats, norms ~512: ample precision). The second smallest
    squared distance is ``inf`` unless asked for.
    """
    augmented_ref = np.hstack([reference, -0.5 * np.einsum("ij,ij->i", reference, reference)[:, None]])
    augmented_queries = np.hstack([queries, np.ones((queries.shape[0], 1), np.float32)])
    q_norm = np.einsum("ij,ij->i", queries, queries).astype(np.float64)
    n = queries.shape[0]
    best = np.empty(n, np.int64)
    top = np.empty(n)
    runner_up = np.full(n, -np.inf)
    for start in range(0, n, _BLOCK):
        score = augmented_queries[start : start + _BLOCK] @ augmented_ref.T  # (b, m): q.r - |r|^2 / 2
        rows = slice(start, start + score.shape[0])
        block = np.arange(score.shape[0])
        best[rows] = np.argmax(score, axis=1)
        top[rows] = score[block, best[rows]]
        if second and reference.shape[0] >= 2:  # the best of the rest: a tie of the best counts (as a partition's would)
            score[block, best[rows]] = -np.inf
            runner_up[rows] = score.max(axis=1)
    return best, np.maximum(q_norm - 2.0 * top, 0.0), np.maximum(q_norm - 2.0 * runner_up, 0.0)


def mutual_matches(descriptors_a: npt.ArrayLike, descriptors_b: npt.ArrayLike, options: MatchOptions | None = None) -> tuple[IndexArray, FloatArray]:
    """Index pairs ``(n, 2)`` ``(i, j)`` where ``b[j]`` is ``a[i]``'s nearest descriptor and ``a[i]`` is ``b[j]``'s; L2 distances ``(n,)``.

    Exact nearest neighbours by L2 distance in both directions (ties: the lower index). Optional
    filters from ``options`` (the ratio test applies in both directions).
    """
    opts = options if options is not None else MatchOptions()
    a = np.ascontiguousarray(descriptors_a, dtype=np.float32)
    b = np.ascontiguousarray(descriptors_b, dtype=np.float32)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"descriptors must be (n, d) and (m, d) arrays, got {a.shape} and {b.shape}")
    if a.shape[0] == 0 or b.shape[0] == 0:
        return np.empty((0, 2), np.int64), np.empty(0)
    ratio = opts.ratio is not None
    a_best, a_first, a_second = _nearest(a, b, ratio)
    b_best, _, b_second = _nearest(b, a, ratio)
    i = np.flatnonzero(b_best[a_best] == np.arange(a.shape[0]))
    j = a_best[i]
    keep = _passes(a_first[i], a_second[i], b_second[j], opts)
    return np.column_stack([i, j])[keep].astype(np.int64), np.sqrt(a_first[i])[keep]


def _passes(first: FloatArray, a_second: FloatArray, b_second: FloatArray, opts: MatchOptions) -> npt.NDArray[np.bool_]:
    """Which mutual pairs pass ``opts``' filters, from the squared distance of each pair and the second-nearest
    squared distances on either side (the ratio test applies in both directions)."""
    keep = np.ones(first.shape, bool)
    if opts.max_distance is not None:
        keep &= np.sqrt(first) <= opts.max_distance
    if opts.ratio is not None:
        limit = opts.ratio**2
        keep &= (first < limit * a_second) & (first < limit * b_second)
    return keep


def is_mutual_match(descriptors_a: npt.ArrayLike, descriptors_b: npt.ArrayLike, i: int, j: int, options: MatchOptions | None = None) -> bool:
    """Whether ``(i, j)`` is among :func:`mutual_matches` of ``a`` and ``b`` (same rule and filters), from rows ``a[i]``
    and ``b[j]`` alone: two nearest-neighbour queries instead of the whole ``(n, m)`` matching."""
    opts = options if options is not None else MatchOptions()
    a = np.ascontiguousarray(descriptors_a, dtype=np.float32)
    b = np.ascontiguousarray(descriptors_b, dtype=np.float32)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"descriptors must be (n, d) and (m, d) arrays, got {a.shape} and {b.shape}")
    if not (0 <= i < a.shape[0] and 0 <= j < b.shape[0]):
        raise IndexError(f"rows ({i}, {j}) outside descriptors of {a.shape[0]} and {b.shape[0]} rows")
    ratio = opts.ratio is not None
    a_best, a_first, a_second = _nearest(a[i : i + 1], b, ratio)
    if int(a_best[0]) != j:
        return False
    b_best, _, b_second = _nearest(b[j : j + 1], a, ratio)
    return int(b_best[0]) == i and bool(_passes(a_first, a_second, b_second, opts)[0])


@dataclass(frozen=True, eq=False)
class StereoMatches:
    """Mutual left↔right correspondences of one stereo pair, in centred pixels."""

    left: FloatArray  # (n, 2) centred px
    right: FloatArray  # (n, 2) centred px
    indices: IndexArray  # (n, 2) feature indices (left, right)
    distances: FloatArray  # (n,) L2 descriptor distances

    def __len__(self) -> int:
        return int(self.indices.shape[0])


@dataclass(frozen=True, eq=False)
class StereoFeatures:
    """Features of both images of a stereo pair, the head state [deg] and stamp [s] when it was taken.

    Its stereo matches are computed once per :class:`MatchOptions` and cached, so the pair after one
    saccade costs nothing more as the pair before the next.
    """

    left: Features
    right: Features
    state: HeadState
    stamp: float = float("nan")
    _stereo_cache: dict[MatchOptions, StereoMatches] = field(default_factory=dict, repr=False)
    images: tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]] | None = field(default=None, repr=False)  # the mono images
    memo: dict[Hashable, Any] = field(default_factory=dict, repr=False)  # what other modules derive from these features, by their key

    def stereo_matches(self, options: MatchOptions | None = None) -> StereoMatches:
        """Mutual left↔right matches (cached per options)."""
        opts = options if options is not None else MatchOptions()
        if opts not in self._stereo_cache:
            self._stereo_cache[opts] = match_stereo(self.left, self.right, opts)
        return self._stereo_cache[opts]

    def is_stereo_match(self, i: int, j: int, options: MatchOptions | None = None) -> bool:
        """Whether left feature ``i`` and right feature ``j`` are a pair of :meth:`stereo_matches` (from the cache when
        there is one, else from their two rows alone: a re-detection's check costs no whole matching)."""
        opts = options if options is not None else MatchOptions()
        cached = self._stereo_cache.get(opts)
        if cached is not None:
            return bool(np.any((cached.indices[:, 0] == i) & (cached.indices[:, 1] == j)))
        return is_mutual_match(self.left.descriptors, self.right.descriptors, i, j, opts)


def match_stereo(left: Features, right: Features, options: MatchOptions | None = None) -> StereoMatches:
    """Stereo correspondences of one pair: mutual best matches left↔right, positions in centred pixels."""
    pairs, distances = mutual_matches(left.descriptors, right.descriptors, options)
    return StereoMatches(left=left.centred[pairs[:, 0]], right=right.centred[pairs[:, 1]], indices=pairs, distances=distances)


@dataclass(frozen=True, eq=False)
class MotionVectors:
    """Feature correspondences across one saccade: the samples of paper eq. 3 (centred px, degrees)."""

    state_before: HeadState
    state_after: HeadState
    left_before: FloatArray  # (n, 2) p_l(t)
    right_before: FloatArray  # (n, 2) p_r(t)
    left_after: FloatArray  # (n, 2) p_l(t+1)
    right_after: FloatArray  # (n, 2) p_r(t+1)
    indices: IndexArray  # (n, 4) feature indices in (left before, right before, left after, right after)
    image_size: tuple[int, int]  # (width, height)

    def __len__(self) -> int:
        return int(self.indices.shape[0])

    @property
    def points(self) -> FloatArray:
        """``(n, 8)`` ``p_l(t), p_r(t), p_l(t+1), p_r(t+1)`` (the layout of :class:`SaccadeRecord`)."""
        return np.hstack([self.left_before, self.right_before, self.left_after, self.right_after])

    @property
    def inputs(self) -> FloatArray:
        """``(n, 8)`` ``(s(t), s(t+1), p_l(t), p_r(t))``."""
        n = len(self)
        states = np.tile(np.r_[self.state_before.as_array(), self.state_after.as_array()], (n, 1))
        return np.hstack([states, self.left_before, self.right_before])

    @property
    def outputs(self) -> FloatArray:
        """``(n, 4)`` ``(p_l(t+1), p_r(t+1))``."""
        return np.hstack([self.left_after, self.right_after])

    def subset(self, keep: npt.ArrayLike) -> MotionVectors:
        """The motion vectors selected by ``keep`` (a boolean mask or indices), same states and image size."""
        rows = np.asarray(keep)
        return replace(
            self,
            left_before=self.left_before[rows],
            right_before=self.right_before[rows],
            left_after=self.left_after[rows],
            right_after=self.right_after[rows],
            indices=self.indices[rows],
        )

    def to_record(self, target: npt.ArrayLike | None = None, stamp: float = float("nan"), kind: int = KIND_EXPLORE, n_rejected: int = 0) -> SaccadeRecord:
        """This saccade as a :class:`~saccade_model.samples.SaccadeRecord` (``target`` defaults to the reached state;
        ``n_rejected``: matches left out as not explained by the saccade)."""
        return SaccadeRecord(
            start=self.state_before.as_array(),
            end=self.state_after.as_array(),
            points=self.points,
            target=None if target is None else np.asarray(target, dtype=np.float64),
            stamp=stamp,
            kind=kind,
            n_rejected=n_rejected,
        )


def _lookup(pairs: IndexArray, size: int) -> IndexArray:
    """``table[i] = j`` for each pair ``(i, j)``, -1 elsewhere."""
    table = np.full(size, -1, np.int64)
    table[pairs[:, 0]] = pairs[:, 1]
    return table


def _mutual_rows(
    a: npt.NDArray[np.float32],
    b: npt.NDArray[np.float32],
    rows: IndexArray,
    opts: MatchOptions,
    partner_ok: Callable[[IndexArray], npt.NDArray[np.bool_]] | None = None,
) -> IndexArray:
    """``table[i]`` of :func:`mutual_matches` of ``a`` and ``b`` for the rows ``rows`` of ``a`` only: ``b``'s row or -1.

    Queries only ``a[rows]`` and then the rows of ``b`` they chose (one GEMM row per query, as in the
    whole matching: integer-valued SIFT descriptors make each score exact, so the answers are the
    same). ``partner_ok(j)`` drops chosen partners before their own, dearer, query (they could not be
    used anyway).
    """
    found = np.full(rows.shape[0], -1, np.int64)
    if rows.shape[0] == 0 or b.shape[0] == 0:
        return found
    ratio = opts.ratio is not None
    best, first, second = _nearest(a[rows], b, ratio)
    wanted = np.ones(rows.shape[0], bool) if partner_ok is None else partner_ok(best)
    partners, inverse = np.unique(best[wanted], return_inverse=True)
    if partners.shape[0] == 0:
        return found
    back, _, back_second = _nearest(b[partners], a, ratio)
    candidates = np.flatnonzero(wanted)
    mutual = back[inverse] == rows[candidates]
    candidates, inverse = candidates[mutual], inverse[mutual]
    keep = _passes(first[candidates], second[candidates], back_second[inverse], opts)
    found[candidates[keep]] = best[candidates[keep]]
    return found


def match_saccade(
    before: StereoFeatures,
    after: StereoFeatures,
    state_before: HeadState | None = None,
    state_after: HeadState | None = None,
    options: MatchOptions | None = None,
) -> MotionVectors:
    """Motion vectors of one saccade: quadruples mutually best-matched in all four pairings.

    ``state_before``/``state_after`` default to the states stored with the features (the measured
    states when each pair was taken).
    """
    if before.left.image_size != after.left.image_size or before.right.image_size != after.right.image_size:
        raise ValueError(
            f"image sizes differ across the saccade: before {before.left.image_size}/{before.right.image_size}, "
            f"after {after.left.image_size}/{after.right.image_size}"
        )
    opts = options if options is not None else MatchOptions()
    stereo_before = before.stereo_matches(opts).indices  # (i, j)
    stereo_after = _lookup(after.stereo_matches(opts).indices, len(after.left))  # k -> m
    # The motion matchings are needed only where a quadruple can close: the left one for the left features
    # of the stereo pairs before, kept where its partner has a stereo partner after; the right one for the
    # right features of those. The same quadruples as both whole matchings give, at about half their cost.
    i, j = stereo_before[:, 0], stereo_before[:, 1]

    def rows(features: Features) -> npt.NDArray[np.float32]:
        return np.ascontiguousarray(features.descriptors, dtype=np.float32)

    k = _mutual_rows(rows(before.left), rows(after.left), i, opts, partner_ok=lambda chosen: stereo_after[chosen] >= 0)
    closing = np.flatnonzero(k >= 0)
    m = np.full(i.shape[0], -1, np.int64)
    m[closing] = _mutual_rows(rows(before.right), rows(after.right), j[closing], opts, partner_ok=lambda chosen: chosen == stereo_after[k[closing]])
    consistent = m >= 0
    quad = np.column_stack([i, j, k, m])[consistent]
    return MotionVectors(
        state_before=state_before if state_before is not None else before.state,
        state_after=state_after if state_after is not None else after.state,
        left_before=before.left.centred[quad[:, 0]],
        right_before=before.right.centred[quad[:, 1]],
        left_after=after.left.centred[quad[:, 2]],
        right_after=after.right.centred[quad[:, 3]],
        indices=quad,
        image_size=before.left.image_size,
    )


def why_no_motion(before: StereoFeatures, after: StereoFeatures, options: MatchOptions | None = None) -> str:
    """Why a saccade from ``before`` to ``after`` yielded no motion vector, for a person: a view without features
    (a covered, blind or dark camera, a surface without texture), a view without stereo correspondences, or views
    that share no feature (the scene changed, the move was too large for the field of view)."""
    opts = options if options is not None else MatchOptions()
    for name, view in (("before", before), ("after", after)):
        if not len(view.left) or not len(view.right):
            return f"no image features in the view {name} the move ({len(view.left)} left, {len(view.right)} right: a textureless, blank or dark image)"
    pairs = (len(before.stereo_matches(opts)), len(after.stereo_matches(opts)))
    if not all(pairs):
        return f"no stereo correspondences in the view {'before' if not pairs[0] else 'after'} the move"
    return f"{pairs[0]} and {pairs[1]} stereo correspondences before and after the move, none of them seen in both"
