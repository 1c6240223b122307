"""Image motion per degree of gaze shift, estimated from motion vectors (no calibration).

The one estimate the exploration planner (its field-of-view box), the forward model (its neighbour
metric) and the baselines share: the median motion of the left features over the median gaze shift.
Units: degrees and centred pixels.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["estimate_gain", "gain_from_norms", "gain_norms"]

FloatArray = npt.NDArray[np.float64]


def gain_norms(inputs: FloatArray, outputs: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per motion vector: the gaze shift ``|s(t+1) - s(t)|`` [deg] and the left feature's motion ``|p_l(t+1) - p_l(t)|``
    [px], what :func:`estimate_gain` takes the medians of (kept by callers that pool many saccades)."""
    return np.linalg.norm(inputs[:, 2:4] - inputs[:, 0:2], axis=1), np.linalg.norm(outputs[:, 0:2] - inputs[:, 4:6], axis=1)


def gain_from_norms(shifts: FloatArray, motions: FloatArray, default: float = 1.0) -> float:
    """Median motion over median shift (see :func:`gain_norms`); ``default`` when they hold no motion."""
    if shifts.shape[0] == 0:
        return default
    shift, motion = np.median(shifts), np.median(motions)
    return float(motion / shift) if shift > 0 and motion > 0 else default


def estimate_gain(inputs: FloatArray, outputs: FloatArray, default: float = 1.0) -> float:
    """Pixels of feature motion per degree of gaze shift: median ``|p_l(t+1) - p_l(t)|`` over median
    ``|s(t+1) - s(t)|``; ``default`` when the data hold no motion."""
    return gain_from_norms(*gain_norms(inputs, outputs), default=default)
