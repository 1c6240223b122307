"""Conversion between image coordinates and the paper's centred pixel coordinates.

Image coordinates (OpenCV keypoints, ROS messages): origin at the centre of the top-left pixel,
x right, y down. Centred coordinates (every core algorithm): origin at the image centre
``((width - 1) / 2, (height - 1) / 2)``, x right, y down. This module is the one place where the
conversion happens.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from saccade_core.validation import positive_number

__all__ = ["image_centre", "to_centred", "to_image"]


def image_centre(image_size: tuple[int, int]) -> npt.NDArray[np.float64]:
    """The centre ``((w - 1) / 2, (h - 1) / 2)`` of an image of size ``(width, height)``."""
    width, height = image_size
    return np.array([(positive_number("image width", width, unit="px") - 1) / 2.0, (positive_number("image height", height, unit="px") - 1) / 2.0])


def to_centred(xy: npt.ArrayLike, image_size: tuple[int, int]) -> npt.NDArray[np.float64]:
    """Image coordinates ``(..., 2)`` to centred coordinates."""
    return np.asarray(xy, dtype=np.float64) - image_centre(image_size)


def to_image(xy: npt.ArrayLike, image_size: tuple[int, int]) -> npt.NDArray[np.float64]:
    """Centred coordinates ``(..., 2)`` to image coordinates."""
    return np.asarray(xy, dtype=np.float64) + image_centre(image_size)
