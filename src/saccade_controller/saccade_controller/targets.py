"""Centring targets: a stereo correspondence to centre, as seen at the current state (paper sec. 6.2).

A **target** is a stereo correspondence seen at the current state ``s(t)``: its centred pixels
``p_l(t), p_r(t)``, its two SIFT descriptors and keypoints (:class:`CentringTarget`). It is chosen
at random among the visible correspondences (:func:`random_target`, the paper's trials) or as the
one nearest to a pixel a user names (:func:`nearest_target`). Units: states degrees, pixels centred.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from saccade_controller.distinctiveness import Distinctiveness, distinctiveness
from saccade_controller.objective import centring_error
from saccade_core.head import HeadState
from saccade_core.pixels import to_image
from saccade_core.validation import centred_pixel
from saccade_model.matching import MatchOptions, StereoFeatures

__all__ = ["PATCH_HALF", "CentringTarget", "image_patch", "nearest_target", "patches_of", "random_target"]

FloatArray = npt.NDArray[np.float64]
PATCH_HALF = 15  # px: the image kept around a target (31 x 31), to find it again by its appearance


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
    ``distinctiveness``: how far its descriptors lie from every other feature of the pair it was seen
    in (:mod:`saccade_controller.distinctiveness`; ``None``: unknown, re-detection then looks at the
    whole new image).
    """

    state: HeadState  # s(t), degrees
    left: FloatArray  # (2,) p_l(t), centred px
    right: FloatArray  # (2,) p_r(t), centred px
    left_descriptor: npt.NDArray[np.float32]  # (d,) SIFT descriptor in the left image
    right_descriptor: npt.NDArray[np.float32]  # (d,)
    image_size: tuple[int, int] | None = None
    index: int = -1
    keypoints: tuple[tuple[float, float, int], tuple[float, float, int]] | None = None  # (size px, angle deg, octave) left, right
    patches: tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]] | None = field(default=None, repr=False)  # image around it, per side
    distinctiveness: Distinctiveness | None = None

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
        object.__setattr__(self, "left", centred_pixel("left pixel", self.left, self.image_size))
        object.__setattr__(self, "right", centred_pixel("right pixel", self.right, self.image_size))
        left_d = _descriptor("left_descriptor", self.left_descriptor)
        right_d = _descriptor("right_descriptor", self.right_descriptor)
        if left_d.shape != right_d.shape:
            raise ValueError(f"left and right descriptors differ in length: {left_d.shape} and {right_d.shape}")
        object.__setattr__(self, "left_descriptor", left_d)
        object.__setattr__(self, "right_descriptor", right_d)
        if self.distinctiveness is not None and not isinstance(self.distinctiveness, Distinctiveness):
            raise TypeError(f"distinctiveness must be a Distinctiveness or None, got {type(self.distinctiveness).__name__}")

    @property
    def error(self) -> float:
        """Eq. 2 at the current state, px: how far from centred the target is now."""
        return float(centring_error(self.left, self.right))


def _generator(random_state: int | np.random.Generator | None) -> np.random.Generator:
    return random_state if isinstance(random_state, np.random.Generator) else np.random.default_rng(random_state)


def image_patch(image: npt.NDArray[np.uint8], centre: npt.ArrayLike, half: int = PATCH_HALF) -> npt.NDArray[np.float32]:
    """The ``(2 half + 1)²`` neighbourhood of a centred pixel (sub-pixel, borders replicated), float32 grey levels."""
    size = (int(image.shape[1]), int(image.shape[0]))
    xy = to_image(np.asarray(centre, dtype=np.float64), size)
    side = 2 * half + 1
    return np.asarray(cv2.getRectSubPix(image, (side, side), (float(xy[0]), float(xy[1])), patchType=cv2.CV_32F), dtype=np.float32)


def patches_of(features: StereoFeatures, left: FloatArray, right: FloatArray) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]] | None:
    """Patches around ``left``/``right`` (centred px) of the pair's images, if the features kept them."""
    if features.images is None:
        return None
    return image_patch(features.images[0], left), image_patch(features.images[1], right)


def _target_from_match(features: StereoFeatures, row: int, options: MatchOptions | None) -> CentringTarget:
    matches = features.stereo_matches(options)
    i, j = (int(v) for v in matches.indices[row])
    return CentringTarget(
        state=features.state,
        left=matches.left[row],
        right=matches.right[row],
        left_descriptor=features.left.descriptors[i],
        right_descriptor=features.right.descriptors[j],
        image_size=features.left.image_size,
        index=int(row),
        keypoints=_keypoints(features, i, j),
        patches=patches_of(features, matches.left[row], matches.right[row]),
        distinctiveness=distinctiveness(features, i, j),
    )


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
    image_coordinates: bool = False,
) -> CentringTarget:
    """The stereo correspondence nearest to the centred pixel ``p_left`` (and ``p_right`` if given), px.

    For a request like "centre what is at this pixel of the left image". Raises ``ValueError`` for a
    pixel outside the image or not finite, or when no correspondence lies within ``radius`` px; with
    ``image_coordinates`` the message quotes the pixels as the user gave them (origin top-left).
    """
    size = features.left.image_size
    pl = centred_pixel("p_left", p_left, size)
    pr = None if p_right is None else centred_pixel("p_right", p_right, features.right.image_size)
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
        shown = (lambda p: to_image(p, size)) if image_coordinates else (lambda p: p)
        where = f"left {tuple(np.round(shown(pl), 2).tolist())}" + ("" if pr is None else f", right {tuple(np.round(shown(pr), 2).tolist())}")
        frame = "image coordinates, origin top-left" if image_coordinates else "centred"
        raise ValueError(f"no stereo correspondence within {radius:g} px of {where} px ({frame}; nearest {distance[row]:.1f} px)")
    return _target_from_match(features, row, match_options)
