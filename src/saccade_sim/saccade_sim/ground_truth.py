"""Ground truth of the simulation, for evaluation only (never hand it to a learner).

Exact geometry of the same rig and scene the renderer draws: projection of world points into
both (distorted) images, back-projection of pixels onto the scene by ray casting (exact
undistortion by Newton's method), depths and visibility. Pixels are OpenCV image coordinates
(origin at the centre of the top-left pixel) unless ``centred=True``, which gives the algorithms'
centred coordinates (:mod:`saccade_core.pixels`). States are ``(pan, tilt)`` in degrees.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from saccade_core.head import HeadState
from saccade_core.pixels import to_centred, to_image

from .rig import Rig
from .scene import Scene
from .transforms import Pose

__all__ = ["GroundTruth", "StateLike"]

FloatArray = npt.NDArray[np.float64]
StateLike = HeadState | tuple[float, float]

_NEAR_M = 0.02  # the renderer's near clipping distance, metres
_CHUNK = 8192  # rays per ray-casting batch (memory: chunk x surfaces doubles)


def _pan_tilt(state: StateLike) -> tuple[float, float]:
    if isinstance(state, HeadState):
        return float(state.pan), float(state.tilt)
    pan, tilt = state
    return float(pan), float(tilt)


class GroundTruth:
    """Exact projection, back-projection and visibility for a rig in a scene."""

    def __init__(self, rig: Rig, scene: Scene) -> None:
        self.rig = rig
        self.scene = scene
        rects = scene.rectangles
        self._origin = np.array([r.origin for r in rects])  # (P, 3)
        self._u = np.array([r.u_axis for r in rects])
        self._v = np.array([r.v_axis for r in rects])
        self._normal = np.array([r.normal for r in rects])
        self._size = np.array([[r.width_m, r.height_m] for r in rects])
        self._two_sided = np.array([r.two_sided for r in rects], dtype=bool)
        self.surface_names: tuple[str, ...] = tuple(r.name for r in rects)

    def camera_pose(self, camera: int, state: StateLike) -> Pose:
        """World pose of camera ``camera`` (0 left, 1 right); OpenCV camera axes."""
        return self.rig.camera_pose(camera, *_pan_tilt(state), self.scene.head_pose)

    def project_camera(self, camera: int, points_world: npt.ArrayLike, state: StateLike, *, centred: bool = False) -> FloatArray:
        """Distorted pixel positions ``(..., 2)`` of world points ``(..., 3)`` in one camera (NaN behind it)."""
        points = np.asarray(points_world, dtype=np.float64)
        if points.shape[-1:] != (3,):
            raise ValueError(f"points_world must have shape (..., 3), got {points.shape}")
        local = self.camera_pose(camera, state).inverse().apply(points)
        pixels = self.rig.cameras[camera].intrinsics.project(local)
        return to_centred(pixels, self.rig.image_size) if centred else pixels

    def project(self, points_world: npt.ArrayLike, state: StateLike, *, centred: bool = False) -> tuple[FloatArray, FloatArray]:
        """``(left, right)`` distorted pixel positions ``(..., 2)`` of world points ``(..., 3)``."""
        return (
            self.project_camera(0, points_world, state, centred=centred),
            self.project_camera(1, points_world, state, centred=centred),
        )

    def rays(self, camera: int, pixels: npt.ArrayLike, state: StateLike, *, centred: bool = False) -> tuple[FloatArray, FloatArray]:
        """World ray ``(origin (3,), unit directions (..., 2) -> (..., 3))`` through distorted pixels."""
        uv = np.asarray(pixels, dtype=np.float64)
        if uv.shape[-1:] != (2,):
            raise ValueError(f"pixels must have shape (..., 2), got {uv.shape}")
        if centred:
            uv = to_image(uv, self.rig.image_size)
        pose = self.camera_pose(camera, state)
        directions = self.rig.cameras[camera].intrinsics.rays(uv) @ pose.rotation.T
        return pose.translation, directions / np.linalg.norm(directions, axis=-1, keepdims=True)

    def raycast(self, origin: npt.ArrayLike, directions: npt.ArrayLike) -> tuple[FloatArray, npt.NDArray[np.int64]]:
        """Distance along each unit ray ``(..., 3)`` to the first surface, and its index (inf and -1: no hit).

        One-sided surfaces (box faces) are hit only from the front, as the renderer draws them.
        """
        start = np.asarray(origin, dtype=np.float64).reshape(3)
        rays = np.asarray(directions, dtype=np.float64)
        flat = rays.reshape(-1, 3)
        distance = np.full(len(flat), np.inf)
        index = np.full(len(flat), -1, dtype=np.int64)
        offset = self._origin - start  # (P, 3)
        along_normal = np.einsum("pj,pj->p", offset, self._normal)
        for begin in range(0, len(flat), _CHUNK):
            chunk = flat[begin : begin + _CHUNK]
            denominator = chunk @ self._normal.T  # (n, P)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = along_normal[None, :] / denominator
            hit = start + t[:, :, None] * chunk[:, None, :] - self._origin[None]  # relative to each texture origin
            s = np.einsum("npj,pj->np", hit, self._u)
            r = np.einsum("npj,pj->np", hit, self._v)
            ok = (t > _NEAR_M) & (s >= 0.0) & (s <= self._size[:, 0]) & (r >= 0.0) & (r <= self._size[:, 1])
            ok &= self._two_sided[None, :] | (denominator < 0.0)
            t = np.where(ok, t, np.inf)
            best = np.argmin(t, axis=1)
            best_t = t[np.arange(len(chunk)), best]
            distance[begin : begin + len(chunk)] = best_t
            index[begin : begin + len(chunk)] = np.where(np.isfinite(best_t), best, -1)
        return distance.reshape(rays.shape[:-1]), index.reshape(rays.shape[:-1])

    def backproject(self, camera: int, pixels: npt.ArrayLike, state: StateLike, *, centred: bool = False) -> FloatArray:
        """World points ``(..., 3)`` seen at distorted pixels ``(..., 2)`` of camera ``camera`` (NaN: nothing there)."""
        origin, directions = self.rays(camera, pixels, state, centred=centred)
        distance, _ = self.raycast(origin, directions)
        return origin + np.where(np.isfinite(distance), distance, np.nan)[..., None] * directions

    def depth(self, camera: int, pixels: npt.ArrayLike, state: StateLike, *, centred: bool = False) -> FloatArray:
        """Depth (camera z, metres) of the scene at distorted pixels ``(..., 2)`` (NaN: nothing there)."""
        points = self.backproject(camera, pixels, state, centred=centred)
        return self.camera_pose(camera, state).inverse().apply(points)[..., 2]

    def surface_at(self, camera: int, pixels: npt.ArrayLike, state: StateLike, *, centred: bool = False) -> list[str | None]:
        """Name of the surface seen at each of the pixels ``(N, 2)`` (None: nothing)."""
        origin, directions = self.rays(camera, np.asarray(pixels, dtype=np.float64).reshape(-1, 2), state, centred=centred)
        _, index = self.raycast(origin, directions)
        return [self.surface_names[i] if i >= 0 else None for i in index.tolist()]

    def visible(self, points_world: npt.ArrayLike, state: StateLike, *, tolerance_m: float = 1e-3) -> npt.NDArray[np.bool_]:
        """``(..., 2)`` booleans: is each world point inside the image and unoccluded, in (left, right)?

        A point counts as unoccluded when the first surface along its ray lies within
        ``tolerance_m`` (plus 0.1 % of the distance) of it.
        """
        points = np.asarray(points_world, dtype=np.float64)
        width, height = self.rig.image_size
        result = []
        for camera in (0, 1):
            pixels = self.project_camera(camera, points, state)
            inside = (pixels[..., 0] >= -0.5) & (pixels[..., 0] <= width - 0.5) & (pixels[..., 1] >= -0.5) & (pixels[..., 1] <= height - 0.5)
            origin = self.camera_pose(camera, state).translation
            offset = points - origin
            span = np.linalg.norm(offset, axis=-1)
            distance, _ = self.raycast(origin, offset / np.maximum(span, 1e-12)[..., None])
            result.append(inside & (distance >= span - (tolerance_m + 1e-3 * span)))
        return np.stack(result, axis=-1)
