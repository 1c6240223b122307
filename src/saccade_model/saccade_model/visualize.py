"""Debug pictures of motion vectors (like the paper's Figs. 2 and 6) and of a centring saccade: pure OpenCV drawing."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.pixels import to_image

__all__ = ["draw_centring", "draw_vectors"]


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


def draw_centring(image: npt.NDArray[np.uint8], target: npt.ArrayLike, predicted: npt.ArrayLike, achieved: npt.ArrayLike | None) -> npt.NDArray[np.uint8]:
    """A BGR copy of ``image`` (taken after a centring saccade) annotated with the saccade (centred px ``(2,)`` each): the
    image centre, where the target should land (white cross); the target where it was before the move, with its motion to
    where the model ``predicted`` it (blue) and to where it was re-detected, ``achieved`` (yellow ring; None: lost); a legend."""
    start = np.asarray(target, dtype=np.float64).reshape(1, 2)
    after = start if achieved is None else np.asarray(achieved, dtype=np.float64).reshape(1, 2)
    canvas = draw_vectors(image, start, after, predicted=np.asarray(predicted, dtype=np.float64).reshape(1, 2))
    size = (int(canvas.shape[1]), int(canvas.shape[0]))
    centre = (int(round((size[0] - 1) / 2)), int(round((size[1] - 1) / 2)))
    cv2.drawMarker(canvas, centre, (255, 255, 255), cv2.MARKER_CROSS, 24, 1, cv2.LINE_AA)
    q = np.rint(to_image(np.asarray(predicted, dtype=np.float64).reshape(1, 2), size)).astype(np.int32)[0]
    cv2.drawMarker(canvas, (int(q[0]), int(q[1])), (255, 80, 0), cv2.MARKER_TILTED_CROSS, 12, 2, cv2.LINE_AA)
    if achieved is not None:
        a = np.rint(to_image(after, size)).astype(np.int32)[0]
        cv2.circle(canvas, (int(a[0]), int(a[1])), 8, (0, 255, 255), 2, cv2.LINE_AA)
    for row, (text, colour) in enumerate(
        (("+ image centre (goal)", (255, 255, 255)), ("x predicted", (255, 80, 0)), ("o achieved" if achieved is not None else "target lost", (0, 255, 255)))
    ):
        cv2.putText(canvas, text, (8, 18 + 16 * row), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
    return np.asarray(canvas, dtype=np.uint8)
