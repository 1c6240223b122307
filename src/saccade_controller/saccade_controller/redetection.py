"""Finding a centring target again after a saccade (re-detection), near where it is expected.

Rule (per image, ``scope="image"``, the default): the target's **nearest descriptor in the whole
new image** (L2, as in the matching of sec. 3) is accepted only if it lies within ``radius`` px of
the expected position and passes the optional filters of
:class:`~saccade_model.matching.MatchOptions` (Lowe's ratio against the second nearest descriptor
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

``scope="window"`` (the default) extracts SIFT only in a window around each expected position
(:mod:`saccade_controller.windows`, some 5 ms instead of 130 ms for the pair) and stands in for the
rest of the image with the target's distinctiveness measured before the saccade
(:mod:`saccade_controller.distinctiveness`: a bound below which a new view's nearest other feature
comes with about 1 % probability; where none does, the window rule is at least as strict as the
whole-image rule): the window's nearest descriptor must also be nearer than that bound, the ratio
test counts the bound as a second nearest, the stereo check adds its own bound, and every fallback
(a keypoint near the prediction, a description at the prediction) must beat it too. Where the planner is unsure (``Plan.novelty`` above
``window_max_novelty``), the target has no distinctiveness, or the windows would cover most of the
pair, the whole pair is extracted and the image rule applies; and with ``window_fallback`` (default)
a target the window rule refuses is looked for in the whole pair by the image rule before it counts
as lost. There, a descriptor that is not nearer than the target's distinctiveness is no more like the
target than a feature of the scene the view had not seen would be: it counts only where its position
confirms it (within ``confirm_px`` of the prediction), not anywhere in the radius, where a look-alike of
a repeated texture or a part fixed before the lens passes the image rule as readily as the target.

The expected position comes from whoever planned the saccade: the forward model's prediction for
the learned controller, each baseline's own expectation for the baselines. Units: pixels centred.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt

from saccade_controller.targets import CentringTarget, patches_of
from saccade_controller.windows import mono, window_bounds
from saccade_core.head import HeadState
from saccade_core.pixels import to_centred, to_image
from saccade_core.validation import centred_pixel
from saccade_model.matching import FeatureExtractor, Features, MatchOptions, StereoFeatures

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

    ``radius`` around the expected positions [None: a twentieth of the image width]: the descriptor
    identifies the feature, the radius only rules out look-alikes elsewhere in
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

    ``scope`` ["window"]: see the module docstring; ``window_max_novelty`` [3]: a plan whose
    ``novelty`` (``ForwardModel.novelty``: about 1 within the training data) is above it re-detects in
    the whole pair; ``window_max_fraction`` [0.5]: windows that would cover more of the pair than this
    give way to the whole pair (as cheap); ``window_fallback`` [True]: a target the window rule refuses
    is looked for in the whole pair by the whole-image rule before it counts as lost.
    """

    radius: float | None = None  # px; None: a twentieth of the image width
    scope: Literal["image", "radius", "window"] = "window"
    window_max_novelty: float = 3.0  # a plan whose novelty (ForwardModel.novelty) exceeds this re-detects in the whole pair
    window_max_fraction: float = 0.5  # windows larger than this fraction of the pair: the whole pair instead
    window_fallback: bool = True  # a target the window rule refuses is looked for in the whole pair (the image rule)
    require_stereo: bool = True
    match_options: MatchOptions | None = None
    describe_prediction: bool = True  # a side SIFT did not re-detect: describe the image around the prediction
    describe_window: int = 6  # px each way around the prediction, 1-px grid
    describe_max_distance: float = 150.0  # L2 descriptor distance (OpenCV SIFT, norm 512) that still counts as the target
    confirmed_max_distance: float = 250.0  # the same, for a best position within confirm_px of the expected one
    disparity_px: float = 3.0  # re-detections whose left-right offset is this close to the expected one need no stereo match
    match_appearance: bool = True  # a side whose descriptor fails: look for the target's warped patch within the radius
    appearance_min_ncc: float = 0.8  # normalised cross-correlation that counts as the target
    appearance_margin: float = 0.1  # ... and by how much it must beat the best score elsewhere in the radius
    appearance_exclusion_px: float = 3.0  # "elsewhere": farther than this from the peak
    template_half: int = 10  # px: the template is (2 template_half + 1)² of the patch
    template_min_std: float = 4.0  # grey levels: a flatter template has nothing to match
    confirm_px: float = 2.0  # re-detections this close to the expected position in both images need no stereo check

    def __post_init__(self) -> None:
        if self.scope not in ("image", "radius", "window"):
            raise ValueError(f"scope must be 'image', 'radius' or 'window', got {self.scope!r}")
        for name in ("window_max_novelty", "window_max_fraction"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if self.radius is not None and (
            isinstance(self.radius, bool) or not isinstance(self.radius, (int, float)) or not (math.isfinite(self.radius) and self.radius > 0)
        ):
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
    image: npt.NDArray[np.uint8],
    size: tuple[int, int],
    keypoint: tuple[float, float, int],
    query: npt.NDArray[np.float32],
    guess: FloatArray,
    opts: RedetectionOptions,
    extractor: FeatureExtractor,
) -> tuple[FloatArray | None, float, npt.NDArray[np.float32] | None]:
    """The position near ``guess`` (centred px) whose SIFT description with ``keypoint`` best matches ``query``,
    its descriptor distance and its descriptor."""
    g = int(opts.describe_window)
    side = np.arange(-g, g + 1, dtype=np.float64)
    grid = np.stack(np.meshgrid(side, side), axis=-1) + np.rint(to_image(guess, size))  # (2g+1, 2g+1, 2): [row][col] = (x, y)
    inside = (grid[..., 0] >= 0) & (grid[..., 1] >= 0) & (grid[..., 0] <= size[0] - 1) & (grid[..., 1] <= size[1] - 1)
    if not inside.any():
        return None, math.nan, None
    # described in a window around the guess: the whole image's descriptors (saccade_controller.windows), at a fraction
    # of the cost of SIFT's pyramid of the whole image
    x0, y0, x1, y1 = window_bounds(guess, g + 1.0, max(float(keypoint[0]), 1.0), size)
    try:
        descriptors = extractor.describe(np.ascontiguousarray(image[y0:y1, x0:x1]), grid[inside] - (x0, y0), *keypoint)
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
    warps: tuple[FloatArray, FloatArray] | None = None,
    windowed: bool = False,
    fallback: bool = False,
) -> Redetection:
    """Find ``target`` in the pair ``after`` near the predicted centred pixels (px), by the module's rule.

    ``windowed``: ``after`` holds only the features of a window around each prediction
    (:func:`saccade_controller.windows.windowed_pair`); the window rule then applies, with the target's
    ``distinctiveness`` (required) standing in for the rest of the image. ``fallback``: ``after`` is the whole pair,
    looked at after the window rule refused the target; the image rule applies, and a descriptor that is not nearer
    than the target's distinctiveness (no more like the target than a feature the view has not seen would be) counts
    only where its position confirms it, within ``confirm_px`` of the prediction.

    With ``options.describe_prediction``, the pair's ``images`` and the target's ``keypoints``, a side
    whose nearest descriptor fails is looked for by its appearance: its patch (the target's ``patches``)
    warped by ``warps`` (left, right: the planner's local ``(2, 2)`` map of the image around the
    target, from where it was to where it is expected) matched by normalised cross-correlation within
    the radius, and the image described around the prediction with the keypoint's size scaled by the
    same map (lens distortion shrinks and shears features towards the edges of the image).
    """
    opts = options if options is not None else RedetectionOptions()
    if windowed and fallback:
        raise ValueError("a re-detection is either in the windows (windowed) or in the whole pair after them (fallback), not both")
    margins = target.distinctiveness if (windowed or fallback) else None
    if windowed and margins is None:
        raise ValueError("a windowed re-detection needs the target's distinctiveness (CentringTarget.distinctiveness)")
    radius = opts.radius_for(after.left.image_size)
    predicted = (centred_pixel("predicted_left", predicted_left, None), centred_pixel("predicted_right", predicted_right, None))
    look = extractor if extractor is not None else FeatureExtractor()
    sides = (("left", after.left, target.left_descriptor), ("right", after.right, target.right_descriptor))
    found = [
        _Search(
            side,
            features,
            query,
            predicted[k],
            radius,
            opts,
            look,
            *_appearance(target, k, opts, images, warps),
            margin=None if margins is None else (margins.left, margins.right)[k],
            confirmed_only=fallback,
        ).find()
        for k, (side, features, query) in enumerate(sides)
    ]
    distances = (found[0].distance, found[1].distance)
    problems = [f.problem for f in found if f.problem]
    if not problems:
        problems = _stereo_problems(found, predicted, after, opts, margins.stereo if (windowed and margins is not None) else None)
    if problems:
        return Redetection(False, None, None, None, distances, "not re-detected: " + "; ".join(problems))
    how = [f"{f.side} {f.how}" for f in found if f.how != "nearest descriptor"]
    both = (found[0].index, found[1].index) if found[0].how == found[1].how == "nearest descriptor" else None
    descriptors = (found[0].descriptor, found[1].descriptor)
    keypoints = None if found[0].keypoint is None or found[1].keypoint is None else (found[0].keypoint, found[1].keypoint)
    message = "re-detected" + (f" ({', '.join(how)})" if how else "")
    return Redetection(True, found[0].position, found[1].position, both, distances, message, descriptors, keypoints)  # type: ignore[arg-type]


def _appearance(
    target: CentringTarget,
    k: int,
    opts: RedetectionOptions,
    images: tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]] | None,
    warps: tuple[FloatArray, FloatArray] | None,
) -> tuple[npt.NDArray[np.uint8] | None, tuple[float, float, int] | None, npt.NDArray[np.float32] | None, FloatArray | None]:
    """What side ``k`` (0 left, 1 right) is looked for by beyond its descriptor: the image (grey), the target's keypoint
    scaled by the planner's local map, its patch, and that map."""
    warp = None if warps is None else np.asarray(warps[k], dtype=np.float64)
    keypoint = None
    if opts.describe_prediction and images is not None and target.keypoints is not None:
        size, angle, octave = target.keypoints[k]
        scale = 1.0 if warp is None else float(np.sqrt(abs(np.linalg.det(warp))))
        keypoint = (size * scale, angle, octave)
    image = None if images is None else mono(images[k])
    patch = target.patches[k] if (target.patches is not None and opts.match_appearance) else None
    return image, keypoint, patch, warp


def _stereo_problems(
    found: list[_Side], predicted: tuple[FloatArray, FloatArray], after: StereoFeatures, opts: RedetectionOptions, stereo_margin: float | None
) -> list[str]:
    """Whether the two re-detections are one feature: a stereo match of the pair (and, in windows, nearer than the
    target's ``stereo_margin``), or both where the planner expects them, or their offset the expected one."""
    left, right = found[0].position, found[1].position
    assert left is not None and right is not None
    confirmed = all(float(np.hypot(*(f.position - g))) <= opts.confirm_px for f, g in zip(found, predicted, strict=True))  # type: ignore[operator]
    drift = float(np.hypot(*((left - right) - (predicted[0] - predicted[1]))))
    stereo = found[0].index is not None and found[1].index is not None and after.is_stereo_match(found[0].index, found[1].index, opts.match_options)
    if stereo and stereo_margin is not None:  # the rest of the other image: nothing there nearer than the target's stereo margin
        ratio = opts.match_options.ratio if opts.match_options is not None and opts.match_options.ratio is not None else 1.0
        stereo = bool(np.linalg.norm(found[0].descriptor - found[1].descriptor) < ratio * stereo_margin)  # type: ignore[operator]
    if opts.require_stereo and not (confirmed or stereo or drift <= opts.disparity_px):
        return [
            f"left and right re-detections are neither a stereo match nor where the planner expects them "
            f"(their offset differs from the expected one by {drift:.1f} px)"
        ]
    return []


@dataclass(frozen=True, eq=False)
class _Side:
    """The target looked for in one image."""

    side: str
    position: FloatArray | None  # centred px
    index: int | None  # the detected feature, when it is one
    descriptor: npt.NDArray[np.float32] | None
    keypoint: tuple[float, float, int] | None
    distance: float
    how: str  # "nearest descriptor", "keypoint near the prediction" or "described at the prediction"
    problem: str = ""


def _by_appearance(
    image: npt.NDArray[np.uint8], patch: npt.NDArray[np.float32], warp: FloatArray | None, guess: FloatArray, radius: float, opts: RedetectionOptions
) -> tuple[FloatArray | None, float, float]:
    """Normalised cross-correlation of the target's warped patch within ``radius`` of ``guess``: position (centred
    px, sub-pixel), peak score, and the best score outside ``appearance_exclusion_px`` of the peak."""
    t = int(opts.template_half)
    half = patch.shape[0] // 2
    a = np.eye(2) if warp is None else warp
    try:
        inverse = np.linalg.inv(a)
    except np.linalg.LinAlgError:
        return None, math.nan, math.nan
    # template pixel q (relative to its centre) shows the patch at inverse @ q (relative to the patch's centre)
    m = np.hstack([inverse, (np.array([half, half], dtype=np.float64) - inverse @ np.array([t, t], dtype=np.float64))[:, None]])
    side = 2 * t + 1
    template = cv2.warpAffine(patch, m, (side, side), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
    if float(template.std()) < opts.template_min_std:
        return None, math.nan, math.nan  # no texture to match
    size = (int(image.shape[1]), int(image.shape[0]))
    g = to_image(guess, size)
    r = int(math.ceil(radius))
    x0, y0 = max(int(round(g[0])) - r - t, 0), max(int(round(g[1])) - r - t, 0)
    x1, y1 = min(int(round(g[0])) + r + t + 1, size[0]), min(int(round(g[1])) + r + t + 1, size[1])
    if x1 - x0 < side + 2 or y1 - y0 < side + 2:
        return None, math.nan, math.nan
    scores = cv2.matchTemplate(image[y0:y1, x0:x1].astype(np.float32), template, cv2.TM_CCOEFF_NORMED)
    ys, xs = np.mgrid[0 : scores.shape[0], 0 : scores.shape[1]]
    centres_x, centres_y = xs + x0 + t, ys + y0 + t
    scores = np.where(np.hypot(centres_x - g[0], centres_y - g[1]) <= radius, np.nan_to_num(scores, nan=-1.0), -1.0)
    row, col = np.unravel_index(int(np.argmax(scores)), scores.shape)
    best = float(scores[row, col])
    far = np.hypot(xs - col, ys - row) > opts.appearance_exclusion_px
    second = float(scores[far].max()) if far.any() else -1.0
    xy = np.array([centres_x[row, col], centres_y[row, col]], dtype=np.float64)
    for axis, (lo, hi) in enumerate((((row, col - 1), (row, col + 1)), ((row - 1, col), (row + 1, col)))):
        if not all(0 <= i < n for i, n in zip((*lo, *hi), (*scores.shape, *scores.shape), strict=True)):
            continue
        u, v = float(scores[lo]), float(scores[hi])
        if 2 * best - u - v > 0:  # sub-pixel: parabola through the three
            xy[axis] += 0.5 * (u - v) / (u + v - 2 * best)
    return to_centred(xy, size), best, second


@dataclass(frozen=True)
class _Search:
    """The target looked for in one image: the nearest descriptor of the whole image if it passes; else the target's
    appearance (its warped patch) within the radius; else the best of the keypoints near the prediction and of the
    image described around it (see :class:`RedetectionOptions`). ``margin`` (the window rule): the target's
    distinctiveness on this side, which every descriptor taken as the target must beat, and which counts as a second
    nearest. ``confirmed_only`` (the whole pair after the window rule): ``margin`` binds only descriptors farther than
    ``confirm_px`` from ``guess``, and the image's own second nearest is the ratio test's."""

    side: str
    features: Features
    query: npt.NDArray[np.float32]
    guess: FloatArray  # centred px
    radius: float
    opts: RedetectionOptions
    extractor: FeatureExtractor
    image: npt.NDArray[np.uint8] | None
    keypoint: tuple[float, float, int] | None
    patch: npt.NDArray[np.float32] | None
    warp: FloatArray | None
    margin: float | None = None
    confirmed_only: bool = False

    def find(self) -> _Side:
        offsets = np.hypot(*(self.features.centred - self.guess).T) if len(self.features) else np.empty(0)
        found = self._nearest(offsets)
        if isinstance(found, _Side):
            return found
        problem, distance = found
        if self.image is not None and self.patch is not None:
            where, score, second = _by_appearance(self.image, self.patch, self.warp, self.guess, self.radius, self.opts)
            if where is not None and score >= self.opts.appearance_min_ncc and score - second >= self.opts.appearance_margin:
                return _Side(self.side, where, None, self.query, self.keypoint, distance, f"found by its appearance (correlation {score:.2f})")
            if where is not None:
                problem += f"; appearance correlation {score:.2f} (next {second:.2f})"
        return self._near_prediction(offsets, problem, distance)

    def _distinct(self, d: float, offset: float) -> bool:
        """Nearer than the bound on the features not seen, or (``confirmed_only``) where the position confirms it."""
        return self.margin is None or d < self.margin or (self.confirmed_only and offset <= self.opts.confirm_px)

    def _detected(self, i: int, how: str, d: float) -> _Side:
        f = self.features
        kp = (float(f.sizes[i]), float(f.angles[i]), int(f.octaves[i])) if f.octaves is not None else None
        return _Side(self.side, f.centred[i], i, f.descriptors[i], kp, d, how)

    def _nearest(self, offsets: FloatArray) -> _Side | tuple[str, float]:
        """The image's nearest descriptor to the target's, if it passes; else why not, and its distance."""
        side, opts, margin = self.side, self.opts, self.margin
        match = opts.match_options if opts.match_options is not None else MatchOptions()
        near = offsets <= self.radius if opts.scope == "radius" else None
        index, distance, second = _nearest_descriptor(self.features.descriptors, self.query, near)
        ratio_margin = math.inf if (margin is None or self.confirmed_only) else margin
        if index < 0:
            return f"no features {'within the radius ' if near is not None else ''}in the {side} image", distance
        if offsets[index] > self.radius:
            return f"{side}: nearest descriptor {offsets[index]:.1f} px from the prediction (radius {self.radius:g})", distance
        if not self._distinct(distance, float(offsets[index])):
            return (
                f"{side}: the {'image' if self.confirmed_only else 'window'}'s nearest descriptor ({distance:.0f}) is not nearer than "
                f"the bound on the features the window does not see ({margin:.0f}, from the view before the saccade)"
                + (f" and {offsets[index]:.1f} px from the prediction (more than {opts.confirm_px:g})" if self.confirmed_only else "")
            ), distance
        if match.ratio is not None and not distance < match.ratio * min(second, ratio_margin):
            return f"{side}: ratio test failed ({distance:.0f} vs second {min(second, ratio_margin):.0f})", distance
        if match.max_distance is not None and distance > match.max_distance:
            return f"{side}: descriptor distance {distance:.0f} > {match.max_distance:g}", distance
        return self._detected(index, "nearest descriptor", distance)

    def _near_prediction(self, offsets: FloatArray, problem: str, distance: float) -> _Side:
        """The best of a keypoint near the prediction that looks like the target (SIFT's duplicate keypoints defeat the
        ratio test) and of the image described around the prediction with the target's keypoint; else lost."""
        opts, features = self.opts, self.features
        candidates: list[_Side] = []
        local = np.flatnonzero(offsets <= self.radius)
        if local.size:
            d = np.linalg.norm(features.descriptors[local] - self.query, axis=1)
            best = int(np.argmin(d))
            bound = opts.confirmed_max_distance if offsets[local[best]] <= opts.confirm_px else opts.describe_max_distance
            if d[best] <= bound and self._distinct(float(d[best]), float(offsets[local[best]])):
                candidates.append(self._detected(int(local[best]), "keypoint near the prediction", float(d[best])))
        described = math.nan
        if self.image is not None and self.keypoint is not None:
            where, described, descriptor = _described(self.image, features.image_size, self.keypoint, self.query, self.guess, opts, self.extractor)
            if where is not None and self._distinct(described, float(np.hypot(*(where - self.guess)))):
                candidates.append(_Side(self.side, where, None, descriptor, self.keypoint, described, "described at the prediction"))
        if candidates:
            return min(candidates, key=lambda c: c.distance)
        if self.image is not None and self.keypoint is not None:
            problem += f"; not described near the prediction either (best distance {described:.0f}"
            problem += ")" if self.margin is None else f", the bound on the features the window does not see {self.margin:.0f})"
        return _Side(self.side, None, None, None, None, distance, "", problem)


def retarget(target: CentringTarget, found: Redetection, state: HeadState, after: StereoFeatures | None = None) -> CentringTarget:
    """The target as seen again at ``state``: the re-detected pixels, with the descriptors, keypoints and (from the
    pair ``after``) patches it was found with there (a corrective saccade looks for it as it appears now)."""
    if not found.found or found.left is None or found.right is None:
        raise ValueError(f"cannot retarget a target that was not re-detected: {found.message}")
    descriptors = found.descriptors if found.descriptors is not None else (target.left_descriptor, target.right_descriptor)
    keypoints = found.keypoints if found.keypoints is not None else target.keypoints
    patches = patches_of(after, found.left, found.right) if after is not None else None
    margins = target.distinctiveness
    if margins is not None:  # bounds for the descriptors found (triangle inequality), and the features seen around them
        moved = [
            float(np.linalg.norm(np.asarray(new, np.float32) - old))
            for new, old in zip(descriptors, (target.left_descriptor, target.right_descriptor), strict=True)
        ]
        margins = margins.moved_by(*moved)
        if after is not None:
            margins = margins.within(after, found.left, found.right, descriptors)
    return replace(
        target,
        state=state,
        left=found.left,
        right=found.right,
        left_descriptor=descriptors[0],
        right_descriptor=descriptors[1],
        keypoints=keypoints,
        patches=patches if patches is not None else target.patches,
        distinctiveness=margins,
    )
