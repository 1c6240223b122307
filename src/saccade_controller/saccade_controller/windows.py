"""Re-detection at the cost of a window: SIFT of the image around where the target is expected after a saccade.

A centring saccade's target is one feature whose position after the saccade the planner predicts
(the learned model to a fraction of a pixel). SIFT of the whole new pair costs some 0.13 s; SIFT of
a window around each predicted position a few ms (:func:`windowed_pair`). The rule that judges the
window's features stands in for the rest of the image with the target's distinctiveness measured
before the saccade (:mod:`saccade_controller.distinctiveness`, which says why it is at least as
strict as the whole-image rule).

A window reaches ``radius`` around the prediction plus SIFT's reach (a descriptor samples up to
about 5.3 keypoint diameters from its centre; the window adds :data:`SUPPORT_DIAMETERS` of the
target's expected size and :data:`EDGE_PX`), its origin on a :data:`ALIGN_PX` grid so that every
SIFT octave samples it on the whole image's grid: the features inside are the whole image's
(checked on rendered images: 99.8 % of the keypoints within 32 px of a feature the same, the
descriptors of over 90 % identical). Features within :data:`EDGE_PX` of a window edge that is not
the image's are dropped (SIFT's detection there sees the cut). Units: pixels centred unless named
image coordinates.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.head import StereoPair
from saccade_core.pixels import to_image
from saccade_model.matching import FeatureExtractor, Features, StereoFeatures, contrast_stretch

if TYPE_CHECKING:
    from saccade_controller.redetection import RedetectionOptions
    from saccade_controller.targets import CentringTarget

__all__ = ["ALIGN_PX", "EDGE_PX", "SUPPORT_DIAMETERS", "features_after", "kept_still", "mono", "window_bounds", "window_features", "windowed_pair"]

FloatArray = npt.NDArray[np.float64]
ALIGN_PX = 32  # window origins on this grid (SIFT's octaves halve the sampling up to 2^5 = 32 px)
SUPPORT_DIAMETERS = 6.0  # the window reaches this many expected keypoint diameters beyond the radius
EDGE_PX = 8  # features this close to a cut edge of a window are dropped


def mono(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """A mono 8-bit image as it is; a BGR one converted (as :class:`FeatureExtractor` does)."""
    return image if image.ndim == 2 else np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), dtype=np.uint8)


def window_bounds(centre: npt.ArrayLike, radius: float, keypoint_size: float, image_size: tuple[int, int]) -> tuple[int, int, int, int]:
    """The window ``(x0, y0, x1, y1)`` (image coordinates, ``x1``/``y1`` exclusive) that re-detects a feature of
    ``keypoint_size`` px expected at ``centre`` (centred px) within ``radius`` px, clipped to the image."""
    if not (math.isfinite(radius) and radius > 0 and math.isfinite(keypoint_size) and keypoint_size > 0):
        raise ValueError(f"radius and keypoint_size must be positive px, got {radius!r} and {keypoint_size!r}")
    xy = to_image(np.asarray(centre, dtype=np.float64), image_size)
    if not np.all(np.isfinite(xy)):
        raise ValueError(f"centre must be a finite centred pixel, got {centre!r}")
    half = radius + SUPPORT_DIAMETERS * keypoint_size + EDGE_PX
    width, height = image_size
    x0 = max(int(math.floor((xy[0] - half) / ALIGN_PX)) * ALIGN_PX, 0)
    y0 = max(int(math.floor((xy[1] - half) / ALIGN_PX)) * ALIGN_PX, 0)
    x1 = min(int(math.ceil(xy[0] + half)) + 1, width)
    y1 = min(int(math.ceil(xy[1] + half)) + 1, height)
    return x0, y0, max(x1, x0), max(y1, y0)


def window_features(extractor: FeatureExtractor, image: npt.NDArray[np.uint8], bounds: tuple[int, int, int, int]) -> Features:
    """SIFT features of ``image[y0:y1, x0:x1]`` in the whole image's coordinates (and size), those near a cut edge
    dropped."""
    x0, y0, x1, y1 = bounds
    height, width = image.shape[:2]
    stretch = contrast_stretch(image)  # the whole image's contrast normalisation: the window's features are the image's
    inner = extractor(np.ascontiguousarray(image[y0:y1, x0:x1]), "re-detection window", stretch=stretch)
    xy = inner.xy + np.array([x0, y0], dtype=np.float64)
    keep = np.ones(len(inner), bool)
    if x0 > 0:
        keep &= xy[:, 0] - x0 >= EDGE_PX
    if y0 > 0:
        keep &= xy[:, 1] - y0 >= EDGE_PX
    if x1 < width:
        keep &= x1 - 1 - xy[:, 0] >= EDGE_PX
    if y1 < height:
        keep &= y1 - 1 - xy[:, 1] >= EDGE_PX
    octaves = inner.octaves[keep] if inner.octaves is not None else None
    return Features(
        xy=xy[keep],
        descriptors=inner.descriptors[keep],
        sizes=inner.sizes[keep],
        angles=inner.angles[keep],
        image_size=(int(width), int(height)),
        octaves=octaves,
    )


def windowed_pair(
    extractor: FeatureExtractor,
    pair: StereoPair,
    expected: tuple[npt.ArrayLike, npt.ArrayLike],
    radius: float,
    keypoint_sizes: tuple[float, float],
    max_fraction: float = 0.5,
) -> StereoFeatures | None:
    """The features of ``pair`` in a window around each ``expected`` position (left, right: centred px), with the
    pair's mono images; ``None`` when the two windows would cover more than ``max_fraction`` of the pair (then the
    whole pair costs about as much)."""
    gray = (mono(pair.left), mono(pair.right))
    size = (int(gray[0].shape[1]), int(gray[0].shape[0]))
    bounds = [window_bounds(expected[k], radius, keypoint_sizes[k], size) for k in (0, 1)]
    area = sum((b[2] - b[0]) * (b[3] - b[1]) for b in bounds)
    if area > max_fraction * 2 * size[0] * size[1]:
        return None
    left, right = (window_features(extractor, gray[k], bounds[k]) for k in (0, 1))
    return StereoFeatures(left, right, pair.state, pair.stamp, images=gray)


def features_after(
    extractor: FeatureExtractor,
    pair: StereoPair,
    target: CentringTarget,
    expected: tuple[npt.ArrayLike, npt.ArrayLike],
    options: RedetectionOptions,
    *,
    novelty: float = math.nan,
    scales: tuple[float, float] = (1.0, 1.0),
) -> tuple[StereoFeatures, bool]:
    """The features re-detection judges after a saccade, and whether they are windowed.

    Windows around the ``expected`` positions (left, right: centred px) when the window rule can judge
    them: ``options.scope == "window"``, the target's distinctiveness and keypoint sizes known (the
    sizes times the planner's ``scales`` are the expected ones), the planner's ``novelty`` (NaN: it says
    none) at most ``options.window_max_novelty``, and windows within ``options.window_max_fraction`` of
    the pair. Otherwise SIFT of the whole pair.
    """
    confident = not (math.isfinite(novelty) and novelty > options.window_max_novelty)
    if options.scope == "window" and confident and target.distinctiveness is not None and target.keypoints is not None:
        sizes = (target.keypoints[0][0] * scales[0], target.keypoints[1][0] * scales[1])
        radius = options.radius_for((int(pair.left.shape[1]), int(pair.left.shape[0])))
        windowed = windowed_pair(extractor, pair, expected, radius, sizes, options.window_max_fraction)
        if windowed is not None:
            return windowed, True
    return extractor.stereo(pair), False


def kept_still(extractor: FeatureExtractor, target: CentringTarget, again: StereoPair, tolerance_px: float = 1.0) -> bool:
    """Whether ``target`` kept still: ``again`` is a second look from the same state a moment later, and SIFT of a window
    around each of the target's pixels there finds a keypoint within ``tolerance_px`` px of it (on something that
    moves on its own it does not, nor on a keypoint that sensor noise alone makes come and go)."""
    if target.state != again.state:
        raise ValueError(f"the second look must be from the target's state {target.state}, got {again.state}")
    size = (int(again.left.shape[1]), int(again.left.shape[0]))
    for side, image, xy in ((0, again.left, target.left), (1, again.right, target.right)):
        keypoint = target.keypoints[side][0] if target.keypoints is not None else 2.0 * tolerance_px
        found = window_features(extractor, mono(image), window_bounds(xy, tolerance_px, keypoint, size))
        if len(found) == 0 or float(np.min(np.hypot(*(found.centred - np.asarray(xy)).T))) > tolerance_px:
            return False
    return True
