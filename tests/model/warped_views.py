"""Real photographs (``skimage.data``) warped by known homographies into fake stereo views across a saccade."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt
from skimage import data

__all__ = ["apply_homography", "mosaic", "view", "view_homography"]

_PHOTOS = ("astronaut", "coffee", "chelsea", "rocket", "immunohistochemistry", "hubble_deep_field", "camera", "brick")


def mosaic(tile: int = 420) -> npt.NDArray[np.uint8]:
    """A 3 x 3 mosaic (BGR) of textured photographs, ``3 * tile`` pixels square."""
    tiles = []
    for name in (*_PHOTOS, "gravel"):
        image = getattr(data, name)()
        if image.ndim == 2:
            image = np.repeat(image[:, :, None], 3, axis=2)
        image = np.ascontiguousarray(image[:, :, :3][:, :, ::-1])
        tiles.append(cv2.resize(image, (tile, tile), interpolation=cv2.INTER_AREA))
    rows = [np.hstack(tiles[r * 3 : r * 3 + 3]) for r in range(3)]
    return np.vstack(rows)


def view_homography(dx: float, dy: float, angle_deg: float = 0.0, scale: float = 1.0, tilt: float = 0.0) -> npt.NDArray[np.float64]:
    """Homography from mosaic coordinates to a 640 x 480 view: translation, rotation about the view centre, scale, slight perspective."""
    c, s = np.cos(np.radians(angle_deg)) * scale, np.sin(np.radians(angle_deg)) * scale
    centre = np.array([[1, 0, 319.5], [0, 1, 239.5], [0, 0, 1.0]])
    rot = np.array([[c, -s, 0], [s, c, 0], [tilt, 0, 1.0]])
    shift = np.array([[1, 0, -dx], [0, 1, -dy], [0, 0, 1.0]])
    return centre @ rot @ shift


def view(scene: npt.NDArray[np.uint8], homography: npt.NDArray[np.float64], noise: float, rng: np.random.Generator) -> npt.NDArray[np.uint8]:
    """Render a 640 x 480 BGR view with sensor noise of ``noise`` grey levels."""
    image = cv2.warpPerspective(scene, homography, (640, 480), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    noisy = image.astype(np.float64) + rng.normal(0.0, noise, image.shape)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def apply_homography(homography: npt.NDArray[np.float64], xy: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Map image points ``(n, 2)`` through a homography."""
    p = np.asarray(xy, dtype=np.float64)
    h = np.hstack([p, np.ones((p.shape[0], 1))]) @ homography.T
    return h[:, :2] / h[:, 2:3]
