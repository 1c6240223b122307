"""Movers for a scene that defines none, generated from its geometry so that any scene gets them.

Seeded by the world's seed. Every mover is placed by ray casting against the static scene
(:class:`~saccade_sim.ground_truth.GroundTruth`), in directions the head can look (its pan range):

* a **person** (a 0.3 x 0.5 x 1.7 m box standing on the floor, clothes of photo patches) walks a
  straight path 2-4 m long across the line of sight, at ``distance_m`` from the head, kept 0.4 m
  clear of anything at knee, waist and head height, at ``walking_speed_m_s``;
* a **door** (a 0.9 x 2 m panel, up to the room's height) hangs on a hinge 3 cm in front of a
  vertical surface at ``distance_m`` (widened by 0.5 m), closed flat against it, swinging 80 degrees
  into the room where the sweep is clear, every 6-12 s;
* a **carried object** (a 0.35 x 0.45 x 0.3 m carton) goes back and forth at chest height
  (1.25 m above the floor) like a person, at ``carrying_speed_m_s``.

The floor and ceiling are the lowest and highest points of the scene. A mover that finds no
place in 60 tries is left out (a tiny room); :func:`generate_movers` returns those it placed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from saccade_core.units import degrees, radians

from .ground_truth import GroundTruth
from .movers import MOVER_PREFIX, Mover, PathMotion, SwingMotion
from .random_streams import stream
from .surfaces import Rectangle, surface_from_dict
from .transforms import Pose

if TYPE_CHECKING:
    from .rig import Rig
    from .scene import Scene
    from .world_specs import MoversSpec

__all__ = ["generate_movers"]

FloatArray = npt.NDArray[np.float64]
_TRIES = 60
_CLOTHES = {"type": "collage", "min_size_m": 0.04, "max_size_m": 0.3, "patches_per_m2": 30, "texels_per_m": 250}
_DOOR = {"type": "clutter", "min_size_m": 0.02, "max_size_m": 0.2, "shapes_per_m2": 40, "contrast": 0.7, "texels_per_m": 250}
_CARTON = {"type": "clutter", "min_size_m": 0.01, "max_size_m": 0.1, "shapes_per_m2": 400, "texels_per_m": 400}


class _Room:
    """The static scene as the generator sees it: clearances by ray casting, floor and ceiling heights."""

    def __init__(self, scene: Scene, rig: Rig) -> None:
        self.truth = GroundTruth(rig, scene)
        corners = np.concatenate([r.corners() for r in scene.rectangles])
        self.floor, self.ceiling = float(corners[:, 2].min()), float(corners[:, 2].max())
        self.head = np.asarray(scene.head_pose.translation, dtype=np.float64)
        forward = scene.head_pose.rotation[:, 0]
        self.base_yaw = degrees(math.atan2(forward[1], forward[0]))
        self.pan = (rig.ptu.pan_min_deg, rig.ptu.pan_max_deg)

    def clearance(self, point_xy: FloatArray, heights: list[float], direction: FloatArray) -> float:
        """Free distance from ``point_xy`` along the horizontal ``direction`` at each of ``heights`` (the least)."""
        origins = [np.array([point_xy[0], point_xy[1], z]) for z in heights]
        return min(float(self.truth.raycast(o, direction[None])[0][0]) for o in origins)

    def direction(self, rng: np.random.Generator) -> FloatArray:
        """A horizontal unit vector the head can look along (within its pan range)."""
        yaw = radians(self.base_yaw + rng.uniform(*self.pan))
        return np.array([math.cos(yaw), math.sin(yaw), 0.0])


def _textured(name: str, kind: str, size: list[float], texture: dict[str, object], rng: np.random.Generator) -> tuple[Rectangle, ...]:
    data = {"name": name, "type": kind, "size_m": size, "texture": texture}
    return tuple(surface_from_dict(data, f"generated mover {name}", int(rng.integers(0, 2**31)), 0, 250.0, pose=Pose.identity(), name_prefix=MOVER_PREFIX))


def _path(
    room: _Room, rng: np.random.Generator, spec: MoversSpec, height: float, half_width: float, heights: list[float]
) -> tuple[FloatArray, FloatArray] | None:
    """The two ends of a straight path across the line of sight, clear at ``heights`` (or None)."""
    low, high = spec.distance_m
    direction = room.direction(rng)
    reach = room.clearance(room.head[:2], heights, direction) - (half_width + 0.2)
    if reach < low:
        return None
    distance = rng.uniform(low, min(high, reach))
    centre = room.head[:2] + distance * direction[:2]
    across = np.array([-direction[1], direction[0], 0.0])
    wanted = 0.5 * rng.uniform(2.0, 4.0)
    ahead = min(wanted, room.clearance(centre, heights, across) - half_width - 0.2)
    behind = min(wanted, room.clearance(centre, heights, -across) - half_width - 0.2)
    if ahead + behind < 1.0:
        return None
    return np.array([*(centre - behind * across[:2]), height]), np.array([*(centre + ahead * across[:2]), height])


def _walking(room: _Room, rng: np.random.Generator, spec: MoversSpec, name: str, kind: str) -> Mover | None:
    if kind == "person":
        size = [0.3, 0.5, min(1.7, 0.9 * (room.ceiling - room.floor))]
        height = room.floor + 0.5 * size[2] + 0.01
        levels = [room.floor + 0.15, room.floor + 0.5 * size[2], room.floor + 0.95 * size[2]]
        speeds, texture = spec.walking_speed_m_s, _CLOTHES
    else:
        size = [0.35, 0.45, 0.3]
        height = min(room.floor + 1.25, room.ceiling - 0.3)
        levels = [height - 0.15, height, height + 0.15]
        speeds, texture = spec.carrying_speed_m_s, _CARTON
    for _ in range(_TRIES):
        ends = _path(room, rng, spec, height, 0.5 * max(size[0], size[1]), levels)
        if ends is None:
            continue
        waypoints = ((float(ends[0][0]), float(ends[0][1]), float(ends[0][2])), (float(ends[1][0]), float(ends[1][1]), float(ends[1][2])))
        motion = PathMotion(waypoints, float(rng.uniform(*speeds)), pause_s=float(rng.uniform(0.3, 1.5)))
        motion = PathMotion(motion.waypoints_m, motion.speed_m_s, motion.pause_s, phase_s=float(rng.uniform(0.0, motion.period_s)))
        return Mover(name, kind, _textured(name, "box", size, texture, rng), motion)
    return None


def _door(room: _Room, rng: np.random.Generator, spec: MoversSpec, name: str) -> Mover | None:
    height = min(2.0, room.ceiling - room.floor - 0.1)
    low, high = spec.distance_m
    for _ in range(_TRIES):
        direction = room.direction(rng)
        origin = np.array([room.head[0], room.head[1], room.floor + 0.5 * height])
        distance, index = room.truth.raycast(origin, direction[None])
        if not (np.isfinite(distance[0]) and low <= distance[0] <= high + 0.5):
            continue
        normal = room.truth.scene.rectangles[int(index[0])].normal
        if abs(normal[2]) > 0.2:
            continue
        normal = -normal if float(normal @ direction) > 0.0 else normal  # toward the head
        hinge = origin + distance[0] * direction + 0.03 * normal
        closed = degrees(math.atan2(-normal[1], -normal[0]))  # the panel faces the room, flat against the wall
        period = float(rng.uniform(6.0, 12.0))
        motion = SwingMotion(
            (float(hinge[0]), float(hinge[1]), float(hinge[2])), closed, closed - 80.0, period_s=period, phase_s=float(rng.uniform(0.0, period))
        )
        panel = tuple(face.moved(Pose.from_translation([0.0, -0.45, 0.0])) for face in _textured(name, "rectangle", [0.9, height], _DOOR, rng))
        door = Mover(name, "door", panel, motion)
        if _sweep_is_clear(room, motion, height):
            return door
    return None


def _sweep_is_clear(room: _Room, motion: SwingMotion, height: float) -> bool:
    """Whether a door's free edge stays clear of the scene while it swings, and the wall lies right behind it closed."""
    hinge = np.asarray(motion.hinge_m)
    levels = [hinge[2] - 0.45 * height, hinge[2], hinge[2] + 0.45 * height]
    for yaw in radians(np.linspace(motion.closed_yaw_deg, motion.open_yaw_deg, 6)):
        along = np.array([math.sin(yaw), -math.cos(yaw), 0.0])  # from the hinge to the free edge
        if room.clearance(hinge[:2] + 0.02 * along[:2], levels, along) < 0.95:
            return False
    closed = radians(motion.closed_yaw_deg)
    along = np.array([math.sin(closed), -math.cos(closed), 0.0])
    into_wall = np.array([math.cos(closed), math.sin(closed), 0.0])
    return all(room.clearance(hinge[:2] + s * along[:2] - 0.05 * into_wall[:2], levels, into_wall) < 0.3 for s in (0.2, 0.5, 0.85))


def generate_movers(scene: Scene, rig: Rig, spec: MoversSpec, seed: int) -> tuple[Mover, ...]:
    """People, doors and carried objects (``spec``'s counts) for ``scene``, seeded by ``seed`` (see the module docstring)."""
    room = _Room(scene, rig)
    movers: list[Mover] = []
    for kind, count in (("person", spec.people), ("door", spec.doors), ("object", spec.objects)):
        for index in range(count):
            rng = stream(seed, "movers", len(movers), index, ("person", "door", "object").index(kind))
            name = f"{kind}{index}"
            mover = _door(room, rng, spec, name) if kind == "door" else _walking(room, rng, spec, name, kind)
            if mover is not None:
                movers.append(mover)
    return tuple(movers)
