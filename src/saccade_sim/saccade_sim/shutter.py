"""When each row of a frame sees the world: rolling-shutter row times and the weights of sub-exposures.

A frame starts at ``start_s`` (the first row's exposure start). With a rolling shutter of readout
``readout_s`` row ``r`` of ``height`` starts ``r / height * readout_s`` later; each row integrates
over its own window of ``window_s`` (the exposure time with motion blur; 0 for an instantaneous
sample). The frame is drawn at ``count`` instants, the midpoints of equal sub-intervals of
``[start_s, start_s + span_s]``; a row's value is the average of the sub-exposures weighted by how
much of its window each sub-interval covers (a box filter in time: physically, the integral of the
moving image over the row's exposure).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["row_starts", "row_weights", "sample_times"]

FloatArray = npt.NDArray[np.float64]


def row_starts(start_s: float, readout_s: float, height: int) -> FloatArray:
    """Exposure start of each of ``height`` rows, seconds."""
    return start_s + np.arange(height, dtype=np.float64) * (readout_s / height)


def sample_times(start_s: float, span_s: float, count: int) -> FloatArray:
    """The ``count`` instants the frame is drawn at: midpoints of equal sub-intervals of the span."""
    return start_s + (np.arange(count, dtype=np.float64) + 0.5) * (span_s / count)


def row_weights(rows_s: FloatArray, window_s: float, start_s: float, span_s: float, count: int) -> npt.NDArray[np.float32]:
    """``(rows, count)`` weights of the sub-exposures for rows starting at ``rows_s`` with windows of ``window_s``.

    Each row's weights sum to 1; a zero window is taken as one sub-interval long (the row sees
    the instants nearest its start).
    """
    step = span_s / count
    window = window_s if window_s > 0.0 else step
    edges = start_s + np.arange(count + 1, dtype=np.float64) * step
    low = np.maximum(rows_s[:, None], edges[None, :-1])
    high = np.minimum(rows_s[:, None] + window, edges[None, 1:])
    overlap = np.clip(high - low, 0.0, None)
    total = overlap.sum(axis=1, keepdims=True)
    nearest = np.clip(((rows_s - start_s) / step).astype(np.int64), 0, count - 1)
    fallback = np.zeros_like(overlap)
    fallback[np.arange(len(rows_s)), nearest] = 1.0
    weights = np.where(total > 0.0, overlap / np.where(total > 0.0, total, 1.0), fallback)
    return weights.astype(np.float32)
