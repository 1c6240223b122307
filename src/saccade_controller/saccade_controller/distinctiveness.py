"""The distinctiveness of a centring target: how unlike every other feature of its image it is, before a saccade.

A target found again after a saccade by its nearest descriptor is only the target if nothing else
in the new image is nearer (today's whole-image rule, :mod:`saccade_controller.redetection`). The
window rule (:mod:`saccade_controller.windows`) sees only the image around the expected position
and stands in for the rest with a bound ``B`` measured before the saccade, from the whole pair the
target was seen in (:func:`distinctiveness`): no feature the window does not see is expected nearer
to the target's descriptor ``q`` than ``B``. The window rule accepts the window's nearest descriptor
``c`` only when ``d(q, c) < B`` and, with Lowe's ratio, ``d(q, c) < ratio * min(second(W), B)``; its
stereo check adds ``d(c_l, c_r) < ratio * B_stereo`` (``ratio`` 1 without the test) to the window's
mutual match; its fallbacks (a keypoint near the prediction, a description at it) must beat ``B`` too.

**The bound.** ``m``, the distance from ``q`` to its nearest *other* feature of the image (features
within :data:`SAME_PLACE_PX` of the target are the target: SIFT's duplicate keypoints, other
orientations at one place), is itself the minimum of one sample of the scene's features: a new
view of as many features comes nearer with probability 1/2 (measured: 35-54 % of the sides of 300
centring saccades on the simulated lab, the content entering the view). So ``B = m * p^(1/alpha)``:
below the nearest distances ``d_1 <= d_2 <= ...``, their distribution goes as ``F(d) ~ d^alpha``, whose
exponent the target's own :data:`TAIL_NEIGHBOURS` nearest other features give (Hill's estimator,
``alpha = (k - 1) / sum_i ln(d_k / d_i)``); the nearest of as many new features then falls below ``B``
with probability about ``(B / m)^alpha = p`` (:data:`UNSEEN_PROBABILITY`, 1 %; measured on 240 sides of
rendered saccades of two scenes: 0.4 %). Typical ``alpha`` 10-22, ``B / m`` 0.64-0.81.

**Why the window rule is at least as strict as the whole-image rule.** Split the new image's
features into those the window holds (``W``) and the rest (``O``). The whole-image rule accepts
``c`` when it is the nearest of ``W ∪ O`` to ``q``, within the radius, and (with a ratio)
``d(q, c) < ratio * second(W ∪ O)``. If no feature of ``O`` is nearer to ``q`` than ``B`` (which holds
with probability about ``1 - p`` per image), then ``d(q, o) >= B > d(q, c)`` for every ``o`` of ``O``:
``c`` is the nearest of all, and ``second(W ∪ O) >= min(second(W), B)``. So every window accept is a
whole-image accept; the stereo check likewise. ``experiments/redetection.py`` counts both rules'
decisions on the same images, their false accepts and losses against the simulator's ground truth.

A corrective saccade looks for the target as it was re-detected, with another descriptor ``q'``: by
the triangle inequality ``d(q', f) >= d(q, f) - d(q, q')``, so ``B - d(q, q')`` bounds the new
descriptor's distance to everything that was at least ``B`` from ``q`` (:meth:`Distinctiveness.moved_by`),
and the features the window saw around it bound it too (:meth:`Distinctiveness.within`).
Distances are L2 between OpenCV SIFT descriptors (norm 512); positions centred px.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_model.matching import Features, StereoFeatures

__all__ = ["SAME_PLACE_PX", "TAIL_NEIGHBOURS", "UNSEEN_PROBABILITY", "Distinctiveness", "distinctiveness", "unseen_bound"]

SAME_PLACE_PX = 1.0  # another feature this close to the target is the target (another orientation at one place)
UNSEEN_PROBABILITY = 0.01  # the chance that a new view's nearest other feature comes nearer than the bound
TAIL_NEIGHBOURS = 40  # nearest other features whose distances give the lower tail's exponent


@dataclass(frozen=True)
class Distinctiveness:
    """Bounds on how near another feature comes to the target's descriptors (L2; see the module docstring).

    ``left``: for the left descriptor, no left feature the window does not see is expected nearer;
    ``right``: the same on the right; ``stereo``: the nearer of the bounds for the left descriptor
    among the right features and the right descriptor among the left ones. ``inf``: no other feature.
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
        return Distinctiveness(max(self.left - left, 0.0), max(self.right - right, 0.0), max(self.stereo - max(left, right), 0.0))

    def within(self, after: StereoFeatures, left: npt.ArrayLike, right: npt.ArrayLike, descriptors: tuple[npt.ArrayLike, npt.ArrayLike]) -> Distinctiveness:
        """These bounds, tightened by the other features of ``after`` (e.g. a window) around the target found at
        ``left``/``right`` (centred px) with ``descriptors``."""
        own = _others(after.left, left, descriptors[0]), _others(after.right, right, descriptors[1])
        cross = min(_others(after.right, right, descriptors[0]), _others(after.left, left, descriptors[1]))
        return Distinctiveness(min(self.left, own[0]), min(self.right, own[1]), min(self.stereo, cross))


def _distances(features: Features, at: npt.ArrayLike, descriptor: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Distances from ``descriptor`` to the features farther than SAME_PLACE_PX from ``at`` (centred px)."""
    if len(features) == 0:
        return np.empty(0)
    elsewhere = np.hypot(*(features.centred - np.asarray(at, dtype=np.float64)).T) > SAME_PLACE_PX
    diff = features.descriptors[elsewhere] - np.asarray(descriptor, dtype=np.float32)
    return np.asarray(np.sqrt(np.einsum("ij,ij->i", diff, diff).astype(np.float64)), dtype=np.float64)


def _others(features: Features, at: npt.ArrayLike, descriptor: npt.ArrayLike) -> float:
    """Distance from ``descriptor`` to the nearest feature of ``features`` farther than SAME_PLACE_PX from ``at``."""
    d = _distances(features, at, descriptor)
    return float(d.min()) if d.size else math.inf


def unseen_bound(distances: npt.ArrayLike, probability: float = UNSEEN_PROBABILITY, neighbours: int = TAIL_NEIGHBOURS) -> float:
    """The distance below which the nearest of as many unseen features falls with about ``probability``, from the
    ``distances`` to the features seen: ``min * probability ** (1 / alpha)``, ``alpha`` Hill's estimate of the lower
    tail's exponent from the ``neighbours`` nearest (``inf`` without distances; the minimum itself with fewer than 3)."""
    if not 0 < probability < 1:
        raise ValueError(f"probability must lie in (0, 1), got {probability!r}")
    d = np.sort(np.asarray(distances, dtype=np.float64).reshape(-1))
    if d.size == 0:
        return math.inf
    k = min(int(neighbours), d.size)
    if k < 3 or d[0] <= 0:
        return float(d[0])
    spread = float(np.sum(np.log(d[k - 1] / d[: k - 1])))
    if spread <= 0:  # k equal distances: no tail to speak of; the minimum itself
        return float(d[0])
    alpha = (k - 1) / spread
    return float(d[0] * probability ** (1.0 / alpha))


def distinctiveness(features: StereoFeatures, left: int, right: int, probability: float = UNSEEN_PROBABILITY) -> Distinctiveness:
    """The :class:`Distinctiveness` of the stereo correspondence of left feature ``left`` and right feature ``right``
    of the pair ``features``: :func:`unseen_bound` of each descriptor's distances to the other features."""
    if not (0 <= left < len(features.left) and 0 <= right < len(features.right)):
        raise IndexError(f"features ({left}, {right}) outside the pair's {len(features.left)} left and {len(features.right)} right")
    pl, pr = features.left.centred[left], features.right.centred[right]
    ql, qr = features.left.descriptors[left], features.right.descriptors[right]

    def bound(f: Features, at: npt.ArrayLike, q: npt.ArrayLike) -> float:
        return unseen_bound(_distances(f, at, q), probability)

    return Distinctiveness(
        left=bound(features.left, pl, ql), right=bound(features.right, pr, qr), stereo=min(bound(features.right, pr, ql), bound(features.left, pl, qr))
    )
