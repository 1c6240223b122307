"""Ground truth of the simulation, for evaluation only (never hand it to a learner).

Exact geometry of the same rig and scene the renderer draws: projection of world points into
both (distorted) images, back-projection of pixels onto the scene by ray casting (exact
undistortion by Newton's method), depths and visibility. Pixels are OpenCV image coordinates
(origin at the centre of the top-left pixel) unless ``centred=True``, which gives the algorithms'
centred coordinates (:mod:`saccade_core.pixels`). States are ``(pan, tilt)`` in degrees.

In a world with movers and head-fixed parts (:mod:`saccade_sim.world`) the casts see them too:
the head-fixed parts always (they ride on the tilt platform: they need only the state), the
movers where a ``time`` is given (seconds on the head's clock: where they are then; a ``time``
array gives each pixel its own, e.g. a rolling shutter's row times). Without ``time`` the movers
are left out. :meth:`GroundTruth.classify` says what each pixel sees (:class:`Seen`),
:meth:`GroundTruth.true_matches` which motion vectors are true matches of the static scene.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from saccade_core.head import HeadState
from saccade_core.pixels import to_centred, to_image
from saccade_core.validation import non_negative_number

from .rig import Rig
from .scene import Scene
from .surfaces import Rectangle
from .transforms import Pose

if TYPE_CHECKING:
    from .world import WorldProfile

__all__ = ["GroundTruth", "Seen", "StateLike", "TimeLike"]

FloatArray = npt.NDArray[np.float64]
StateLike = HeadState | tuple[float, float]
TimeLike = float | npt.ArrayLike | None

_NEAR_M = 0.02  # the renderer's near clipping distance, metres
_CHUNK = 8192  # rays per ray-casting batch (memory: chunk x surfaces doubles)
_TIME_QUANTUM_S = 1e-3  # per-pixel times are grouped to this (a mover at 1.5 m/s moves 1.5 mm)


class Seen(enum.IntEnum):
    """What a pixel sees (:meth:`GroundTruth.classify`)."""

    NOTHING = 0  # no surface (the background grey)
    STATIC = 1  # the static scene
    MOVER = 2  # something moving on its own
    HEAD_FIXED = 3  # a part fixed to the head


def _pan_tilt(state: StateLike) -> tuple[float, float]:
    if isinstance(state, HeadState):
        return float(state.pan), float(state.tilt)
    pan, tilt = state
    return float(pan), float(tilt)


@dataclass(frozen=True)
class _Surfaces:
    """Rectangles as arrays for ray casting, each with what it is."""

    origin: FloatArray  # (P, 3)
    u: FloatArray
    v: FloatArray
    normal: FloatArray
    size: FloatArray  # (P, 2)
    two_sided: npt.NDArray[np.bool_]
    kind: npt.NDArray[np.int8]  # Seen per surface
    names: tuple[str, ...]

    @staticmethod
    def of(rectangles: Sequence[Rectangle], kind: Seen) -> _Surfaces:
        count = len(rectangles)
        return _Surfaces(
            np.array([r.origin for r in rectangles]).reshape(count, 3),
            np.array([r.u_axis for r in rectangles]).reshape(count, 3),
            np.array([r.v_axis for r in rectangles]).reshape(count, 3),
            np.array([r.normal for r in rectangles]).reshape(count, 3),
            np.array([[r.width_m, r.height_m] for r in rectangles]).reshape(count, 2),
            np.array([r.two_sided for r in rectangles], dtype=bool),
            np.full(count, int(kind), np.int8),
            tuple(r.name for r in rectangles),
        )

    def __add__(self, other: _Surfaces) -> _Surfaces:
        if len(other.names) == 0:
            return self
        join = np.concatenate
        return _Surfaces(
            join([self.origin, other.origin]),
            join([self.u, other.u]),
            join([self.v, other.v]),
            join([self.normal, other.normal]),
            join([self.size, other.size]),
            join([self.two_sided, other.two_sided]),
            join([self.kind, other.kind]),
            self.names + other.names,
        )


class GroundTruth:
    """Exact projection, back-projection and visibility for a rig in a scene (and a world's movers and head-fixed parts)."""

    def __init__(self, rig: Rig, scene: Scene, world: WorldProfile | None = None) -> None:
        self.rig = rig
        self.scene = scene
        if world is not None and not world.resolved:
            world = world.resolve(rig, scene)
        self.world = world
        self._static = _Surfaces.of(scene.rectangles, Seen.STATIC)
        self.surface_names: tuple[str, ...] = self._static.names  # the static surfaces; raycast indices beyond are dynamic ones
        self.movers = tuple(world.movers.movers or ()) if world is not None and world.movers is not None else ()
        self.head_fixed: tuple[Rectangle, ...] = tuple(world.head_fixed.parts or ()) if world is not None and world.head_fixed is not None else ()

    def with_scene(self, scene: Scene) -> GroundTruth:
        """The ground truth of the same rig and world in ``scene`` (e.g. the scene after a change)."""
        return GroundTruth(self.rig, scene, self.world)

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

    def dynamic_rectangles(self, state: StateLike | None, time: float | None) -> tuple[Rectangle, ...]:
        """The world's head-fixed parts at ``state`` and its movers at ``time`` (seconds), in the world frame."""
        found: list[Rectangle] = []
        if state is not None and self.head_fixed:
            tilt = self.scene.head_pose @ self.rig.tilt_pose(*_pan_tilt(state))
            found.extend(part.moved(tilt) for part in self.head_fixed)
        if time is not None:
            for mover in self.movers:
                found.extend(mover.rectangles(float(time)))
        return tuple(found)

    def _surfaces(self, state: StateLike | None, time: float | None) -> _Surfaces:
        parts = _Surfaces.of(self.dynamic_rectangles(state, None), Seen.HEAD_FIXED)
        moving = _Surfaces.of(self.dynamic_rectangles(None, time), Seen.MOVER) if time is not None and self.movers else None
        surfaces = self._static + parts
        return surfaces + moving if moving is not None else surfaces

    def raycast(
        self, origin: npt.ArrayLike, directions: npt.ArrayLike, *, state: StateLike | None = None, time: float | None = None
    ) -> tuple[FloatArray, npt.NDArray[np.int64]]:
        """Distance along each unit ray ``(..., 3)`` to the first surface, and its index (inf and -1: no hit).

        One-sided surfaces (box faces) are hit only from the front, as the renderer draws them.
        ``state`` adds the head-fixed parts there, ``time`` the movers then; indices beyond
        :attr:`surface_names` are theirs (:meth:`surface_at` names them).
        """
        distance, index, _ = self._cast(origin, directions, self._surfaces(state, time))
        return distance, index

    def _cast(self, origin: npt.ArrayLike, directions: npt.ArrayLike, surfaces: _Surfaces) -> tuple[FloatArray, npt.NDArray[np.int64], _Surfaces]:
        start = np.asarray(origin, dtype=np.float64).reshape(3)
        rays = np.asarray(directions, dtype=np.float64)
        flat = rays.reshape(-1, 3)
        distance = np.full(len(flat), np.inf)
        index = np.full(len(flat), -1, dtype=np.int64)
        offset = surfaces.origin - start  # (P, 3)
        along_normal = np.einsum("pj,pj->p", offset, surfaces.normal)
        for begin in range(0, len(flat), _CHUNK):
            chunk = flat[begin : begin + _CHUNK]
            denominator = chunk @ surfaces.normal.T  # (n, P)
            with np.errstate(divide="ignore", invalid="ignore"):  # rays parallel to a surface: inf (and NaN) there
                t = along_normal[None, :] / denominator
                hit = start + t[:, :, None] * chunk[:, None, :] - surfaces.origin[None]  # relative to each texture origin
                s = np.einsum("npj,pj->np", hit, surfaces.u)
                r = np.einsum("npj,pj->np", hit, surfaces.v)
                ok = (t > _NEAR_M) & (s >= 0.0) & (s <= surfaces.size[:, 0]) & (r >= 0.0) & (r <= surfaces.size[:, 1])
            ok &= surfaces.two_sided[None, :] | (denominator < 0.0)
            t = np.where(ok, t, np.inf)
            best = np.argmin(t, axis=1)
            best_t = t[np.arange(len(chunk)), best]
            distance[begin : begin + len(chunk)] = best_t
            index[begin : begin + len(chunk)] = np.where(np.isfinite(best_t), best, -1)
        return distance.reshape(rays.shape[:-1]), index.reshape(rays.shape[:-1]), surfaces

    def _cast_at(
        self, origin: FloatArray, directions: FloatArray, state: StateLike | None, times: FloatArray | None, *, named: bool = False
    ) -> tuple[FloatArray, npt.NDArray[np.int8], list[str | None]]:
        """``(distance, kind, name)`` per unit ray ``(N, 3)`` from ``origin``, each ray cast with the movers at its own
        time (``times (N,)``, grouped to a millisecond; None: without movers); names only when ``named``."""
        if times is None or not self.movers:
            groups: list[tuple[float | None, npt.NDArray[np.intp]]] = [(None, np.arange(len(directions)))]
        else:
            keys = np.rint(times / _TIME_QUANTUM_S)
            groups = [(float(q) * _TIME_QUANTUM_S, np.flatnonzero(keys == q)) for q in np.unique(keys)]
        distance = np.full(len(directions), np.inf)
        kind = np.zeros(len(directions), np.int8)
        names: list[str | None] = [None] * len(directions)
        for when, members in groups:
            found, index, surfaces = self._cast(origin, directions[members], self._surfaces(state, when))
            distance[members] = found
            kind[members] = np.where(index >= 0, surfaces.kind[np.maximum(index, 0)], int(Seen.NOTHING))
            if named:
                for k, i in zip(members.tolist(), index.tolist(), strict=True):
                    names[k] = surfaces.names[i] if i >= 0 else None
        return distance, kind, names

    def _pixel_cast(
        self, camera: int, pixels: npt.ArrayLike, state: StateLike, time: TimeLike, centred: bool, *, named: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.int8], list[str | None]]:
        """``(origin, directions, distance, kind, name)`` per pixel of ``pixels (..., 2)``, each cast at its own time."""
        origin, directions = self.rays(camera, pixels, state, centred=centred)
        shape = directions.shape[:-1]
        times = None if time is None else np.broadcast_to(np.asarray(time, dtype=np.float64), shape).reshape(-1)
        distance, kind, names = self._cast_at(origin, directions.reshape(-1, 3), state, times, named=named)
        return origin, directions, distance.reshape(shape), kind.reshape(shape), names

    def backproject(self, camera: int, pixels: npt.ArrayLike, state: StateLike, *, centred: bool = False, time: TimeLike = None) -> FloatArray:
        """World points ``(..., 3)`` seen at distorted pixels ``(..., 2)`` of camera ``camera`` (NaN: nothing there)."""
        origin, directions, distance, _, _ = self._pixel_cast(camera, pixels, state, time, centred)
        return origin + np.where(np.isfinite(distance), distance, np.nan)[..., None] * directions

    def depth(self, camera: int, pixels: npt.ArrayLike, state: StateLike, *, centred: bool = False, time: TimeLike = None) -> FloatArray:
        """Depth (camera z, metres) of what is seen at distorted pixels ``(..., 2)`` (NaN: nothing there)."""
        points = self.backproject(camera, pixels, state, centred=centred, time=time)
        return self.camera_pose(camera, state).inverse().apply(points)[..., 2]

    def surface_at(self, camera: int, pixels: npt.ArrayLike, state: StateLike, *, centred: bool = False, time: TimeLike = None) -> list[str | None]:
        """Name of the surface seen at each of the pixels ``(N, 2)`` (None: nothing; ``mover:``/``head_fixed:`` names for those)."""
        return self._pixel_cast(camera, np.asarray(pixels, dtype=np.float64).reshape(-1, 2), state, time, centred, named=True)[4]

    def classify(
        self, camera: int, pixels: npt.ArrayLike, state: StateLike, *, time: TimeLike = None, centred: bool = False, margin_px: float = 0.0
    ) -> npt.NDArray[np.int8]:
        """What camera ``camera`` sees at each pixel ``(..., 2)`` at ``state`` and ``time``: :class:`Seen` values ``(...)``.

        With ``margin_px`` > 0 the pixel and 8 points around it at that distance are cast, and the
        pixel takes the most intrusive answer among them (head-fixed over mover over static over
        nothing): a pixel near the edge of something moving (its motion blur, its defocus, a
        rolling-shutter row time) is not called static.
        """
        uv = np.asarray(pixels, dtype=np.float64)
        margin_px = non_negative_number("margin_px", margin_px, unit="px")

        offsets = np.zeros((1, 2))
        if margin_px > 0.0:
            angles = np.arange(8) * (np.pi / 4.0)
            offsets = np.concatenate([offsets, margin_px * np.stack([np.cos(angles), np.sin(angles)], axis=1)])
        finite = np.all(np.isfinite(uv), axis=-1)
        probes = np.where(finite[..., None], uv, 0.0)[..., None, :] + offsets  # (..., O, 2)
        times = None if time is None else np.broadcast_to(np.asarray(time, dtype=np.float64), uv.shape[:-1])[..., None]
        times = None if times is None else np.broadcast_to(times, probes.shape[:-1])
        kind = self._pixel_cast(camera, probes, state, times, centred)[3]
        return np.where(finite, kind.max(axis=-1), int(Seen.NOTHING)).astype(np.int8)

    def true_matches(
        self,
        camera: int,
        before: npt.ArrayLike,
        after: npt.ArrayLike,
        state_before: StateLike,
        state_after: StateLike,
        *,
        time_before: TimeLike = None,
        time_after: TimeLike = None,
        tolerance_px: float = 3.0,
        centred: bool = False,
        margin_px: float = 0.0,
    ) -> npt.NDArray[np.bool_]:
        """For motion vectors ``before -> after`` ``(N, 2)`` of one camera: both ends lie in the image and see the static
        scene, the point seen before is visible after, and ``after`` lies within ``tolerance_px`` of where it projects
        then. ``time_before``/``time_after``: when each end was exposed (a float, or one per vector, e.g. from
        :meth:`~saccade_sim.exposure.CameraExposure.row_time`); ``margin_px``: as :meth:`classify`."""
        start = np.asarray(before, dtype=np.float64).reshape(-1, 2)
        end = np.asarray(after, dtype=np.float64).reshape(-1, 2)
        if start.shape != end.shape:
            raise ValueError(f"before and after must have the same shape, got {start.shape} and {end.shape}")
        width, height = self.rig.image_size
        image = (to_image(start, self.rig.image_size), to_image(end, self.rig.image_size)) if centred else (start, end)
        inside = [np.all(np.isfinite(p), axis=1) & np.all((p >= -0.5) & (p <= [width - 0.5, height - 0.5]), axis=1) for p in image]
        start, end = (np.where(ok[:, None], p, np.nan) for ok, p in zip(inside, (start, end), strict=True))
        static_before = self.classify(camera, start, state_before, time=time_before, centred=centred, margin_px=margin_px) == Seen.STATIC
        static_after = self.classify(camera, end, state_after, time=time_after, centred=centred, margin_px=margin_px) == Seen.STATIC
        points = self.backproject(camera, start, state_before, centred=centred, time=time_before)
        expected = self.project_camera(camera, points, state_after, centred=centred)
        seen = self._visible_in(camera, points, state_after, time_after)
        with np.errstate(invalid="ignore"):
            close = np.linalg.norm(expected - end, axis=1) <= tolerance_px
        return np.asarray(static_before & static_after & seen & close, dtype=bool)

    def _visible_in(self, camera: int, points: FloatArray, state: StateLike, time: TimeLike, tolerance_m: float = 1e-3) -> npt.NDArray[np.bool_]:
        """Whether each world point ``(N, 3)`` is inside camera ``camera``'s image and unoccluded at ``state``/``time``."""
        width, height = self.rig.image_size
        pixels = self.project_camera(camera, points, state)
        with np.errstate(invalid="ignore"):
            inside = (pixels[..., 0] >= -0.5) & (pixels[..., 0] <= width - 0.5) & (pixels[..., 1] >= -0.5) & (pixels[..., 1] <= height - 0.5)
        origin = self.camera_pose(camera, state).translation
        offset = points - origin
        span = np.linalg.norm(offset, axis=-1)
        finite = np.isfinite(span)
        directions = np.where(finite[..., None], offset / np.maximum(np.where(finite, span, 1.0), 1e-12)[..., None], np.array([0.0, 0.0, 1.0]))
        times = None if time is None else np.broadcast_to(np.asarray(time, dtype=np.float64), span.shape).reshape(-1)
        distance = self._cast_at(origin, directions.reshape(-1, 3), state, times)[0].reshape(span.shape)
        with np.errstate(invalid="ignore"):
            return np.asarray(inside & finite & (distance >= span - (tolerance_m + 1e-3 * span)), dtype=bool)

    def visible(self, points_world: npt.ArrayLike, state: StateLike, *, tolerance_m: float = 1e-3, time: TimeLike = None) -> npt.NDArray[np.bool_]:
        """``(..., 2)`` booleans: is each world point inside the image and unoccluded, in (left, right)?

        A point counts as unoccluded when the first surface along its ray lies within
        ``tolerance_m`` (plus 0.1 % of the distance) of it.
        """
        points = np.asarray(points_world, dtype=np.float64)
        return np.stack([self._visible_in(camera, points, state, time, tolerance_m) for camera in (0, 1)], axis=-1)
