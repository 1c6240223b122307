"""Planar tiles and their drawing into a pinhole canvas with a z-buffer (the renderer's inner loop).

A set of rectangles is split into tiles of at most ``max_tile_m``; a tile inside the view frustum
is clipped against it, its texture is warped into the canvas with :func:`cv2.warpPerspective`
from the mip level that matches its on-screen texel density (no aliasing of far surfaces), and it
is kept where its inverse depth, which is affine in canvas pixels for a plane, beats the z-buffer.
The static scene is one :class:`TileSet` built once; things that move get a set per instant,
drawn into the same z-buffer.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from .surfaces import Rectangle
from .textures import TextureSpec, make_texture, texture_pyramid
from .transforms import Pose

__all__ = ["NEAR_M", "TileSet", "draw_tiles", "frustum_planes", "surface_pyramid", "visible_tiles"]

FloatArray = npt.NDArray[np.float64]
UInt8Image = npt.NDArray[np.uint8]
Grid = tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]

NEAR_M = 0.02  # near clipping distance, metres
_WARP_FLAGS = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP


@functools.lru_cache(maxsize=1024)
def surface_pyramid(spec: TextureSpec, size_m: tuple[float, float]) -> tuple[UInt8Image, ...]:
    """Mip pyramid of a surface texture, shared by every renderer in the process (read-only arrays)."""
    levels = texture_pyramid(make_texture(spec, size_m))
    for level in levels:
        level.setflags(write=False)
    return levels


def frustum_planes(width: int, height: int, fx: float, fy: float, cx: float, cy: float) -> FloatArray:
    """Half-spaces ``(5, 4)`` of a canvas frustum (near plane and the four sides, half a pixel out)."""
    x_lo, x_hi = (-0.5 - cx) / fx, (width - 0.5 - cx) / fx
    y_lo, y_hi = (-0.5 - cy) / fy, (height - 0.5 - cy) / fy
    return np.array([[0, 0, 1, -NEAR_M], [1, 0, -x_lo, 0], [-1, 0, x_hi, 0], [0, 1, -y_lo, 0], [0, -1, y_hi, 0]], dtype=np.float64)


@dataclass(frozen=True)
class TileSet:
    """Tiles of a set of rectangles as arrays (their parent frame), for vectorised culling."""

    corners: FloatArray  # (T, 4, 3)
    origin: FloatArray  # (T, 3) position of the *rectangle's* texture origin (top-left)
    u_axis: FloatArray  # (T, 3)
    v_axis: FloatArray  # (T, 3)
    normal: FloatArray  # (T, 3)
    two_sided: npt.NDArray[np.bool_]  # (T,)
    texels_per_m: FloatArray  # (T, 2) level-0 texels per metre along u and v
    texture: npt.NDArray[np.int64]  # (T,) index into ``pyramids``
    pyramids: tuple[tuple[UInt8Image, ...], ...]  # one per rectangle

    def __len__(self) -> int:
        return int(self.corners.shape[0])

    @staticmethod
    def of(rectangles: Sequence[Rectangle], max_tile_m: float, pyramids: Sequence[tuple[UInt8Image, ...]] | None = None) -> TileSet:
        """The tiles of ``rectangles`` (``pyramids``: their textures' mip pyramids, made when not given)."""
        if pyramids is None:
            pyramids = [surface_pyramid(r.texture, (r.width_m, r.height_m)) for r in rectangles]
        rows: dict[str, list[FloatArray]] = {k: [] for k in ("corners", "origin", "u", "v", "n", "two", "rho", "tex")}
        for index, rect in enumerate(rectangles):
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
        if not rows["corners"]:
            empty = np.zeros((0, 3))
            return TileSet(np.zeros((0, 4, 3)), empty, empty, empty, empty, np.zeros(0, bool), np.zeros((0, 2)), np.zeros(0, np.int64), ())
        return TileSet(
            np.array(rows["corners"]),
            np.array(rows["origin"]),
            np.array(rows["u"]),
            np.array(rows["v"]),
            np.array(rows["n"]),
            np.array(rows["two"], dtype=bool),
            np.array(rows["rho"]),
            np.array(rows["tex"], dtype=np.int64),
            tuple(pyramids),
        )

    def moved(self, pose: Pose) -> TileSet:
        """The same tiles carried by the rigid motion ``pose`` (into a new parent frame), textures shared."""
        rotation, translation = pose.rotation, pose.translation
        return TileSet(
            self.corners @ rotation.T + translation,
            self.origin @ rotation.T + translation,
            self.u_axis @ rotation.T,
            self.v_axis @ rotation.T,
            self.normal @ rotation.T,
            self.two_sided,
            self.texels_per_m,
            self.texture,
            self.pyramids,
        )

    @staticmethod
    def joined(sets: Sequence[TileSet]) -> TileSet:
        """One set of all the tiles of ``sets`` (each keeping its textures)."""
        if len(sets) == 1:
            return sets[0]
        offsets = np.cumsum([0] + [len(s.pyramids) for s in sets[:-1]])
        return TileSet(
            np.concatenate([s.corners for s in sets]),
            np.concatenate([s.origin for s in sets]),
            np.concatenate([s.u_axis for s in sets]),
            np.concatenate([s.v_axis for s in sets]),
            np.concatenate([s.normal for s in sets]),
            np.concatenate([s.two_sided for s in sets]),
            np.concatenate([s.texels_per_m for s in sets]),
            np.concatenate([s.texture + o for s, o in zip(sets, offsets, strict=True)]),
            tuple(p for s in sets for p in s.pyramids),
        )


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


def visible_tiles(
    tiles: TileSet, frustum: FloatArray, r_cw: FloatArray, t_cw: FloatArray, centre: FloatArray
) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int64]]:
    """``(corners in the camera frame (T, 4, 3), their frustum distances (T, 5, 4), indices of the tiles not culled)``.

    A tile is culled when all its corners lie outside one frustum plane, or when it is one-sided and
    faces away from the optical centre ``centre`` (tiles' parent frame).
    """
    corners = tiles.corners @ r_cw.T + t_cw  # (T, 4, 3) camera frame
    distances = np.einsum("tkj,pj->tpk", corners, frustum[:, :3]) + frustum[None, :, 3, None]
    facing = np.einsum("tj,tj->t", tiles.normal, centre - tiles.corners[:, 0])
    visible = np.flatnonzero(~np.any(np.all(distances < 0.0, axis=2), axis=1) & (tiles.two_sided | (facing > 0.0)))
    return corners, distances, visible


def draw_tiles(
    image: UInt8Image,
    zbuffer: npt.NDArray[np.float32],
    camera_matrix: FloatArray,
    frustum: FloatArray,
    grid: Grid,
    tiles: TileSet,
    r_cw: FloatArray,
    t_cw: FloatArray,
    centre: FloatArray,
) -> None:
    """Draw ``tiles`` into ``image`` where they beat ``zbuffer`` (inverse depth, 0 = infinitely far); both updated in place.

    One function on purpose: the culling, clipping, projection and homographies are computed for all
    tiles at once as arrays and then consumed by the per-tile warp loop; split up, the arrays would
    travel through several signatures for no gain.

    ``camera_matrix`` and ``frustum`` describe the canvas, ``grid`` its pixel coordinates;
    ``r_cw``, ``t_cw`` map the tiles' frame to the camera frame; ``centre`` is the optical centre in
    the tiles' frame (for back-face culling).
    """
    if len(tiles) == 0:
        return
    height, width = image.shape
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    grid_x, grid_y = grid
    corners, distances, visible = visible_tiles(tiles, frustum, r_cw, t_cw, centre)
    if len(visible) == 0:
        return
    # Clip the tiles that cross the frustum; project every polygon into the canvas.
    inside = np.all(distances[visible] >= 0.0, axis=(1, 2))
    polygons: list[FloatArray] = []
    keep: list[int] = []
    planes = frustum.tolist()
    for k, t in enumerate(visible.tolist()):
        polygon = corners[t] if inside[k] else _clip_polygon(corners[t].tolist(), planes)
        if len(polygon) >= 3:
            polygons.append(np.asarray(polygon, dtype=np.float64))
            keep.append(k)
    if not keep:
        return
    visible = visible[keep]
    counts = np.array([len(polygon) for polygon in polygons])
    owner = np.repeat(np.arange(len(visible)), counts)
    points = np.concatenate(polygons)
    projected = points[:, :2] / points[:, 2:3] * [fx, fy] + [cx, cy]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    low = np.maximum(np.floor(np.minimum.reduceat(projected, starts)), 0).astype(np.int64)
    high = np.minimum(np.ceil(np.maximum.reduceat(projected, starts)) + 1, [width, height]).astype(np.int64)
    # Plane -> canvas homographies, their inverses (canvas -> level-0 texel), and inverse-depth planes.
    u_c, v_c = tiles.u_axis[visible] @ r_cw.T, tiles.v_axis[visible] @ r_cw.T
    o_c, n_c = tiles.origin[visible] @ r_cw.T + t_cw, tiles.normal[visible] @ r_cw.T
    plane_to_canvas = camera_matrix @ np.stack([u_c, v_c, o_c], axis=-1)
    plane_d = np.einsum("tj,tj->t", n_c, o_c)
    usable = (np.abs(plane_d) > 1e-9) & (np.abs(np.linalg.det(plane_to_canvas)) > 1e-12) & np.all(high > low, axis=1)
    to_texel = np.zeros_like(plane_to_canvas)
    to_texel[usable] = np.linalg.inv(plane_to_canvas[usable])
    rho = tiles.texels_per_m[visible]
    to_texel[:, :2] = to_texel[:, :2] * rho[:, :, None] - 0.5 * to_texel[:, 2:3]  # texel = rho * metres - 0.5
    pyramids = tiles.pyramids
    levels = _mip_levels(to_texel[owner], projected, owner, starts, np.array([len(pyramids[i]) for i in tiles.texture[visible]]))
    warp = to_texel.copy()  # canvas ROI pixel -> level-L texel: scale the rows, shift the columns
    warp[:, :2] *= (0.5**levels)[:, None, None]
    warp[:, :, 2] += warp[:, :, 0] * low[:, 0:1] + warp[:, :, 1] * low[:, 1:2]
    with np.errstate(divide="ignore", invalid="ignore"):
        a = n_c[:, 0] / (fx * plane_d)
        b = n_c[:, 1] / (fy * plane_d)
        c = (n_c[:, 2] - n_c[:, 0] * cx / fx - n_c[:, 1] * cy / fy) / plane_d + a * low[:, 0] + b * low[:, 1]
    shifted = np.rint((projected - low[owner]) * 16.0).astype(np.int32)
    textures = [pyramids[i] for i in tiles.texture[visible].tolist()]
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
