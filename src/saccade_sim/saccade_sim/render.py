"""Geometric renderer: per-plane homographies with a z-buffer, then lens distortion, blur and noise.

For each camera the scene is first rendered into an *ideal* pinhole canvas (same focal lengths,
larger than the image so that it covers everything the distorted image sees) by
:func:`saccade_sim.tiles.draw_tiles`: every rectangle is split into tiles, warped from the mip
level that matches its on-screen texel density and kept where it beats the z-buffer. The canvas is
then resampled through the exact inverse of the lens distortion (:func:`cv2.remap` with
precomputed maps), blurred by the optics' Gaussian point-spread function, and sensor noise is
added (read noise plus signal-dependent shot noise) before rounding to 8 bits.

Things that move (:meth:`Renderer.draw`) are drawn into the same z-buffer over a copy of the
static canvas, which is kept per camera for the pose last drawn; parts fixed to a camera
(:meth:`Renderer.draw_camera_frame`) are drawn in the camera's own frame. :mod:`saccade_sim.exposure`
composes these into the frames of a world with motion, exposure and photometric effects.

Noise is reproducible: the noise of camera ``c`` in frame ``f`` under seed ``s`` comes from
``numpy.random.SeedSequence([s, f, c])``, so the same ``(seed, frame, state)`` gives identical bytes.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TypeVar

import cv2
import numpy as np
import numpy.typing as npt
from scipy.special import ndtri

from saccade_core.validation import positive_number

from .camera import Intrinsics, border_pixels
from .rig import Rig
from .scene import Scene
from .surfaces import Rectangle
from .tiles import NEAR_M, TileSet, draw_tiles, frustum_planes, surface_pyramid, visible_tiles

__all__ = ["Canvas", "Region", "Renderer", "sensor_noise"]

FloatArray = npt.NDArray[np.float64]
UInt8Image = npt.NDArray[np.uint8]
Float32Image = npt.NDArray[np.float32]
T = TypeVar("T")
Region = tuple[int, int, int, int]  # (x0, y0, x1, y1): columns x0:x1, rows y0:y1 of an image

# Standard normal deviates at the 65536 quantiles (tails at about +-4.3 sigma): noise by table lookup.
_NOISE_TABLE = ndtri((np.arange(65536) + 0.5) / 65536.0).astype(np.float32)


def sensor_noise(signal: Float32Image, read_noise_dn: float, shot_noise_gain: float, rng: np.random.Generator) -> UInt8Image:
    """``signal`` (grey levels, >= 0) plus read and shot noise of variance ``read^2 + shot_gain * signal``, rounded
    to nearest (ties to even) and saturated to 0..255 in one pass."""
    standard = np.take(_NOISE_TABLE, rng.integers(0, 65536, size=signal.shape, dtype=np.uint16))
    variance = cv2.addWeighted(signal, shot_noise_gain, signal, 0.0, read_noise_dn**2)
    return np.asarray(cv2.add(signal, cv2.multiply(standard, cv2.sqrt(variance)), dtype=cv2.CV_8U), dtype=np.uint8)


@dataclass(frozen=True)
class Canvas:
    """The ideal pinhole image a camera's distorted image is resampled from."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    map_x: npt.NDArray[np.float32]  # (image h, w): canvas column of each image pixel
    map_y: npt.NDArray[np.float32]
    frustum: FloatArray  # (5, 4) planes; a camera-frame point X is inside where planes @ [X, 1] >= 0
    resample: bool  # False: the canvas is the image itself (ideal lens)

    @staticmethod
    def for_camera(intrinsics: Intrinsics, margin_px: float = 2.0) -> Canvas:
        """The canvas covering the undistorted image of ``intrinsics`` plus ``margin_px``.

        For an ideal lens the canvas is the image grid itself and no resampling takes place.
        """
        fx, fy = intrinsics.fx, intrinsics.fy
        if not intrinsics.has_distortion:
            empty = np.zeros((0, 0), np.float32)
            return Canvas(
                intrinsics.width,
                intrinsics.height,
                fx,
                fy,
                intrinsics.cx,
                intrinsics.cy,
                empty,
                empty,
                frustum_planes(intrinsics.width, intrinsics.height, fx, fy, intrinsics.cx, intrinsics.cy),
                False,
            )
        ideal = intrinsics.undistort(intrinsics.pixels_to_normalised(border_pixels(intrinsics.width, intrinsics.height, 0.0, 256)))
        x_min, y_min = ideal.min(axis=0) - margin_px / np.array([fx, fy])
        x_max, y_max = ideal.max(axis=0) + margin_px / np.array([fx, fy])
        cx, cy = -x_min * fx, -y_min * fy
        width, height = math.ceil((x_max - x_min) * fx) + 1, math.ceil((y_max - y_min) * fy) + 1
        columns, rows = np.meshgrid(np.arange(intrinsics.width, dtype=np.float64), np.arange(intrinsics.height, dtype=np.float64))
        normalised = intrinsics.undistort(intrinsics.pixels_to_normalised(np.stack([columns, rows], axis=-1)))
        map_x = (normalised[..., 0] * fx + cx).astype(np.float32)
        map_y = (normalised[..., 1] * fy + cy).astype(np.float32)
        return Canvas(width, height, fx, fy, cx, cy, map_x, map_y, frustum_planes(width, height, fx, fy, cx, cy), True)

    def camera_matrix(self) -> FloatArray:
        """``K`` of the canvas (3, 3)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@functools.lru_cache(maxsize=1)
def _pool() -> ThreadPoolExecutor:
    """One worker thread that draws the right image while the caller draws the left one."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="saccade_sim_render")


def _world_to_camera(pose_rotation: FloatArray, pose_translation: FloatArray) -> tuple[FloatArray, FloatArray]:
    return pose_rotation.T, -pose_rotation.T @ pose_translation


class Renderer:
    """Renders the stereo images of a rig in a scene (thread-safe for distinct cameras; one per rig and scene)."""

    def __init__(self, rig: Rig, scene: Scene, *, max_tile_m: float = 1.5, parallel: bool = True) -> None:
        positive_number("max_tile_m", max_tile_m, unit="m")
        self.rig = rig
        self.scene = scene
        self.max_tile_m = float(max_tile_m)
        self.pyramids = [surface_pyramid(r.texture, (r.width_m, r.height_m)) for r in scene.rectangles]
        self._tiles = TileSet.of(scene.rectangles, max_tile_m, self.pyramids)
        self.canvases = tuple(Canvas.for_camera(camera.intrinsics) for camera in rig.cameras)
        self._ideal_canvases = tuple(Canvas.for_camera(camera.intrinsics.without_distortion()) for camera in rig.cameras)
        self._grids: dict[tuple[int, int], tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]] = {}
        for canvas in self.canvases + self._ideal_canvases:
            key = (canvas.width, canvas.height)
            if key not in self._grids:
                self._grids[key] = np.meshgrid(np.arange(canvas.width, dtype=np.float32), np.arange(canvas.height, dtype=np.float32))
        self._parallel = parallel
        # per camera: the noiseless (drawn, distorted, blurred) image of the last pose rendered, so a head at
        # rest (most of the time) costs only fresh sensor noise per frame; the result is the same either way
        self._still: dict[int, tuple[tuple[float, float, bool, bool], npt.NDArray[np.float32] | UInt8Image]] = {}
        self._still_locks = (threading.Lock(), threading.Lock())  # one drawing of a camera's pose at a time (prepare)
        # per camera: the static canvas and its z-buffer at the last pose drawn with moving things in front
        self._static: dict[int, tuple[tuple[float, float, bool], UInt8Image, npt.NDArray[np.float32]]] = {}

    def for_scene(self, scene: Scene) -> Renderer:
        """A renderer of the same rig for ``scene`` (e.g. the scene after a change), sharing the lens maps."""
        other = object.__new__(Renderer)
        other.__dict__.update(self.__dict__)
        other.scene = scene
        other.pyramids = [surface_pyramid(r.texture, (r.width_m, r.height_m)) for r in scene.rectangles]
        other._tiles = TileSet.of(scene.rectangles, self.max_tile_m, other.pyramids)
        other._still, other._static = {}, {}
        return other

    @property
    def tile_count(self) -> int:
        """Number of planar tiles the scene is drawn with."""
        return len(self._tiles)

    def render(
        self,
        camera: int,
        pan: float,
        tilt: float,
        *,
        seed: int = 0,
        frame: int = 0,
        distortion: bool = True,
        blur: bool = True,
        noise: bool = True,
    ) -> UInt8Image:
        """The 8-bit ``(height, width)`` image of camera ``camera`` (0 left, 1 right) at ``(pan, tilt)`` degrees.

        ``distortion``, ``blur`` and ``noise`` switch the lens distortion, the optics' blur and the
        sensor noise off for tests; without distortion the image is an ideal pinhole image of the
        same focal lengths and principal point.
        """
        return self._sensor(self.optical(camera, pan, tilt, distortion=distortion, blur=blur), camera, seed, frame, noise)

    def optical(self, camera: int, pan: float, tilt: float, *, distortion: bool = True, blur: bool = True) -> Float32Image | UInt8Image:
        """The noiseless image of the static scene (float32 grey levels after the optics' blur; 8-bit without blur).

        Kept per camera for the last pose: do not write into it.
        """
        key = (float(pan), float(tilt), bool(distortion), bool(blur))
        with self._still_locks[camera]:  # a pose being prepared is waited for, not drawn twice
            still = self._still.get(camera)
            if still is not None and still[0] == key:
                return still[1]
            pose = self.rig.camera_pose(camera, pan, tilt, self.scene.head_pose)
            canvas = self.canvases[camera] if distortion else self._ideal_canvases[camera]
            image, _ = self._draw(canvas, *_world_to_camera(pose.rotation, pose.translation), pose.translation)
            optical = self._optics(self._resample(canvas, image), blur)
            self._still[camera] = (key, optical)
            return optical

    def prepare(self, pan: float, tilt: float) -> None:
        """Draw both cameras' noiseless images at ``(pan, tilt)`` degrees now and keep them (:meth:`optical`), e.g. while
        the head moves there: the first :meth:`render` there then adds only the sensor noise. Changes no image."""
        self.on_cameras(lambda camera: self.optical(camera, pan, tilt))

    def render_pair(self, pan: float, tilt: float, *, seed: int = 0, frame: int = 0, **options: bool) -> tuple[UInt8Image, UInt8Image]:
        """``(left, right)`` images at ``(pan, tilt)`` degrees (see :meth:`render`), drawn in parallel."""
        if not self._parallel:
            return self.render(0, pan, tilt, seed=seed, frame=frame, **options), self.render(1, pan, tilt, seed=seed, frame=frame, **options)
        right = _pool().submit(self.render, 1, pan, tilt, seed=seed, frame=frame, **options)
        left = self.render(0, pan, tilt, seed=seed, frame=frame, **options)
        return left, right.result()

    def on_cameras(self, function: Callable[[int], T]) -> tuple[T, T]:
        """``(function(0), function(1))``, the right camera's call on the worker thread when drawing in parallel."""
        if not self._parallel:
            return function(0), function(1)
        right = _pool().submit(function, 1)
        return function(0), right.result()

    def draw(
        self, camera: int, pan: float, tilt: float, dynamic: TileSet | None = None, *, distortion: bool = True, region: Region | None = None
    ) -> UInt8Image:
        """The distorted 8-bit image (before blur and noise) of the static scene with ``dynamic`` tiles (world frame).

        The static canvas of the pose is drawn once and kept per camera; the moving tiles are drawn
        over a copy of it, into the same z-buffer. ``region`` ``(x0, y0, x1, y1)``: only that part of
        the image (columns ``x0:x1``, rows ``y0:y1``).
        """
        pose = self.rig.camera_pose(camera, pan, tilt, self.scene.head_pose)
        r_cw, t_cw = _world_to_camera(pose.rotation, pose.translation)
        canvas = self.canvases[camera] if distortion else self._ideal_canvases[camera]
        key = (float(pan), float(tilt), bool(distortion))
        kept = self._static.get(camera)
        if kept is None or kept[0] != key:
            image, zbuffer = self._draw(canvas, r_cw, t_cw, pose.translation)
            kept = (key, image, zbuffer)
            self._static[camera] = kept
        image, zbuffer = kept[1].copy(), kept[2].copy()
        if dynamic is not None:
            draw_tiles(
                image, zbuffer, canvas.camera_matrix(), canvas.frustum, self._grids[(canvas.width, canvas.height)], dynamic, r_cw, t_cw, pose.translation
            )
        return self._resample(canvas, image, region)

    def image_region(self, camera: int, pan: float, tilt: float, tiles: TileSet, pad_px: int = 3) -> Region | None:
        """The part ``(x0, y0, x1, y1)`` of camera ``camera``'s (distorted) image that ``tiles`` (world frame) can cover at
        ``(pan, tilt)``, grown by ``pad_px``; empty when they are out of view; None when they reach behind the camera."""
        pose = self.rig.camera_pose(camera, pan, tilt, self.scene.head_pose)
        r_cw, t_cw = _world_to_camera(pose.rotation, pose.translation)
        points = tiles.corners.reshape(-1, 3) @ r_cw.T + t_cw
        if len(points) == 0:
            return (0, 0, 0, 0)
        if np.any(points[:, 2] <= NEAR_M):
            return None
        canvas = self.canvases[camera]
        x = points[:, 0] / points[:, 2] * canvas.fx + canvas.cx
        y = points[:, 1] / points[:, 2] * canvas.fy + canvas.cy
        low, high = (float(x.min()) - pad_px, float(y.min()) - pad_px), (float(x.max()) + pad_px, float(y.max()) + pad_px)
        width, height = self.rig.image_size
        if not canvas.resample:
            x0, y0 = max(int(math.floor(low[0])), 0), max(int(math.floor(low[1])), 0)
            x1, y1 = min(int(math.ceil(high[0])) + 1, width), min(int(math.ceil(high[1])) + 1, height)
            return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else (0, 0, 0, 0)
        inside = (canvas.map_x >= low[0]) & (canvas.map_x <= high[0]) & (canvas.map_y >= low[1]) & (canvas.map_y <= high[1])
        rows, columns = np.flatnonzero(inside.any(axis=1)), np.flatnonzero(inside.any(axis=0))
        if len(rows) == 0:
            return (0, 0, 0, 0)
        return int(columns[0]), int(rows[0]), int(columns[-1]) + 1, int(rows[-1]) + 1

    def in_view(self, camera: int, pan: float, tilt: float, tiles: TileSet) -> bool:
        """Whether any of ``tiles`` (world frame) lies at least partly inside camera ``camera``'s view at ``(pan, tilt)``."""
        if len(tiles) == 0:
            return False
        pose = self.rig.camera_pose(camera, pan, tilt, self.scene.head_pose)
        _, _, visible = visible_tiles(tiles, self.canvases[camera].frustum, *_world_to_camera(pose.rotation, pose.translation), pose.translation)
        return len(visible) > 0

    def draw_camera_frame(self, camera: int, rectangles: Sequence[Rectangle], *, distortion: bool = True) -> tuple[Float32Image, Float32Image]:
        """``(image, coverage)`` of ``rectangles`` given in camera ``camera``'s own frame, on nothing (float32, distorted).

        ``coverage`` is 1 where a rectangle is seen, 0 elsewhere (fractional at the resampled edges);
        ``image`` is 0 where nothing is.
        """
        canvas = self.canvases[camera] if distortion else self._ideal_canvases[camera]
        image = np.zeros((canvas.height, canvas.width), np.uint8)
        zbuffer = np.zeros((canvas.height, canvas.width), np.float32)
        tiles = TileSet.of(rectangles, self.max_tile_m)
        draw_tiles(
            image, zbuffer, canvas.camera_matrix(), canvas.frustum, self._grids[(canvas.width, canvas.height)], tiles, np.eye(3), np.zeros(3), np.zeros(3)
        )
        covered = (zbuffer > 0.0).astype(np.float32)
        if canvas.resample:
            image_f = np.asarray(cv2.remap(image.astype(np.float32), canvas.map_x, canvas.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE), np.float32)
            covered = np.asarray(cv2.remap(covered, canvas.map_x, canvas.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE), np.float32)
            return image_f, covered
        return image.astype(np.float32), covered

    def optics(self, image: UInt8Image | Float32Image) -> Float32Image:
        """The optics' blur of a drawn image (float32 grey levels)."""
        sigma = self.rig.imaging.blur_sigma_px
        if sigma <= 0.0:
            return image.astype(np.float32)
        return np.asarray(cv2.GaussianBlur(image.astype(np.float32), (0, 0), sigma), dtype=np.float32)

    def _resample(self, canvas: Canvas, image: UInt8Image, region: Region | None = None) -> UInt8Image:
        """The distorted image (or its ``region``) resampled from ``canvas`` (the canvas itself for an ideal lens)."""
        if region is not None:
            x0, y0, x1, y1 = region
            if not canvas.resample:
                return image[y0:y1, x0:x1]
            return np.asarray(
                cv2.remap(image, canvas.map_x[y0:y1, x0:x1], canvas.map_y[y0:y1, x0:x1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE), dtype=np.uint8
            )
        if not canvas.resample:
            return image
        return np.asarray(cv2.remap(image, canvas.map_x, canvas.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE), dtype=np.uint8)

    def _draw(self, canvas: Canvas, r_cw: FloatArray, t_cw: FloatArray, centre: FloatArray) -> tuple[UInt8Image, npt.NDArray[np.float32]]:
        """The ideal canvas image of the static scene and its z-buffer (inverse depth) for the camera with
        world-to-camera rotation ``r_cw``, translation ``t_cw``; ``centre``: its optical centre in the world."""
        image = np.full((canvas.height, canvas.width), round(self.rig.imaging.background_dn), np.uint8)
        zbuffer = np.zeros((canvas.height, canvas.width), np.float32)  # inverse depth, 0 = infinitely far
        draw_tiles(image, zbuffer, canvas.camera_matrix(), canvas.frustum, self._grids[(canvas.width, canvas.height)], self._tiles, r_cw, t_cw, centre)
        return image, zbuffer

    def _optics(self, image: UInt8Image, blur: bool) -> npt.NDArray[np.float32] | UInt8Image:
        """The optics' blur (a float32 irradiance image; the 8-bit image itself without blur)."""
        sigma = self.rig.imaging.blur_sigma_px
        if not (blur and sigma > 0.0):
            return image
        return np.asarray(cv2.GaussianBlur(image.astype(np.float32), (0, 0), sigma), dtype=np.float32)

    def _sensor(self, optical: npt.NDArray[np.float32] | UInt8Image, camera: int, seed: int, frame: int, noise: bool) -> UInt8Image:
        """Sensor noise of frame ``frame`` (deterministic in ``(seed, frame, camera)``) on the optical image; 8-bit result."""
        imaging = self.rig.imaging
        noisy = noise and (imaging.read_noise_dn > 0.0 or imaging.shot_noise_gain > 0.0)
        if optical.dtype == np.uint8 and not noisy:
            return np.array(optical, dtype=np.uint8)
        signal = optical.astype(np.float32)  # a copy: the optical image may be reused
        if not noisy:
            np.clip(signal, 0.0, 255.0, out=signal)
            return np.rint(signal, out=signal).astype(np.uint8)
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, frame, camera])))
        return sensor_noise(signal, imaging.read_noise_dn, imaging.shot_noise_gain, rng)
