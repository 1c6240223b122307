"""SIFT on rendered pairs and the paper's threshold-free mutual matching, to check that the
simulated images give SIFT real work (tests, demo and benchmark of the simulator).

This is a diagnostic of the simulator, not the learner's matcher: the same rule as the paper
(sec. 3): a correspondence is kept when it is the mutual best (least-squares descriptor distance)
match left<->right before the saccade, left<->right after it, and before<->after in both cameras,
and the four matches close into one quadruple. Positions are OpenCV image coordinates (pixels).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

__all__ = ["Features", "SaccadeMatches", "match_saccade", "mutual_best", "sift_features"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Features:
    """SIFT keypoint positions ``(N, 2)`` (pixels) and descriptors ``(N, 128)``."""

    xy: FloatArray
    descriptors: npt.NDArray[np.float32]

    def __len__(self) -> int:
        return int(self.xy.shape[0])


@dataclass(frozen=True, eq=False)
class SaccadeMatches:
    """Consistent quadruples across a saccade: positions ``(N, 2)`` in the four images (pixels)."""

    left_before: FloatArray
    right_before: FloatArray
    left_after: FloatArray
    right_after: FloatArray

    def __len__(self) -> int:
        return int(self.left_before.shape[0])


def sift_features(image: npt.NDArray[np.uint8], detector: cv2.SIFT | None = None) -> Features:
    """Detect and describe SIFT features in an 8-bit image (OpenCV's default SIFT unless ``detector``)."""
    sift = detector if detector is not None else cv2.SIFT.create()
    keypoints, descriptors = sift.detectAndCompute(image, None)
    xy = np.array([kp.pt for kp in keypoints], dtype=np.float64).reshape(-1, 2)
    if descriptors is None:
        return Features(xy, np.zeros((0, 128), np.float32))
    return Features(xy, np.asarray(descriptors, dtype=np.float32))


def mutual_best(a: npt.NDArray[np.float32], b: npt.NDArray[np.float32]) -> npt.NDArray[np.int64]:
    """Index pairs ``(M, 2)`` ``(i, j)`` where ``b[j]`` is ``a[i]``'s nearest descriptor and vice versa."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((0, 2), np.int64)
    matches = cv2.BFMatcher(cv2.NORM_L2, crossCheck=True).match(a, b)
    return np.array([(m.queryIdx, m.trainIdx) for m in matches], dtype=np.int64).reshape(-1, 2)


def match_saccade(left_before: Features, right_before: Features, left_after: Features, right_after: Features) -> SaccadeMatches:
    """The quadruples that are mutual best matches in all four directions and consistent."""
    stereo_before = dict(mutual_best(left_before.descriptors, right_before.descriptors).tolist())
    stereo_after = dict(mutual_best(left_after.descriptors, right_after.descriptors).tolist())
    left_motion = dict(mutual_best(left_before.descriptors, left_after.descriptors).tolist())
    right_motion = dict(mutual_best(right_before.descriptors, right_after.descriptors).tolist())
    quadruples = []
    for i, j in stereo_before.items():
        k, m = left_motion.get(i), right_motion.get(j)
        if k is not None and m is not None and stereo_after.get(k) == m:
            quadruples.append((i, j, k, m))
    index = np.array(quadruples, dtype=np.int64).reshape(-1, 4)
    return SaccadeMatches(
        left_before.xy[index[:, 0]], right_before.xy[index[:, 1]], left_after.xy[index[:, 2]], right_after.xy[index[:, 3]]
    )
