"""Verified centring saccades from a learned forward model (paper sec. 5, 5.1, 6.2), against the ``Head`` seam.

A **target** is a stereo correspondence seen at the current state ``s(t)``: its centred pixels
``p_l(t), p_r(t)`` and its two SIFT descriptors (:class:`CentringTarget`). :func:`centre_feature`

1. builds the centring objective ``||p_l(t+1) + p_r(t+1)||`` (eq. 2) on the forward model (eq. 3)
   and runs the paper's 3x3-grid minimum search over the head limits (:class:`SearchOptions`);
2. if the search is not accepted (did not converge, converged onto a limit or to a predicted error
   above ``max_error``) it reports ``DIVERGED`` and **does not move the head**;
3. else moves to the found state, captures a stereo pair, extracts SIFT features and re-detects the
   target (:func:`redetect`) near the positions the model predicts for the reached state;
4. the achieved error is eq. 2 on the re-detected pixels (px); a target not found again is ``LOST``.

Re-detection rule (per image, ``scope="image"``, the default): the target's **nearest descriptor in
the whole new image** (L2, as in the matching of sec. 3) is accepted only if it lies within
``radius`` px of the predicted position and passes the optional filters of
:class:`~saccade_learner.matching.MatchOptions` (Lowe's ratio against the second nearest descriptor
of the same image, a distance bound). With ``require_stereo=True`` (default) the left and right
re-detections must also be a mutual left↔right best match of the new pair (the stereo check that
made the target, with the same options); with ``False`` they are taken as they are. This rule never
accepts an impostor that is near the prediction but farther in descriptor space than some other
feature of the image. A side SIFT did not detect again is looked for by describing the new image
with the target's own keypoint around the prediction (``describe_prediction``, default): the target
is where that description matches its old descriptor within ``describe_max_distance``, else it is
reported lost, never replaced by a neighbour (on the simulated head, no re-detection was more than
3 px from the true position, the described ones within 0.8 px).
``scope="radius"`` looks for the nearest descriptor only among the features within the radius (and
applies the ratio test among those): it finds more targets whose appearance changed, at the price of
occasional impostors when the target itself was not detected.

Units: states ``(pan, tilt)`` degrees, pixels centred (origin at the image centre, x right, y down),
errors px, times s (wall clock). Pure core: no ROS; the controller node calls the same functions.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from enum import IntEnum
from typing import Literal

import numpy as np
import numpy.typing as npt
from saccade_learner.head import Head, HeadLimits, HeadState
from saccade_learner.matching import FeatureExtractor, MatchOptions, StereoFeatures
from saccade_learner.pixels import to_centred, to_image

from saccade_controller.objective import CentringObjective, ForwardPredictor, centring_error
from saccade_controller.search import MinimumSearchResult, SearchStatus, minimum_search

__all__ = [
    "CentringResult",
    "CentringStatus",
    "CentringTarget",
    "Redetection",
    "RedetectionOptions",
    "SearchOptions",
    "centre_feature",
    "nearest_target",
    "random_target",
    "redetect",
    "saccade_to",
]

FloatArray = npt.NDArray[np.float64]


class CentringStatus(IntEnum):
    """Outcome of one centring attempt."""

    CENTRED = 0  # moved, target re-detected: achieved error measured
    LOST = 1  # moved, target not re-detected after the saccade
    DIVERGED = 2  # the search did not converge: the head was not moved
    MOVED = 3  # moved, verification not asked for (``verify=False``)
    PLANNED = 4  # search converged, the head was not moved (``execute=False``)


def _pixel(name: str, value: npt.ArrayLike, image_size: tuple[int, int] | None) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite centred pixel (x, y) in px, got {value!r}") from exc
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite centred pixel (x, y) in px, got {value!r}")
    if image_size is not None:
        half = 0.5 * (np.asarray(image_size, dtype=np.float64) - 1.0)
        if np.any(np.abs(arr) > half + 1e-9):
            raise ValueError(
                f"{name} {tuple(arr.tolist())} px lies outside the {image_size[0]}x{image_size[1]} image "
                f"(centred x in [-{half[0]:g}, {half[0]:g}], y in [-{half[1]:g}, {half[1]:g}])"
            )
    arr.setflags(write=False)
    return arr


def _state(name: str, value: npt.ArrayLike) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite (pan, tilt) in degrees, got {value!r}") from exc
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite (pan, tilt) in degrees, got {value!r}")
    return arr


def _descriptor(name: str, value: npt.ArrayLike) -> npt.NDArray[np.float32]:
    try:
        arr = np.array(value, dtype=np.float32).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite descriptor vector, got {value!r}") from exc
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a non-empty finite descriptor vector, got shape {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class CentringTarget:
    """A stereo correspondence to centre, as seen at ``state``: centred px and SIFT descriptors.

    ``image_size`` (width, height), when given, rejects pixels outside the image. ``index`` is the
    row of the correspondence in the stereo matches it was taken from (-1: unknown).
    """

    state: HeadState  # s(t), degrees
    left: FloatArray  # (2,) p_l(t), centred px
    right: FloatArray  # (2,) p_r(t), centred px
    left_descriptor: npt.NDArray[np.float32]  # (d,) SIFT descriptor in the left image
    right_descriptor: npt.NDArray[np.float32]  # (d,)
    image_size: tuple[int, int] | None = None
    index: int = -1
    keypoints: tuple[tuple[float, float, int], tuple[float, float, int]] | None = None  # (size px, angle deg, octave) left, right

    def __post_init__(self) -> None:
        if not isinstance(self.state, HeadState):
            raise TypeError(f"state must be a HeadState, got {type(self.state).__name__}")
        if not (math.isfinite(self.state.pan) and math.isfinite(self.state.tilt)):
            raise ValueError(f"state must be finite (pan, tilt) degrees, got {self.state!r}")
        if self.image_size is not None:
            size = tuple(self.image_size)
            if len(size) != 2 or any(isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s <= 0 for s in size):
                raise ValueError(f"image_size must be positive integers (width, height), got {self.image_size!r}")
            object.__setattr__(self, "image_size", (int(size[0]), int(size[1])))
        object.__setattr__(self, "left", _pixel("left pixel", self.left, self.image_size))
        object.__setattr__(self, "right", _pixel("right pixel", self.right, self.image_size))
        left_d = _descriptor("left_descriptor", self.left_descriptor)
        right_d = _descriptor("right_descriptor", self.right_descriptor)
        if left_d.shape != right_d.shape:
            raise ValueError(f"left and right descriptors differ in length: {left_d.shape} and {right_d.shape}")
        object.__setattr__(self, "left_descriptor", left_d)
        object.__setattr__(self, "right_descriptor", right_d)

    @property
    def error(self) -> float:
        """Eq. 2 at the current state, px: how far from centred the target is now."""
        return float(centring_error(self.left, self.right))


def _generator(random_state: int | np.random.Generator | None) -> np.random.Generator:
    return random_state if isinstance(random_state, np.random.Generator) else np.random.default_rng(random_state)


def _target_from_match(features: StereoFeatures, row: int, options: MatchOptions | None) -> CentringTarget:
    matches = features.stereo_matches(options)
    i, j = (int(v) for v in matches.indices[row])
    return CentringTarget(
        state=features.state, left=matches.left[row], right=matches.right[row],
        left_descriptor=features.left.descriptors[i], right_descriptor=features.right.descriptors[j],
        image_size=features.left.image_size, index=int(row), keypoints=_keypoints(features, i, j),
    )  # fmt: skip


def _keypoints(features: StereoFeatures, i: int, j: int) -> tuple[tuple[float, float, int], tuple[float, float, int]] | None:
    sides = []
    for f, k in ((features.left, i), (features.right, j)):
        if f.octaves is None:
            return None
        sides.append((float(f.sizes[k]), float(f.angles[k]), int(f.octaves[k])))
    return sides[0], sides[1]


def random_target(
    features: StereoFeatures,
    random_state: int | np.random.Generator | None = None,
    *,
    match_options: MatchOptions | None = None,
    exclude: set[int] | frozenset[int] = frozenset(),
) -> CentringTarget:
    """A uniformly chosen stereo correspondence of ``features`` (mutual left↔right match, :func:`match_stereo`).

    ``exclude`` holds rows of the stereo matches not to pick (e.g. targets whose search diverged).
    Raises ``ValueError`` when no correspondence is left to choose.
    """
    matches = features.stereo_matches(match_options)
    rows = np.setdiff1d(np.arange(len(matches)), np.fromiter(exclude, np.int64, len(exclude)))
    if rows.size == 0:
        raise ValueError(f"no stereo correspondence to choose: {len(matches)} matched, {len(exclude)} excluded")
    return _target_from_match(features, int(_generator(random_state).choice(rows)), match_options)


def nearest_target(
    features: StereoFeatures,
    p_left: npt.ArrayLike,
    p_right: npt.ArrayLike | None = None,
    *,
    radius: float = 10.0,
    match_options: MatchOptions | None = None,
) -> CentringTarget:
    """The stereo correspondence nearest to the centred pixel ``p_left`` (and ``p_right`` if given), px.

    For a request like "centre what is at this pixel of the left image". Raises ``ValueError`` for a
    pixel outside the image or not finite, or when no correspondence lies within ``radius`` px.
    """
    size = features.left.image_size
    pl = _pixel("p_left", p_left, size)
    pr = None if p_right is None else _pixel("p_right", p_right, features.right.image_size)
    if not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a positive number of px, got {radius!r}")
    matches = features.stereo_matches(match_options)
    if len(matches) == 0:
        raise ValueError("no stereo correspondence in this pair")
    distance = np.hypot(*(matches.left - pl).T)
    if pr is not None:
        distance = np.maximum(distance, np.hypot(*(matches.right - pr).T))
    row = int(np.argmin(distance))
    if distance[row] > radius:
        where = f"left {tuple(pl.tolist())}" + ("" if pr is None else f", right {tuple(pr.tolist())}")
        raise ValueError(f"no stereo correspondence within {radius:g} px of {where} px (nearest {distance[row]:.1f} px)")
    return _target_from_match(features, row, match_options)


@dataclass(frozen=True)
class SearchOptions:
    """Budgets and stops of the minimum search (:func:`~saccade_controller.search.minimum_search`).

    ``xtol`` [0.05°]: stop when the grid spacing falls below it; 0.05° is about 0.4 px with
    ``f`` ≈ 460 px, a tenth of the model's prediction error, so stopping there costs no accuracy
    and saves the last ~3 iterations to the PTU step. ``max_error`` [5 px]: a converged search whose
    predicted error is larger found no state that centres the target (a bound or a poorly learned
    region) and counts as diverged. ``accept_stall_below`` [1°]: a search that stalled
    (``NO_DECREASE``: ``patience`` iterations without progress) with its grid spacing already below
    this, and its best predicted error within ``max_error``, has reached the accuracy of the map
    (the learned objective is not smooth below a few tenths of a degree, where the neighbour sets
    switch; the paper: "stopped when the accuracy of the map is reached") and is accepted; 0 turns
    this off. ``resolution`` defaults to the head's step. The rest as in :func:`minimum_search`
    (initial step 30°, box growth bound 3x, 10 iterations of patience).
    """

    initial_step: float = 30.0  # degrees
    xtol: float = 0.05  # degrees
    max_error: float = 5.0  # px
    maxiter: int = 100
    maxfev: int | None = None
    max_step: float | None = None  # degrees; None: 3 * initial_step
    patience: int | None = 10
    resolution: float | None = None  # degrees; None: limits.resolution
    accept_stall_below: float = 1.0  # degrees; 0: off

    def accepts(self, result: MinimumSearchResult) -> bool:
        """Whether ``result`` is good enough to move: converged, or stalled at the map's accuracy (see above)."""
        if result.success:
            return True
        return (result.status == SearchStatus.NO_DECREASE and result.step < self.accept_stall_below
                and result.fun <= self.max_error)  # fmt: skip

    def run(self, objective: CentringObjective, x0: npt.ArrayLike, limits: HeadLimits) -> MinimumSearchResult:
        """Minimise ``objective`` from ``x0`` within ``limits``."""
        return minimum_search(
            objective, x0, limits, initial_step=self.initial_step, xtol=self.xtol, max_error=self.max_error,
            maxiter=self.maxiter, maxfev=self.maxfev, max_step=self.max_step, patience=self.patience,
            resolution=self.resolution,
        )  # fmt: skip


@dataclass(frozen=True)
class RedetectionOptions:
    """How the target is found again after the saccade (see the module docstring).

    ``describe_prediction`` (default): when SIFT has no keypoint that passes in an image (it often
    has none at the target after a long saccade: 23 % of off-centre features get no keypoint within
    1.5 px of their true position), the image is described with the target's own keypoint (size,
    orientation, octave) on a 1-px grid ``describe_window`` px around the prediction; the best
    position, refined to sub-pixel, is the target if its descriptor lies within
    ``describe_max_distance`` of the target's. Checked on 40 off-centre trials against ground truth:
    lost 20 -> 5, re-detected positions within 0.8 px of the truth (median 0.24 px), none wrong; the
    stereo check applies where both sides are detected keypoints.

    ``radius`` [30 px] around the model's predicted positions: the descriptor identifies the
    feature, the radius only rules out look-alikes elsewhere in the image; 30 px is several times
    the model's typical prediction error at a centring query (a few px after 300 saccades) and
    under a twentieth of the 640-px image width. ``match_options``: descriptor filters and the stereo check's options (``None``: the
    paper's threshold-free best matches; the experiments use ``MatchOptions(ratio=0.8)``).
    """

    radius: float = 30.0  # px
    scope: Literal["image", "radius"] = "image"
    require_stereo: bool = True
    match_options: MatchOptions | None = None
    describe_prediction: bool = True  # a side SIFT did not re-detect: describe the image around the prediction
    describe_window: int = 6  # px each way around the prediction, 1-px grid
    describe_max_distance: float = 150.0  # L2 descriptor distance (OpenCV SIFT, norm 512) that still counts as the target

    def __post_init__(self) -> None:
        if self.scope not in ("image", "radius"):
            raise ValueError(f"scope must be 'image' or 'radius', got {self.scope!r}")
        if isinstance(self.radius, bool) or not isinstance(self.radius, (int, float)) or not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"radius must be a positive number of px, got {self.radius!r}")


@dataclass(frozen=True, eq=False)
class Redetection:
    """The target found (or not) in a stereo pair: feature indices, centred px, descriptor distances."""

    found: bool
    left: FloatArray | None  # (2,) centred px
    right: FloatArray | None
    indices: tuple[int, int] | None  # (left, right) feature indices in the pair
    distances: tuple[float, float]  # L2 descriptor distances of the nearest features (NaN: no feature)
    message: str


def _nearest_descriptor(
    descriptors: npt.NDArray[np.float32], query: npt.NDArray[np.float32], allowed: npt.NDArray[np.bool_] | None = None
) -> tuple[int, float, float]:
    """Index and distance of the nearest (allowed) row to ``query``, and the second smallest distance (inf if none)."""
    if descriptors.shape[0] and descriptors.shape[1] != query.shape[0]:
        raise ValueError(f"descriptor length {query.shape[0]} differs from the features' {descriptors.shape[1]}")
    rows = np.arange(descriptors.shape[0]) if allowed is None else np.flatnonzero(allowed)
    if rows.size == 0:
        return -1, math.nan, math.inf
    diff = descriptors[rows] - query
    d2 = np.einsum("ij,ij->i", diff, diff).astype(np.float64)
    best = int(rows[np.argmin(d2)])
    second = float(np.partition(d2, 1)[1]) if d2.size > 1 else math.inf
    return best, math.sqrt(float(d2.min())), math.sqrt(second)


def _described(
    image: npt.NDArray[np.uint8], size: tuple[int, int], keypoint: tuple[float, float, int], query: npt.NDArray[np.float32],
    guess: FloatArray, opts: RedetectionOptions, extractor: FeatureExtractor,
) -> tuple[FloatArray | None, float]:  # fmt: skip
    """The position near ``guess`` (centred px) whose SIFT description with the target's keypoint best matches ``query``."""
    g = int(opts.describe_window)
    side = np.arange(-g, g + 1, dtype=np.float64)
    grid = np.stack(np.meshgrid(side, side), axis=-1) + np.rint(to_image(guess, size))  # (2g+1, 2g+1, 2): [row][col] = (x, y)
    inside = (grid[..., 0] >= 0) & (grid[..., 1] >= 0) & (grid[..., 0] <= size[0] - 1) & (grid[..., 1] <= size[1] - 1)
    if not inside.any():
        return None, math.nan
    try:
        descriptors = extractor.describe(image, grid[inside], *keypoint)
    except ValueError:
        return None, math.nan
    d = np.full(inside.shape, np.inf)
    d[inside] = np.linalg.norm(descriptors - query, axis=1)
    row, col = np.unravel_index(int(np.argmin(d)), d.shape)
    best = float(d[row, col])
    if not best <= opts.describe_max_distance:
        return None, best
    xy = grid[row, col].copy()
    n = 2 * g + 1
    for axis, (lo, hi) in enumerate((((row, col - 1), (row, col + 1)), ((row - 1, col), (row + 1, col)))):
        if not all(0 <= i < n for i in (*lo, *hi)):
            continue  # the best point is on the window's edge: no parabola
        a, b = float(d[lo]), float(d[hi])
        if math.isfinite(a) and math.isfinite(b) and a + b - 2 * best > 0:  # sub-pixel: parabola through the three
            xy[axis] += 0.5 * (a - b) / (a + b - 2 * best)
    return to_centred(xy, size), best


def redetect(
    target: CentringTarget,
    after: StereoFeatures,
    predicted_left: npt.ArrayLike,
    predicted_right: npt.ArrayLike,
    options: RedetectionOptions | None = None,
    images: tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]] | None = None,
    extractor: FeatureExtractor | None = None,
) -> Redetection:
    """Find ``target`` in the pair ``after`` near the predicted centred pixels (px), by the module's rule.

    With ``options.describe_prediction``, the pair's ``images`` and the target's ``keypoints``, a side
    whose nearest descriptor fails is looked for by describing the image itself around the prediction.
    """
    opts = options if options is not None else RedetectionOptions()
    match = opts.match_options if opts.match_options is not None else MatchOptions()
    predicted = (_pixel("predicted_left", predicted_left, None), _pixel("predicted_right", predicted_right, None))
    positions: list[FloatArray | None] = [None, None]
    indices: list[int | None] = [None, None]
    distances: list[float] = []
    problems: list[str] = []
    dense = opts.describe_prediction and images is not None and target.keypoints is not None
    sides = (("left", after.left, target.left_descriptor), ("right", after.right, target.right_descriptor))
    for k, (side, features, query) in enumerate(sides):
        guess = predicted[k]
        near = np.hypot(*(features.centred - guess).T) <= opts.radius if opts.scope == "radius" else None
        index, distance, second = _nearest_descriptor(features.descriptors, query, near)
        problem = None
        if index < 0:
            problem = f"no features {'within the radius' if near is not None else ''} in the {side} image"
        else:
            offset = float(np.hypot(*(features.centred[index] - guess)))
            if offset > opts.radius:
                problem = f"{side}: nearest descriptor {offset:.1f} px from the prediction (radius {opts.radius:g})"
            elif match.ratio is not None and not distance < match.ratio * second:
                problem = f"{side}: ratio test failed ({distance:.0f} vs second {second:.0f})"
            elif match.max_distance is not None and distance > match.max_distance:
                problem = f"{side}: descriptor distance {distance:.0f} > {match.max_distance:g}"
        if problem is None:
            indices[k], positions[k] = index, features.centred[index]
            distances.append(distance)
            continue
        if dense:
            assert images is not None and target.keypoints is not None
            where, d = _described(images[k], features.image_size, target.keypoints[k], query, guess, opts,
                                  extractor if extractor is not None else FeatureExtractor())  # fmt: skip
            if where is not None:
                positions[k] = where
                distances.append(d)
                continue
            problem += f"; not described near the prediction either (best distance {d:.0f})"
        distances.append(distance)
        problems.append(problem)
    if not problems and opts.require_stereo and indices[0] is not None and indices[1] is not None:
        pairs = after.stereo_matches(opts.match_options).indices
        if not np.any((pairs[:, 0] == indices[0]) & (pairs[:, 1] == indices[1])):
            problems.append("left and right re-detections are not a stereo match")
    dist = (distances[0], distances[1])
    if problems:
        return Redetection(False, None, None, None, dist, "not re-detected: " + "; ".join(problems))
    left, right = positions
    assert left is not None and right is not None
    described = [side for side, i in zip(("left", "right"), indices, strict=True) if i is None]
    both = (indices[0], indices[1]) if not described else None
    return Redetection(True, left, right, both, dist, "re-detected" + (f" ({' and '.join(described)} described at the prediction)" if described else ""))  # type: ignore[arg-type]


@dataclass(frozen=True, eq=False)
class CentringResult:
    """Outcome of one centring saccade (angles degrees, pixels centred, errors px, times s)."""

    target: CentringTarget
    status: CentringStatus
    message: str
    search: MinimumSearchResult | None  # None for a saccade to a given state (:func:`saccade_to`)
    goal: FloatArray | None  # (2,) commanded state; None when diverged
    reached: HeadState | None  # measured state after the move; None when not moved
    predicted_error: float  # the model's eq. 2 at the goal (NaN without a model)
    predicted_left: FloatArray | None  # (2,) model's p_l(t+1) at the reached state (at the goal when not moved)
    predicted_right: FloatArray | None
    achieved_error: float  # eq. 2 on the re-detected pixels; NaN if lost, diverged or not verified
    left: FloatArray | None  # (2,) re-detected p_l(t+1)
    right: FloatArray | None
    after: StereoFeatures | None = field(default=None, repr=False)  # features of the pair after the move
    search_seconds: float = 0.0
    total_seconds: float = 0.0

    @property
    def success(self) -> bool:
        """The target was centred and re-detected."""
        return self.status == CentringStatus.CENTRED

    @property
    def moved(self) -> bool:
        """The head was commanded to move."""
        return self.reached is not None

    @property
    def displacement(self) -> FloatArray | None:
        """Gaze displacement ``d = s(t) - s(t+1)`` (paper Fig. 9 right), degrees; None when not moved."""
        if self.reached is None:
            return None
        return self.target.state.as_array() - self.reached.as_array()


def _check_head_at(head: Head, target: CentringTarget) -> None:
    now = head.state()
    tol = 2.0 * head.limits.resolution + 1e-9
    if abs(now.pan - target.state.pan) > tol or abs(now.tilt - target.state.tilt) > tol:
        raise ValueError(
            f"the head is at ({now.pan:.4f}, {now.tilt:.4f})° but the target was seen at "
            f"({target.state.pan:.4f}, {target.state.tilt:.4f})°: observe the target again"
        )
    if target.image_size is not None and tuple(target.image_size) != tuple(head.image_size):
        raise ValueError(f"target image size {target.image_size} differs from the head's {tuple(head.image_size)}")


def _objective(model: ForwardPredictor, target: CentringTarget, head: Head) -> CentringObjective:
    width, height = head.image_size
    return CentringObjective(model, target.state.as_array(), target.left, target.right, image_size=(int(width), int(height)))


def _execute(
    head: Head,
    target: CentringTarget,
    goal: FloatArray,
    objective: CentringObjective | None,
    predicted_error: float,
    search: MinimumSearchResult | None,
    extractor: FeatureExtractor | None,
    redetection: RedetectionOptions | None,
    verify: bool,
    t_start: float,
    search_seconds: float,
) -> CentringResult:
    """Move to ``goal``, capture and re-detect the target near the objective's predictions."""
    pan, tilt = head.limits.clip(float(goal[0]), float(goal[1]))
    reached = head.move_to(pan, tilt)
    predicted = objective.predict_pixels(reached.as_array()[None, :])[0] if objective is not None else None
    moved = CentringResult(
        target=target, status=CentringStatus.MOVED, message=f"moved to ({reached.pan:.3f}, {reached.tilt:.3f})°, not verified",
        search=search, goal=goal, reached=reached, predicted_error=predicted_error,
        predicted_left=None if predicted is None else predicted[0:2], predicted_right=None if predicted is None else predicted[2:4],
        achieved_error=math.nan, left=None, right=None, search_seconds=search_seconds,
    )  # fmt: skip
    if not verify:
        return replace(moved, total_seconds=time.monotonic() - t_start)
    if predicted is None:
        raise ValueError("verification needs a model to predict where the target will be (pass model=...)")
    extractor = extractor if extractor is not None else FeatureExtractor()
    pair = head.capture()
    after = extractor.stereo(pair)
    found = redetect(target, after, predicted[0:2], predicted[2:4], redetection, images=(pair.left, pair.right), extractor=extractor)
    if not found.found:
        return replace(moved, status=CentringStatus.LOST, message=f"lost: {found.message}", after=after,
                       total_seconds=time.monotonic() - t_start)  # fmt: skip
    assert found.left is not None and found.right is not None  # found
    achieved = float(centring_error(found.left, found.right))
    return replace(
        moved, status=CentringStatus.CENTRED, message=f"centred: achieved error {achieved:.2f} px (predicted {predicted_error:.2f} px)",
        achieved_error=achieved, left=found.left, right=found.right, after=after, total_seconds=time.monotonic() - t_start,
    )  # fmt: skip


def centre_feature(
    head: Head,
    model: ForwardPredictor,
    target: CentringTarget,
    *,
    search: SearchOptions | None = None,
    redetection: RedetectionOptions | None = None,
    extractor: FeatureExtractor | None = None,
    verify: bool = True,
    execute: bool = True,
) -> CentringResult:
    """Centre ``target`` with one saccade planned on the forward ``model`` (paper sec. 5); see the module docstring.

    ``head`` must be at the state where the target was seen (within two PTU steps), else
    ``ValueError``. ``verify=False`` moves without re-detection (status ``MOVED``); ``execute=False``
    only plans (status ``PLANNED``). A search that does not converge (``DIVERGED``) never moves the head.
    """
    if not isinstance(target, CentringTarget):
        raise TypeError(f"target must be a CentringTarget, got {type(target).__name__}")
    opts = search if search is not None else SearchOptions()
    t_start = time.monotonic()
    _check_head_at(head, target)
    objective = _objective(model, target, head)
    res = opts.run(objective, target.state.as_array(), head.limits)
    search_seconds = time.monotonic() - t_start
    if not opts.accepts(res):
        return CentringResult(
            target=target, status=CentringStatus.DIVERGED, message=f"search diverged, head not moved: {res.message}",
            search=res, goal=None, reached=None, predicted_error=float(res.fun), predicted_left=None, predicted_right=None,
            achieved_error=math.nan, left=None, right=None, search_seconds=search_seconds,
            total_seconds=time.monotonic() - t_start,
        )  # fmt: skip
    goal = np.array(res.x, dtype=np.float64)
    if not execute:
        predicted = objective.predict_pixels(goal[None, :])[0]
        return CentringResult(
            target=target, status=CentringStatus.PLANNED, message=f"planned ({goal[0]:.3f}, {goal[1]:.3f})°, not executed: {res.message}",
            search=res, goal=goal, reached=None, predicted_error=float(res.fun), predicted_left=predicted[0:2],
            predicted_right=predicted[2:4], achieved_error=math.nan, left=None, right=None,
            search_seconds=search_seconds, total_seconds=time.monotonic() - t_start,
        )  # fmt: skip
    return _execute(head, target, goal, objective, float(res.fun), res, extractor, redetection, verify, t_start, search_seconds)


def saccade_to(
    head: Head,
    target: CentringTarget,
    goal: npt.ArrayLike,
    *,
    model: ForwardPredictor | None = None,
    redetection: RedetectionOptions | None = None,
    extractor: FeatureExtractor | None = None,
    verify: bool = True,
) -> CentringResult:
    """A centring saccade to a state chosen elsewhere (a baseline controller), measured like :func:`centre_feature`.

    ``goal`` ``(pan, tilt)`` degrees is clipped to the limits. Re-detection searches near the
    positions that ``model`` predicts for the reached state (the same perception as the learned
    controller's, so every controller is measured the same way); ``model`` is required when
    ``verify`` is true.
    """
    if not isinstance(target, CentringTarget):
        raise TypeError(f"target must be a CentringTarget, got {type(target).__name__}")
    t_start = time.monotonic()
    _check_head_at(head, target)
    g = _state("goal", goal)
    objective = _objective(model, target, head) if model is not None else None
    predicted_error = float(objective(g[None, :])[0]) if objective is not None else math.nan
    return _execute(head, target, np.array(g), objective, predicted_error, None, extractor, redetection, verify, t_start, 0.0)
