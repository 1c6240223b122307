"""Pinhole camera with OpenCV's radial-tangential lens distortion, forward and exact inverse.

Pixel coordinates here are OpenCV image coordinates (origin at the centre of the top-left pixel,
x right, y down, in pixels); normalised coordinates are ``(X / Z, Y / Z)`` in the camera frame
(OpenCV axes: x right, y down, z forward). The distortion model is OpenCV's five-coefficient one
``(k1, k2, p1, p2, k3)``, so :func:`cv2.projectPoints` gives the same pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

__all__ = ["Intrinsics", "UndistortionError", "border_pixels"]

FloatArray = npt.NDArray[np.float64]


class UndistortionError(ArithmeticError):
    """The inverse of the lens distortion did not converge (distortion not invertible there)."""


@dataclass(frozen=True)
class Intrinsics:
    """Intrinsic calibration of one camera (focal lengths and principal point in pixels)."""

    width: int  # pixels
    height: int  # pixels
    fx: float  # pixels
    fy: float  # pixels
    cx: float  # pixels, image coordinates
    cy: float  # pixels, image coordinates
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)  # k1 k2 p1 p2 k3

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels."""
        return self.width, self.height

    def camera_matrix(self) -> FloatArray:
        """The ``(3, 3)`` matrix ``K``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def without_distortion(self) -> Intrinsics:
        """The same camera with an ideal lens."""
        return replace(self, distortion=(0.0, 0.0, 0.0, 0.0, 0.0))

    @property
    def has_distortion(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return any(coefficient != 0.0 for coefficient in self.distortion)

    def distort(self, normalised: npt.ArrayLike) -> FloatArray:
        """Ideal normalised coordinates ``(..., 2)`` to distorted normalised coordinates."""
        xy = np.asarray(normalised, dtype=np.float64)
        k1, k2, p1, p2, k3 = self.distortion
        x, y = xy[..., 0], xy[..., 1]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return np.stack([xd, yd], axis=-1)

    def _distortion_jacobian(self, xy: FloatArray) -> FloatArray:
        """``d distort / d xy`` as ``(..., 2, 2)``."""
        k1, k2, p1, p2, k3 = self.distortion
        x, y = xy[..., 0], xy[..., 1]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        slope = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
        jac = np.empty(xy.shape[:-1] + (2, 2))
        jac[..., 0, 0] = radial + 2.0 * slope * x * x + 2.0 * p1 * y + 6.0 * p2 * x
        jac[..., 0, 1] = 2.0 * slope * x * y + 2.0 * p1 * x + 2.0 * p2 * y
        jac[..., 1, 0] = jac[..., 0, 1]
        jac[..., 1, 1] = radial + 2.0 * slope * y * y + 6.0 * p1 * y + 2.0 * p2 * x
        return jac

    def undistort(self, distorted: npt.ArrayLike, *, tolerance: float = 1e-12, max_iterations: int = 50) -> FloatArray:
        """Distorted normalised coordinates ``(..., 2)`` to ideal ones, by Newton's method.

        Exact to ``tolerance`` (normalised units, i.e. about ``tolerance * fx`` pixels). Raises
        :class:`UndistortionError` where the iteration does not converge.
        """
        target = np.asarray(distorted, dtype=np.float64)
        if not self.has_distortion:
            return target.copy()
        xy = target.copy()
        for _ in range(max_iterations):
            residual = self.distort(xy) - target
            if float(np.max(np.abs(residual), initial=0.0)) < tolerance:
                return xy
            jac = self._distortion_jacobian(xy)
            det = jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]
            dx = (jac[..., 1, 1] * residual[..., 0] - jac[..., 0, 1] * residual[..., 1]) / det
            dy = (jac[..., 0, 0] * residual[..., 1] - jac[..., 1, 0] * residual[..., 0]) / det
            xy[..., 0] -= dx
            xy[..., 1] -= dy
        worst = float(np.max(np.abs(self.distort(xy) - target), initial=0.0))
        if not worst < tolerance * 1e3:
            raise UndistortionError(f"undistortion did not converge (residual {worst:.3g}); distortion {self.distortion}")
        return xy

    def pixels_to_normalised(self, pixels: npt.ArrayLike) -> FloatArray:
        """Distorted pixel coordinates ``(..., 2)`` to distorted normalised coordinates."""
        uv = np.asarray(pixels, dtype=np.float64)
        return np.stack([(uv[..., 0] - self.cx) / self.fx, (uv[..., 1] - self.cy) / self.fy], axis=-1)

    def normalised_to_pixels(self, normalised: npt.ArrayLike) -> FloatArray:
        """Normalised coordinates ``(..., 2)`` (already distorted, if wanted) to pixel coordinates."""
        xy = np.asarray(normalised, dtype=np.float64)
        return np.stack([self.fx * xy[..., 0] + self.cx, self.fy * xy[..., 1] + self.cy], axis=-1)

    def project(self, points_camera: npt.ArrayLike) -> FloatArray:
        """Camera-frame points ``(..., 3)`` (metres, z > 0) to distorted pixel coordinates ``(..., 2)``.

        Points with ``z <= 0`` give NaN.
        """
        points = np.asarray(points_camera, dtype=np.float64)
        z = points[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            normalised = points[..., :2] / np.where(z > 0.0, z, np.nan)[..., None]
        return self.normalised_to_pixels(self.distort(normalised))

    def rays(self, pixels: npt.ArrayLike) -> FloatArray:
        """Distorted pixel coordinates ``(..., 2)`` to camera-frame ray directions ``(x, y, 1)``."""
        ideal = self.undistort(self.pixels_to_normalised(pixels))
        return np.concatenate([ideal, np.ones(ideal.shape[:-1] + (1,))], axis=-1)

    def check_invertible(self, margin: float = 0.05) -> None:
        """Raise ``ValueError`` unless the distortion is one-to-one over the whole image.

        Undistorts the image border (plus ``margin`` of the size) and checks that the Jacobian of
        the distortion stays positive-definite-ish (positive determinant) on the segment from the
        centre to each border point, as a physical lens must.
        """
        border = border_pixels(self.width, self.height, margin, count=64)
        try:
            ideal = self.undistort(self.pixels_to_normalised(border))
        except UndistortionError as error:
            raise ValueError(f"lens distortion {self.distortion} is not invertible over the image: {error}") from error
        fractions = np.linspace(0.0, 1.0, 33)[:, None, None]
        jac = self._distortion_jacobian(fractions * ideal[None])
        det = jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]
        if not np.all(det > 0.0):
            raise ValueError(f"lens distortion {self.distortion} folds over within the image (Jacobian determinant <= 0)")


def border_pixels(width: int, height: int, margin: float = 0.0, count: int = 64) -> FloatArray:
    """Points ``(4 * count, 2)`` on the image border (pixel edges) grown by ``margin`` of its size."""
    mx, my = margin * width, margin * height
    xs = np.linspace(-0.5 - mx, width - 0.5 + mx, count)
    ys = np.linspace(-0.5 - my, height - 0.5 + my, count)
    top = np.stack([xs, np.full(count, ys[0])], axis=-1)
    bottom = np.stack([xs, np.full(count, ys[-1])], axis=-1)
    left = np.stack([np.full(count, xs[0]), ys], axis=-1)
    right = np.stack([np.full(count, xs[-1]), ys], axis=-1)
    return np.concatenate([top, bottom, left, right])
