"""The distinctiveness of a centring target: how unlike every other feature of its image it is, before a saccade.

A target found again after a saccade by its nearest descriptor is only the target if nothing else
in the new image is nearer (today's whole-image rule, :mod:`saccade_controller.redetection`). The
window rule (:mod:`saccade_controller.windows`) sees only the image around the expected position,
and stands in for the rest with what was known before the saccade, measured here from the whole
pair the target was seen in (:func:`distinctiveness`):

* ``left``: the L2 distance from the target's left descriptor to the nearest *other* left feature
  (features within :data:`SAME_PLACE_PX` of the target are the target: SIFT's duplicate keypoints,
  other orientations at one place); ``right`` the same on the right; ``stereo`` the nearer of the
  left descriptor's nearest other right feature and the right descriptor's nearest other left one;
* the window rule accepts the window's nearest descriptor ``c`` only when ``d(q, c) < m`` (``m`` the
  margin of that side) and, with Lowe's ratio, ``d(q, c) < ratio * min(second(W), m)``; its stereo
  check adds ``d(c_l, c_r) < ratio * stereo`` (``ratio`` 1 without the test) to the window's mutual
  match.

Why that is at least as strict as the whole-image rule: split the new image's features into those
the window holds (``W``) and the rest (``O``). The whole-image rule accepts ``c`` when it is the
nearest of ``W ∪ O`` to the target's descriptor ``q``, within the radius, and (with a ratio)
``d(q, c) < ratio * second(W ∪ O)``. If no feature of ``O`` is nearer to ``q`` than ``m``
(assumption H: what lies outside the window is no more like the target than the scene ``m`` was
measured on, e.g. because it was in view before), then ``d(q, o) >= m > d(q, c)`` for every ``o``
of ``O``: ``c`` is the nearest of all, and ``second(W ∪ O) >= min(second(W), m)``. So under H every
window accept is a whole-image accept; the stereo check likewise. ``experiments/redetection.py``
puts H to the test against the simulator's ground truth (false accepts and losses of both rules on
the same requests).

A corrective saccade looks for the target as it was re-detected, with another descriptor ``q'``: by
the triangle inequality ``d(q', f) >= d(q, f) - d(q, q')``, so ``m - d(q, q')`` bounds the new
descriptor's distance to everything that was at least ``m`` from ``q`` (:meth:`Distinctiveness.moved_by`),
and the features the window saw around it bound it too (:meth:`Distinctiveness.within`).
Distances are L2 between OpenCV SIFT descriptors (norm 512); positions centred px.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_learner.matching import Features, StereoFeatures

__all__ = ["SAME_PLACE_PX", "Distinctiveness", "distinctiveness"]

SAME_PLACE_PX = 1.0  # another feature this close to the target is the target (another orientation at one place)


@dataclass(frozen=True)
class Distinctiveness:
    """How far the target's descriptors lie from every other feature of the pair it was seen in (L2).

    ``left``: the left descriptor's nearest other left feature; ``right``: the same on the right;
    ``stereo``: the nearer of the left descriptor's nearest other right feature and the right
    descriptor's nearest other left feature. ``inf`` where there is no other feature.
    """

    left: float
    right: float
    stereo: float

    def __post_init__(self) -> None:
        for name in ("left", "right", "stereo"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value) or value < 0:
                raise ValueError(f"distinctiveness {name} must be a distance >= 0 (or inf), got {value!r}")

    def moved_by(self, left: float, right: float) -> Distinctiveness:
        """The bounds for descriptors that lie ``left``/``right`` from the ones measured (triangle inequality)."""
        return Distinctiveness(max(self.left - left, 0.0), max(self.right - right, 0.0),
                               max(self.stereo - max(left, right), 0.0))  # fmt: skip

    def within(self, after: StereoFeatures, left: npt.ArrayLike, right: npt.ArrayLike,
               descriptors: tuple[npt.ArrayLike, npt.ArrayLike]) -> Distinctiveness:  # fmt: skip
        """These bounds, tightened by the other features of ``after`` (e.g. a window) around the target found at
        ``left``/``right`` (centred px) with ``descriptors``."""
        own = _others(after.left, left, descriptors[0]), _others(after.right, right, descriptors[1])
        cross = min(_others(after.right, right, descriptors[0]), _others(after.left, left, descriptors[1]))
        return Distinctiveness(min(self.left, own[0]), min(self.right, own[1]), min(self.stereo, cross))


def _others(features: Features, at: npt.ArrayLike, descriptor: npt.ArrayLike) -> float:
    """Distance from ``descriptor`` to the nearest feature of ``features`` farther than SAME_PLACE_PX from ``at``."""
    if len(features) == 0:
        return math.inf
    elsewhere = np.hypot(*(features.centred - np.asarray(at, dtype=np.float64)).T) > SAME_PLACE_PX
    if not elsewhere.any():
        return math.inf
    diff = features.descriptors[elsewhere] - np.asarray(descriptor, dtype=np.float32)
    return float(np.sqrt(np.einsum("ij,ij->i", diff, diff).min()))


def distinctiveness(features: StereoFeatures, left: int, right: int) -> Distinctiveness:
    """The :class:`Distinctiveness` of the stereo correspondence of left feature ``left`` and right feature ``right``."""
    if not (0 <= left < len(features.left) and 0 <= right < len(features.right)):
        raise IndexError(f"features ({left}, {right}) outside the pair's {len(features.left)} left and {len(features.right)} right")
    pl, pr = features.left.centred[left], features.right.centred[right]
    ql, qr = features.left.descriptors[left], features.right.descriptors[right]
    return Distinctiveness(left=_others(features.left, pl, ql), right=_others(features.right, pr, qr),
                           stereo=min(_others(features.right, pr, ql), _others(features.left, pl, qr)))  # fmt: skip
