"""Debug pictures of motion vectors (like the paper's Figs. 2 and 6): pure OpenCV drawing."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.pixels import to_image

__all__ = ["draw_vectors"]


def draw_vectors(
    image: npt.NDArray[np.uint8],
    start: npt.ArrayLike,
    end: npt.ArrayLike,
    *,
    predicted: npt.ArrayLike | None = None,
    colour: tuple[int, int, int] = (0, 255, 255),
    predicted_colour: tuple[int, int, int] = (255, 80, 0),
) -> npt.NDArray[np.uint8]:
    """A BGR copy of ``image`` with vectors from ``start`` to ``end`` (``(n, 2)`` centred px) drawn in.

    ``predicted`` (``(n, 2)`` centred px), when given, is drawn from ``start`` in ``predicted_colour``.
    """
    canvas = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    size = (int(canvas.shape[1]), int(canvas.shape[0]))
    a = np.rint(to_image(np.asarray(start, dtype=np.float64).reshape(-1, 2), size)).astype(np.int32)
    b = np.rint(to_image(np.asarray(end, dtype=np.float64).reshape(-1, 2), size)).astype(np.int32)
    if predicted is not None:
        q = np.rint(to_image(np.asarray(predicted, dtype=np.float64).reshape(-1, 2), size)).astype(np.int32)
        cv2.polylines(canvas, [np.stack([s, e]) for s, e in zip(a, q)], False, predicted_colour, 1, cv2.LINE_AA)
    cv2.polylines(canvas, [np.stack([s, e]) for s, e in zip(a, b)], False, colour, 1, cv2.LINE_AA)
    for point in a:
        cv2.circle(canvas, (int(point[0]), int(point[1])), 2, colour, -1, cv2.LINE_AA)
    return np.asarray(canvas, dtype=np.uint8)
