"""Finding a centring target again after a saccade (re-detection), near where it is expected.

Rule (per image, ``scope="image"``, the default): the target's **nearest descriptor in the whole
new image** (L2, as in the matching of sec. 3) is accepted only if it lies within ``radius`` px of
the expected position and passes the optional filters of
:class:`~saccade_learner.matching.MatchOptions` (Lowe's ratio against the second nearest descriptor
of the same image, a distance bound). With ``require_stereo=True`` (default) the left and right
re-detections must also be a mutual left↔right best match of the new pair (the stereo check that
made the target, with the same options); with ``False`` they are taken as they are. This rule never
accepts an impostor that is near the prediction but farther in descriptor space than some other
feature of the image. A side SIFT did not detect again is looked for by describing the new image
with the target's own keypoint around the prediction (``describe_prediction``, default), at the
scale the model predicts for it there: the target is where that description matches its old
descriptor within ``describe_max_distance``, else it is reported lost, never replaced by a
neighbour. ``scope="radius"`` looks for the nearest descriptor only among the features within the
radius (and applies the ratio test among those): it finds more targets whose appearance changed, at
the price of occasional impostors when the target itself was not detected.

The expected position comes from whoever planned the saccade: the forward model's prediction for
the learned controller, each baseline's own expectation for the baselines. Units: pixels centred.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import numpy.typing as npt
from saccade_learner.head import HeadState
from saccade_learner.matching import FeatureExtractor, MatchOptions, StereoFeatures
from saccade_learner.pixels import to_centred, to_image

from saccade_controller.targets import CentringTarget, _pixel

__all__ = ["Redetection", "RedetectionOptions", "redetect", "retarget"]

FloatArray = npt.NDArray[np.float64]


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

    ``radius`` around the expected positions [None: a twentieth of the image width, 32 px at 640
    px]: the descriptor identifies the feature, the radius only rules out look-alikes elsewhere in
    the image, so it only needs to exceed the planner's error by a margin (the learned model's is
    below a pixel, a no-learning baseline's some tens). ``match_options``: descriptor filters and the
    stereo check's options (``None``: the paper's threshold-free best matches; the experiments use
    ``MatchOptions(ratio=0.8)``). ``confirm_px`` [2 px]: when both re-detections lie this close to
    where the planner expected them, the stereo check is skipped: the position confirms them, and
    SIFT's duplicate keypoints (one location, two orientations) make the stereo ratio test fail on
    exactly such well-localised features (seen on the simulated head: half the losses after an
    accurate saccade were this). ``confirmed_max_distance`` [250]: the descriptor bound for a
    described position within ``confirm_px`` of the expected one (the appearance of a feature moved
    from the edge of the view to its centre changes more than 150 allows; an impostor that close to
    an accurate expectation is the same image structure).
    """

    radius: float | None = None  # px; None: a twentieth of the image width
    scope: Literal["image", "radius"] = "image"
    require_stereo: bool = True
    match_options: MatchOptions | None = None
    describe_prediction: bool = True  # a side SIFT did not re-detect: describe the image around the prediction
    describe_window: int = 6  # px each way around the prediction, 1-px grid
    describe_max_distance: float = 150.0  # L2 descriptor distance (OpenCV SIFT, norm 512) that still counts as the target
    confirmed_max_distance: float = 250.0  # the same, for a best position within confirm_px of the expected one
    confirm_px: float = 2.0  # re-detections this close to the expected position in both images need no stereo check

    def __post_init__(self) -> None:
        if self.scope not in ("image", "radius"):
            raise ValueError(f"scope must be 'image' or 'radius', got {self.scope!r}")
        if self.radius is not None and (isinstance(self.radius, bool) or not isinstance(self.radius, (int, float))
                                        or not (math.isfinite(self.radius) and self.radius > 0)):  # fmt: skip
            raise ValueError(f"radius must be a positive number of px (or None), got {self.radius!r}")

    def radius_for(self, image_size: tuple[int, int]) -> float:
        """The radius in px for images of ``image_size`` (width, height)."""
        return float(self.radius) if self.radius is not None else 0.05 * float(image_size[0])


@dataclass(frozen=True, eq=False)
class Redetection:
    """The target found (or not) in a stereo pair: feature indices, centred px, descriptor distances."""

    found: bool
    left: FloatArray | None  # (2,) centred px
    right: FloatArray | None
    indices: tuple[int, int] | None  # (left, right) feature indices in the pair
    distances: tuple[float, float]  # L2 descriptor distances of the nearest features (NaN: no feature)
    message: str
    descriptors: tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]] | None = None  # what was found, per side
    keypoints: tuple[tuple[float, float, int], tuple[float, float, int]] | None = None  # (size px, angle deg, octave) per side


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
) -> tuple[FloatArray | None, float, npt.NDArray[np.float32] | None]:  # fmt: skip
    """The position near ``guess`` (centred px) whose SIFT description with ``keypoint`` best matches ``query``,
    its descriptor distance and its descriptor."""
    g = int(opts.describe_window)
    side = np.arange(-g, g + 1, dtype=np.float64)
    grid = np.stack(np.meshgrid(side, side), axis=-1) + np.rint(to_image(guess, size))  # (2g+1, 2g+1, 2): [row][col] = (x, y)
    inside = (grid[..., 0] >= 0) & (grid[..., 1] >= 0) & (grid[..., 0] <= size[0] - 1) & (grid[..., 1] <= size[1] - 1)
    if not inside.any():
        return None, math.nan, None
    try:
        descriptors = extractor.describe(image, grid[inside], *keypoint)
    except ValueError:
        return None, math.nan, None
    d = np.full(inside.shape, np.inf)
    d[inside] = np.linalg.norm(descriptors - query, axis=1)
    row, col = np.unravel_index(int(np.argmin(d)), d.shape)
    best = float(d[row, col])
    if row in (0, 2 * g) or col in (0, 2 * g):
        return None, best, None  # the best description lies on the window's edge: not a minimum the window encloses
    xy0 = grid[row, col]
    near = float(np.hypot(*(xy0 - to_image(guess, size)))) <= opts.confirm_px
    if not best <= (opts.confirmed_max_distance if near else opts.describe_max_distance):
        return None, best, None
    found = descriptors[int(np.searchsorted(np.flatnonzero(inside.ravel()), row * inside.shape[1] + col))]
    xy = xy0.copy()
    for axis, (lo, hi) in enumerate((((row, col - 1), (row, col + 1)), ((row - 1, col), (row + 1, col)))):
        a, b = float(d[lo]), float(d[hi])
        if math.isfinite(a) and math.isfinite(b) and a + b - 2 * best > 0:  # sub-pixel: parabola through the three
            xy[axis] += 0.5 * (a - b) / (a + b - 2 * best)
    return to_centred(xy, size), best, found


def redetect(
    target: CentringTarget,
    after: StereoFeatures,
    predicted_left: npt.ArrayLike,
    predicted_right: npt.ArrayLike,
    options: RedetectionOptions | None = None,
    images: tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]] | None = None,
    extractor: FeatureExtractor | None = None,
    scales: tuple[float, float] = (1.0, 1.0),
) -> Redetection:
    """Find ``target`` in the pair ``after`` near the predicted centred pixels (px), by the module's rule.

    With ``options.describe_prediction``, the pair's ``images`` and the target's ``keypoints``, a side
    whose nearest descriptor fails is looked for by describing the image itself around the prediction,
    with the keypoint's size times ``scales`` (left, right): how much larger the feature is expected to
    appear there (lens distortion shrinks features towards the edges of the image).
    """
    opts = options if options is not None else RedetectionOptions()
    radius = opts.radius_for(after.left.image_size)
    match = opts.match_options if opts.match_options is not None else MatchOptions()
    predicted = (_pixel("predicted_left", predicted_left, None), _pixel("predicted_right", predicted_right, None))
    positions: list[FloatArray | None] = [None, None]
    indices: list[int | None] = [None, None]
    found_descriptors: list[npt.NDArray[np.float32] | None] = [None, None]
    found_keypoints: list[tuple[float, float, int] | None] = [None, None]
    distances: list[float] = []
    problems: list[str] = []
    dense = opts.describe_prediction and images is not None and target.keypoints is not None
    sides = (("left", after.left, target.left_descriptor), ("right", after.right, target.right_descriptor))
    for k, (side, features, query) in enumerate(sides):
        guess = predicted[k]
        near = np.hypot(*(features.centred - guess).T) <= radius if opts.scope == "radius" else None
        index, distance, second = _nearest_descriptor(features.descriptors, query, near)
        problem = None
        if index < 0:
            problem = f"no features {'within the radius' if near is not None else ''} in the {side} image"
        else:
            offset = float(np.hypot(*(features.centred[index] - guess)))
            if offset > radius:
                problem = f"{side}: nearest descriptor {offset:.1f} px from the prediction (radius {radius:g})"
            elif match.ratio is not None and not distance < match.ratio * second:
                problem = f"{side}: ratio test failed ({distance:.0f} vs second {second:.0f})"
            elif match.max_distance is not None and distance > match.max_distance:
                problem = f"{side}: descriptor distance {distance:.0f} > {match.max_distance:g}"
        if problem is None:
            indices[k], positions[k] = index, features.centred[index]
            found_descriptors[k] = features.descriptors[index]
            if features.octaves is not None:
                found_keypoints[k] = (float(features.sizes[index]), float(features.angles[index]), int(features.octaves[index]))
            distances.append(distance)
            continue
        if dense:
            assert images is not None and target.keypoints is not None
            size, angle, octave = target.keypoints[k]
            keypoint = (size * float(scales[k]), angle, octave)
            where, d, descriptor = _described(images[k], features.image_size, keypoint, query, guess, opts,
                                              extractor if extractor is not None else FeatureExtractor())  # fmt: skip
            if where is not None:
                positions[k], found_descriptors[k], found_keypoints[k] = where, descriptor, keypoint
                distances.append(d)
                continue
            problem += f"; not described near the prediction either (best distance {d:.0f})"
        distances.append(distance)
        problems.append(problem)
    confirmed = all(p is not None and float(np.hypot(*(p - g))) <= opts.confirm_px for p, g in zip(positions, predicted, strict=True))
    if not problems and opts.require_stereo and not confirmed and indices[0] is not None and indices[1] is not None:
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
    descriptors = None if found_descriptors[0] is None or found_descriptors[1] is None else (found_descriptors[0], found_descriptors[1])
    keypoints = None if found_keypoints[0] is None or found_keypoints[1] is None else (found_keypoints[0], found_keypoints[1])
    message = "re-detected" + (f" ({' and '.join(described)} described at the prediction)" if described else "")
    return Redetection(True, left, right, both, dist, message, descriptors, keypoints)  # type: ignore[arg-type]


def retarget(target: CentringTarget, found: Redetection, state: HeadState) -> CentringTarget:
    """The target as seen again at ``state``: the re-detected pixels, with the descriptors and keypoints it was
    found with there (a corrective saccade looks for it as it appears now, near the centre)."""
    if not found.found or found.left is None or found.right is None:
        raise ValueError(f"cannot retarget a target that was not re-detected: {found.message}")
    descriptors = found.descriptors if found.descriptors is not None else (target.left_descriptor, target.right_descriptor)
    keypoints = found.keypoints if found.keypoints is not None else target.keypoints
    return replace(target, state=state, left=found.left, right=found.right, left_descriptor=descriptors[0],
                   right_descriptor=descriptors[1], keypoints=keypoints)  # fmt: skip
