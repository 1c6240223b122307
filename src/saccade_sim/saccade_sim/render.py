"""Geometric renderer: per-plane homographies with a z-buffer, then lens distortion, blur and noise.

For each camera the scene is first rendered into an *ideal* pinhole canvas (same focal lengths,
larger than the image so that it covers everything the distorted image sees). Every rectangle is
split into tiles of at most ``max_tile_m``; a tile inside the view frustum is clipped against it,
its texture is warped into the canvas with :func:`cv2.warpPerspective` from the mip level that
matches its on-screen texel density (no aliasing of far surfaces), and it is kept where its
inverse depth, which is affine in canvas pixels for a plane, beats the z-buffer. The canvas is
then resampled through the exact inverse of the lens distortion (:func:`cv2.remap` with
precomputed maps), blurred by the optics' Gaussian point-spread function, and sensor noise is
added (read noise plus signal-dependent shot noise) before rounding to 8 bits.

Noise is reproducible: the noise of camera ``c`` in frame ``f`` under seed ``s`` comes from
``numpy.random.SeedSequence([s, f, c])``, so the same ``(seed, frame, state)`` gives identical bytes.
"""

from __future__ import annotations

import functools
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
from scipy.special import ndtri

from .camera import Intrinsics, border_pixels
from .rig import Rig
from .scene import Scene
from .textures import TextureSpec, make_texture, texture_pyramid

__all__ = ["Canvas", "Renderer"]

FloatArray = npt.NDArray[np.float64]
UInt8Image = npt.NDArray[np.uint8]

_NEAR_M = 0.02  # near clipping distance, metres
_WARP_FLAGS = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
# Standard normal deviates at the 65536 quantiles (tails at about +-4.3 sigma): noise by table lookup.
_NOISE_TABLE = ndtri((np.arange(65536) + 0.5) / 65536.0).astype(np.float32)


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
            return Canvas(intrinsics.width, intrinsics.height, fx, fy, intrinsics.cx, intrinsics.cy, empty, empty,
                          _frustum(intrinsics.width, intrinsics.height, fx, fy, intrinsics.cx, intrinsics.cy), False)  # fmt: skip
        ideal = intrinsics.undistort(intrinsics.pixels_to_normalised(border_pixels(intrinsics.width, intrinsics.height, 0.0, 256)))
        x_min, y_min = ideal.min(axis=0) - margin_px / np.array([fx, fy])
        x_max, y_max = ideal.max(axis=0) + margin_px / np.array([fx, fy])
        cx, cy = -x_min * fx, -y_min * fy
        width, height = math.ceil((x_max - x_min) * fx) + 1, math.ceil((y_max - y_min) * fy) + 1
        columns, rows = np.meshgrid(np.arange(intrinsics.width, dtype=np.float64), np.arange(intrinsics.height, dtype=np.float64))
        normalised = intrinsics.undistort(intrinsics.pixels_to_normalised(np.stack([columns, rows], axis=-1)))
        map_x = (normalised[..., 0] * fx + cx).astype(np.float32)
        map_y = (normalised[..., 1] * fy + cy).astype(np.float32)
        return Canvas(width, height, fx, fy, cx, cy, map_x, map_y, _frustum(width, height, fx, fy, cx, cy), True)

    def camera_matrix(self) -> FloatArray:
        """``K`` of the canvas (3, 3)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


def _frustum(width: int, height: int, fx: float, fy: float, cx: float, cy: float) -> FloatArray:
    """Half-spaces ``(5, 4)`` of the canvas frustum (near plane and the four sides, half a pixel out)."""
    x_lo, x_hi = (-0.5 - cx) / fx, (width - 0.5 - cx) / fx
    y_lo, y_hi = (-0.5 - cy) / fy, (height - 0.5 - cy) / fy
    return np.array([[0, 0, 1, -_NEAR_M], [1, 0, -x_lo, 0], [-1, 0, x_hi, 0], [0, 1, -y_lo, 0], [0, -1, y_hi, 0]], dtype=np.float64)


@dataclass(frozen=True)
class _Tiles:
    """All scene tiles as arrays (world frame), for vectorised culling."""

    corners: FloatArray  # (T, 4, 3)
    origin: FloatArray  # (T, 3) world position of the *rectangle's* texture origin (top-left)
    u_axis: FloatArray  # (T, 3)
    v_axis: FloatArray  # (T, 3)
    normal: FloatArray  # (T, 3)
    two_sided: npt.NDArray[np.bool_]  # (T,)
    texels_per_m: FloatArray  # (T, 2) level-0 texels per metre along u and v
    texture: npt.NDArray[np.int64]  # (T,) index into the pyramids


def _tile_scene(scene: Scene, pyramids: list[tuple[UInt8Image, ...]], max_tile_m: float) -> _Tiles:
    rows: dict[str, list[FloatArray]] = {k: [] for k in ("corners", "origin", "u", "v", "n", "two", "rho", "tex")}
    for index, rect in enumerate(scene.rectangles):
        height_tex, width_tex = pyramids[index][0].shape
        rho = np.array([width_tex / rect.width_m, height_tex / rect.height_m])
        nu, nv = max(1, math.ceil(rect.width_m / max_tile_m)), max(1, math.ceil(rect.height_m / max_tile_m))
        u, v, origin = rect.u_axis, rect.v_axis, rect.origin
        us = np.linspace(0.0, rect.width_m, nu + 1)
        vs = np.linspace(0.0, rect.height_m, nv + 1)
        for i in range(nu):
            for j in range(nv):
                corners = [origin + a * u + b * v for a, b in ((us[i], vs[j]), (us[i + 1], vs[j]), (us[i + 1], vs[j + 1]), (us[i], vs[j + 1]))]
                rows["corners"].append(np.stack(corners))
                rows["origin"].append(origin)
                rows["u"].append(u)
                rows["v"].append(v)
                rows["n"].append(rect.normal)
                rows["two"].append(np.array(rect.two_sided))
                rows["rho"].append(rho)
                rows["tex"].append(np.array(index))
    return _Tiles(
        np.array(rows["corners"]), np.array(rows["origin"]), np.array(rows["u"]), np.array(rows["v"]), np.array(rows["n"]),
        np.array(rows["two"], dtype=bool), np.array(rows["rho"]), np.array(rows["tex"], dtype=np.int64),
    )  # fmt: skip


def _clip_polygon(points: list[list[float]], planes: list[list[float]]) -> list[list[float]]:
    """Sutherland-Hodgman clip of a convex polygon (vertex list) by half-spaces ``plane . [X, 1] >= 0``."""
    for px, py, pz, pw in planes:
        distance = [px * x + py * y + pz * z + pw for x, y, z in points]
        if min(distance) >= 0.0:
            continue
        if max(distance) < 0.0:
            return []
        kept: list[list[float]] = []
        count = len(points)
        for k in range(count):
            da, db = distance[k], distance[(k + 1) % count]
            if da >= 0.0:
                kept.append(points[k])
            if (da >= 0.0) != (db >= 0.0):
                f = da / (da - db)
                pa, pb = points[k], points[(k + 1) % count]
                kept.append([pa[0] + (pb[0] - pa[0]) * f, pa[1] + (pb[1] - pa[1]) * f, pa[2] + (pb[2] - pa[2]) * f])
        points = kept
    return points


@functools.lru_cache(maxsize=1024)
def _pyramid(spec: TextureSpec, size_m: tuple[float, float]) -> tuple[UInt8Image, ...]:
    """Mip pyramid of a surface texture, shared by every renderer in the process (read-only arrays)."""
    levels = texture_pyramid(make_texture(spec, size_m))
    for level in levels:
        level.setflags(write=False)
    return levels


@functools.lru_cache(maxsize=1)
def _pool() -> ThreadPoolExecutor:
    """One worker thread that draws the right image while the caller draws the left one."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="saccade_sim_render")


class Renderer:
    """Renders the stereo images of a rig in a scene (thread-safe; one per rig and scene)."""

    def __init__(self, rig: Rig, scene: Scene, *, max_tile_m: float = 1.5, parallel: bool = True) -> None:
        if not max_tile_m > 0.0:
            raise ValueError(f"max_tile_m must be > 0, got {max_tile_m!r}")
        self.rig = rig
        self.scene = scene
        self.pyramids = [_pyramid(r.texture, (r.width_m, r.height_m)) for r in scene.rectangles]
        self._tiles = _tile_scene(scene, self.pyramids, max_tile_m)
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

    @property
    def tile_count(self) -> int:
        """Number of planar tiles the scene is drawn with."""
        return int(self._tiles.corners.shape[0])

    def render(
        self, camera: int, pan: float, tilt: float, *, seed: int = 0, frame: int = 0,
        distortion: bool = True, blur: bool = True, noise: bool = True,
    ) -> UInt8Image:  # fmt: skip
        """The 8-bit ``(height, width)`` image of camera ``camera`` (0 left, 1 right) at ``(pan, tilt)`` degrees.

        ``distortion``, ``blur`` and ``noise`` switch the lens distortion, the optics' blur and the
        sensor noise off for tests; without distortion the image is an ideal pinhole image of the
        same focal lengths and principal point.
        """
        key = (float(pan), float(tilt), bool(distortion), bool(blur))
        still = self._still.get(camera)
        if still is not None and still[0] == key:
            optical = still[1]
        else:
            pose = self.rig.camera_pose(camera, pan, tilt, self.scene.head_pose)
            canvas = self.canvases[camera] if distortion else self._ideal_canvases[camera]
            image = self._draw(canvas, pose.rotation.T, -pose.rotation.T @ pose.translation, pose.translation)
            if canvas.resample:
                image = np.asarray(cv2.remap(image, canvas.map_x, canvas.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE), dtype=np.uint8)
            optical = self._optics(image, blur)
            self._still[camera] = (key, optical)
        return self._sensor(optical, camera, seed, frame, noise)

    def render_pair(self, pan: float, tilt: float, *, seed: int = 0, frame: int = 0, **options: bool) -> tuple[UInt8Image, UInt8Image]:
        """``(left, right)`` images at ``(pan, tilt)`` degrees (see :meth:`render`), drawn in parallel."""
        if not self._parallel:
            return self.render(0, pan, tilt, seed=seed, frame=frame, **options), self.render(1, pan, tilt, seed=seed, frame=frame, **options)
        right = _pool().submit(self.render, 1, pan, tilt, seed=seed, frame=frame, **options)
        left = self.render(0, pan, tilt, seed=seed, frame=frame, **options)
        return left, right.result()

    def _draw(self, canvas: Canvas, r_cw: FloatArray, t_cw: FloatArray, centre: FloatArray) -> UInt8Image:
        """The ideal canvas image for the camera with world-to-camera rotation ``r_cw``, translation ``t_cw``.

        ``centre`` is the camera's optical centre in the world (for back-face culling).
        """
        tiles = self._tiles
        image = np.full((canvas.height, canvas.width), round(self.rig.imaging.background_dn), np.uint8)
        zbuffer = np.zeros((canvas.height, canvas.width), np.float32)  # inverse depth, 0 = infinitely far
        grid_x, grid_y = self._grids[(canvas.width, canvas.height)]
        corners = tiles.corners @ r_cw.T + t_cw  # (T, 4, 3) camera frame
        distances = np.einsum("tkj,pj->tpk", corners, canvas.frustum[:, :3]) + canvas.frustum[None, :, 3, None]
        facing = np.einsum("tj,tj->t", tiles.normal, centre - tiles.corners[:, 0])
        visible = np.flatnonzero(~np.any(np.all(distances < 0.0, axis=2), axis=1) & (tiles.two_sided | (facing > 0.0)))
        if len(visible) == 0:
            return image
        # Clip the tiles that cross the frustum; project every polygon into the canvas.
        inside = np.all(distances[visible] >= 0.0, axis=(1, 2))
        polygons: list[FloatArray] = []
        keep: list[int] = []
        frustum = canvas.frustum.tolist()
        for k, t in enumerate(visible.tolist()):
            polygon = corners[t] if inside[k] else _clip_polygon(corners[t].tolist(), frustum)
            if len(polygon) >= 3:
                polygons.append(np.asarray(polygon, dtype=np.float64))
                keep.append(k)
        if not keep:
            return image
        visible = visible[keep]
        counts = np.array([len(polygon) for polygon in polygons])
        owner = np.repeat(np.arange(len(visible)), counts)
        points = np.concatenate(polygons)
        projected = points[:, :2] / points[:, 2:3] * [canvas.fx, canvas.fy] + [canvas.cx, canvas.cy]
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        low = np.maximum(np.floor(np.minimum.reduceat(projected, starts)), 0).astype(np.int64)
        high = np.minimum(np.ceil(np.maximum.reduceat(projected, starts)) + 1, [canvas.width, canvas.height]).astype(np.int64)
        # Plane -> canvas homographies, their inverses (canvas -> level-0 texel), and inverse-depth planes.
        u_c, v_c = tiles.u_axis[visible] @ r_cw.T, tiles.v_axis[visible] @ r_cw.T
        o_c, n_c = tiles.origin[visible] @ r_cw.T + t_cw, tiles.normal[visible] @ r_cw.T
        plane_to_canvas = canvas.camera_matrix() @ np.stack([u_c, v_c, o_c], axis=-1)
        plane_d = np.einsum("tj,tj->t", n_c, o_c)
        usable = (np.abs(plane_d) > 1e-9) & (np.abs(np.linalg.det(plane_to_canvas)) > 1e-12) & np.all(high > low, axis=1)
        to_texel = np.zeros_like(plane_to_canvas)
        to_texel[usable] = np.linalg.inv(plane_to_canvas[usable])
        rho = tiles.texels_per_m[visible]
        to_texel[:, :2] = to_texel[:, :2] * rho[:, :, None] - 0.5 * to_texel[:, 2:3]  # texel = rho * metres - 0.5
        levels = _mip_levels(to_texel[owner], projected, owner, starts, np.array([len(self.pyramids[i]) for i in tiles.texture[visible]]))
        warp = to_texel.copy()  # canvas ROI pixel -> level-L texel: scale the rows, shift the columns
        warp[:, :2] *= (0.5**levels)[:, None, None]
        warp[:, :, 2] += warp[:, :, 0] * low[:, 0:1] + warp[:, :, 1] * low[:, 1:2]
        with np.errstate(divide="ignore", invalid="ignore"):
            a = n_c[:, 0] / (canvas.fx * plane_d)
            b = n_c[:, 1] / (canvas.fy * plane_d)
            c = (n_c[:, 2] - n_c[:, 0] * canvas.cx / canvas.fx - n_c[:, 1] * canvas.cy / canvas.fy) / plane_d + a * low[:, 0] + b * low[:, 1]
        shifted = np.rint((projected - low[owner]) * 16.0).astype(np.int32)
        textures = [self.pyramids[i] for i in tiles.texture[visible].tolist()]
        for k in np.flatnonzero(usable).tolist():
            (x0, y0), (x1, y1) = low[k].tolist(), high[k].tolist()
            size = (x1 - x0, y1 - y0)
            texels = cv2.warpPerspective(textures[k][int(levels[k])], warp[k], size, flags=_WARP_FLAGS, borderMode=cv2.BORDER_REPLICATE)
            mask = np.zeros((size[1], size[0]), np.uint8)
            cv2.fillConvexPoly(mask, shifted[starts[k] : starts[k] + counts[k]], 255, cv2.LINE_8, 4)
            inverse_depth = cv2.addWeighted(grid_x[: size[1], : size[0]], float(a[k]), grid_y[: size[1], : size[0]], float(b[k]), float(c[k]))
            zroi = zbuffer[y0:y1, x0:x1]
            cv2.bitwise_and(mask, cv2.compare(inverse_depth, zroi, cv2.CMP_GT), dst=mask)
            cv2.copyTo(texels, mask, image[y0:y1, x0:x1])
            cv2.copyTo(inverse_depth, mask, zroi)
        return image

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
        standard = np.take(_NOISE_TABLE, rng.integers(0, 65536, size=signal.shape, dtype=np.uint16))
        variance = cv2.addWeighted(signal, imaging.shot_noise_gain, signal, 0.0, imaging.read_noise_dn**2)
        # the sum rounded to nearest (ties to even, as np.rint) and saturated to 0..255 in one pass
        return np.asarray(cv2.add(signal, cv2.multiply(standard, cv2.sqrt(variance)), dtype=cv2.CV_8U), dtype=np.uint8)


def _mip_levels(
    to_texel: FloatArray, points: FloatArray, owner: npt.NDArray[np.int64], starts: npt.NDArray[np.int64], available: npt.NDArray[np.int64]
) -> npt.NDArray[np.int64]:
    """Per polygon, the mip level whose texel spacing matches the canvas pixels at its finest vertex.

    ``to_texel`` ``(N, 3, 3)`` maps canvas pixels to level-0 texels for each of the ``N`` vertices
    ``points`` ``(N, 2)``; ``owner``/``starts`` group the vertices by polygon; ``available`` is the
    number of levels of each polygon's texture.
    """
    homogeneous = np.concatenate([points, np.ones((len(points), 1))], axis=1)
    w = np.einsum("nj,nj->n", to_texel[:, 2], homogeneous)
    mapped = np.einsum("nij,nj->ni", to_texel[:, :2], homogeneous) / w[:, None]
    # Jacobian of a homography at a point: (A - mapped h^T) / w, A its top-left 2x2 block, h its bottom row
    jac = (to_texel[:, :2, :2] - mapped[:, :, None] * to_texel[:, 2, None, :2]) / w[:, None, None]
    with np.errstate(invalid="ignore"):
        density = np.sqrt(np.abs(jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]))  # texels per pixel
    density = np.where(np.isfinite(density) & (density > 0.0), density, np.inf)
    finest = np.minimum.reduceat(density, starts)
    with np.errstate(divide="ignore"):
        level = np.rint(np.log2(np.where(np.isfinite(finest), finest, 1.0)))
    return np.clip(level, 0, available - 1).astype(np.int64)
