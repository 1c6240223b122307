"""When each row of a frame sees the world: rolling-shutter row times and the weights of sub-exposures.

A frame starts at ``start_s`` (the first row's exposure start). With a rolling shutter of readout
``readout_s`` row ``r`` of ``height`` starts ``r / height * readout_s`` later. With motion blur each
row integrates over its own window of the exposure time: the frame is drawn at the midpoints of
``count`` equal sub-intervals of ``[start_s, start_s + span_s]`` (the span covering every row's
window) and a row's value is the average of the sub-exposures weighted by how much of its window
each sub-interval covers (a box filter in time: the integral of the moving image over the row's
exposure). Without motion blur each row is an instant, its start: the frame is drawn at ``count``
instants from the first row's start to the last's, and a row interpolates linearly between the
two nearest.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["row_starts", "row_weights", "sample_times"]

FloatArray = npt.NDArray[np.float64]


def row_starts(start_s: float, readout_s: float, height: int) -> FloatArray:
    """Exposure start of each of ``height`` rows, seconds."""
    return start_s + np.arange(height, dtype=np.float64) * (readout_s / height)


def sample_times(start_s: float, span_s: float, count: int, *, integrate: bool) -> FloatArray:
    """The ``count`` instants the frame is drawn at: midpoints of equal sub-intervals of the span when the rows
    ``integrate``, else from its start to its end."""
    if integrate:
        return start_s + (np.arange(count, dtype=np.float64) + 0.5) * (span_s / count)
    return start_s + np.linspace(0.0, span_s, count)


def row_weights(rows_s: FloatArray, window_s: float, times_s: FloatArray, *, integrate: bool) -> npt.NDArray[np.float32]:
    """``(rows, count)`` weights of the sub-exposures at ``times_s`` (from :func:`sample_times`) for rows starting at
    ``rows_s``: each row's window ``window_s`` covered by the sub-intervals (``integrate``), else linear interpolation
    at the row's start. Every row's weights sum to 1."""
    count = len(times_s)
    if integrate:
        step = (times_s[1] - times_s[0]) if count > 1 else max(window_s, 1e-9)
        edges = np.concatenate([times_s - 0.5 * step, times_s[-1:] + 0.5 * step])
        low = np.maximum(rows_s[:, None], edges[None, :-1])
        high = np.minimum(rows_s[:, None] + window_s, edges[None, 1:])
        overlap = np.clip(high - low, 0.0, None)
        return np.asarray(overlap / np.maximum(overlap.sum(axis=1, keepdims=True), 1e-15), dtype=np.float32)
    weights = np.zeros((len(rows_s), count))
    position = np.interp(rows_s, times_s, np.arange(count, dtype=np.float64))
    lower = np.clip(np.floor(position).astype(np.int64), 0, count - 1)
    upper = np.minimum(lower + 1, count - 1)
    fraction = position - lower
    weights[np.arange(len(rows_s)), lower] += 1.0 - fraction
    weights[np.arange(len(rows_s)), upper] += fraction
    return weights.astype(np.float32)
