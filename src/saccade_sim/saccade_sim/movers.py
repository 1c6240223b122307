"""Things that move through the scene on their own: people walking, doors swinging, objects carried.

A :class:`Mover` is a textured box or rectangle (:mod:`saccade_sim.surfaces`, in its own frame)
carried by a motion that is a pure function of time (seconds on the head's clock):

* :class:`PathMotion`: the mover's centre goes back and forth along a polyline of waypoints
  (world frame, metres) at a constant speed, pausing at both ends; its yaw follows the direction
  of travel (the box's +x axis points where it walks);
* :class:`SwingMotion`: the mover turns about a vertical hinge axis through ``hinge_m``,
  between a closed and an open yaw (degrees), dwelling at both: closed 30 % of the period,
  opening 20 % (a smooth ramp), open 30 %, closing 20 %. The surface's edge lies on the hinge: a
  hinged rectangle or box extends from the hinge along its frame's -y axis.

In a scene file (``movers:``), each entry is a surface mapping (``type: box`` or ``rectangle``,
``size_m``, ``texture``, ``faces``; optionally ``rotation_deg``, a fixed orientation in the mover's
frame; no ``position_m``) with a ``kind`` (``person``, ``door``, ``object``: for reports) and
exactly one of ``path: {waypoints_m: [[x, y, z], ...], speed_m_s, pause_s, phase_s}`` or
``hinge: {position_m: [x, y, z], yaw_deg: [closed, open], period_s, phase_s}``. Surfaces of a
mover are named ``mover:<name>`` (a box's faces ``mover:<name>.<face>``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from saccade_core.units import degrees
from saccade_core.validation import finite_array, finite_number, non_negative_number, number_in_range

from .config_io import ConfigError, get_float, get_mapping, get_str, get_vector, reject_unknown
from .surfaces import Rectangle, pose_from_dict, surface_from_dict
from .transforms import Pose, rot_z

__all__ = ["MOVER_KINDS", "MOVER_PREFIX", "Mover", "PathMotion", "SwingMotion", "movers_from_list"]

FloatArray = npt.NDArray[np.float64]

MOVER_KINDS = ("person", "door", "object")
MOVER_PREFIX = "mover:"
_SEED_OFFSET = 100_000  # mover texture seeds: derived from the scene seed and 100 000 + the mover's index


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True)
class PathMotion:
    """Back and forth along ``waypoints_m`` (world, metres) at ``speed_m_s``, pausing ``pause_s`` at each end."""

    waypoints_m: tuple[tuple[float, float, float], ...]
    speed_m_s: float
    pause_s: float = 0.5
    phase_s: float = 0.0  # the time already walked at t = 0

    def __post_init__(self) -> None:
        points = finite_array("waypoints_m", self.waypoints_m, 3, what="[x, y, z] in m")
        if len(points) < 2:
            raise ValueError(f"waypoints_m must be at least two [x, y, z] points, got {self.waypoints_m!r}")

        if np.any(np.linalg.norm(np.diff(points, axis=0), axis=1) < 1e-3):
            raise ValueError(f"waypoints_m must not repeat a point, got {self.waypoints_m!r}")
        number_in_range("speed_m_s", self.speed_m_s, 0.0, 20.0, low_open=True)
        non_negative_number("pause_s", self.pause_s, unit="s")
        finite_number("phase_s", self.phase_s)

    @property
    def length_m(self) -> float:
        """Length of the polyline, metres."""
        return float(np.linalg.norm(np.diff(np.asarray(self.waypoints_m), axis=0), axis=1).sum())

    @property
    def period_s(self) -> float:
        """One round trip with both pauses, seconds."""
        return 2.0 * (self.length_m / self.speed_m_s + self.pause_s)

    def pose(self, time_s: float) -> Pose:
        """The mover frame at ``time_s``: the centre on the path, yaw along the direction of travel."""
        points = np.asarray(self.waypoints_m, dtype=np.float64)
        lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
        leg = self.length_m / self.speed_m_s
        t = (time_s + self.phase_s) % self.period_s
        if t < leg:
            walked, forward = t * self.speed_m_s, True
        elif t < leg + self.pause_s:
            walked, forward = self.length_m, True
        elif t < 2.0 * leg + self.pause_s:
            walked, forward = self.length_m - (t - leg - self.pause_s) * self.speed_m_s, False
        else:
            walked, forward = 0.0, False
        ends = np.cumsum(lengths)
        segment = min(int(np.searchsorted(ends, walked, side="left")), len(lengths) - 1)
        along = walked - (ends[segment] - lengths[segment])
        direction = (points[segment + 1] - points[segment]) / lengths[segment]
        position = points[segment] + along * direction
        heading = direction if forward else -direction
        yaw = degrees(math.atan2(heading[1], heading[0])) if math.hypot(heading[0], heading[1]) > 1e-9 else 0.0
        return Pose(rot_z(yaw), position)


@dataclass(frozen=True)
class SwingMotion:
    """Turning about the vertical axis through ``hinge_m`` between ``closed_yaw_deg`` and ``open_yaw_deg``."""

    hinge_m: tuple[float, float, float]
    closed_yaw_deg: float
    open_yaw_deg: float
    period_s: float = 8.0
    phase_s: float = 0.0

    def __post_init__(self) -> None:
        values = (*self.hinge_m, self.closed_yaw_deg, self.open_yaw_deg, self.phase_s)
        if len(self.hinge_m) != 3 or not all(math.isfinite(v) for v in values):
            raise ValueError(f"hinge_m must be a finite [x, y, z] and the yaws finite, got {self!r}")
        if not (math.isfinite(self.period_s) and 0.5 <= self.period_s <= 3600.0):
            raise ValueError(f"period_s must be in [0.5, 3600] s, got {self.period_s!r}")

    def opening(self, time_s: float) -> float:
        """How far open at ``time_s``: 0 closed, 1 open."""
        u = ((time_s + self.phase_s) % self.period_s) / self.period_s
        if u < 0.3:
            return 0.0
        if u < 0.5:
            return _smoothstep((u - 0.3) / 0.2)
        if u < 0.8:
            return 1.0
        return 1.0 - _smoothstep((u - 0.8) / 0.2)

    def pose(self, time_s: float) -> Pose:
        """The mover frame at ``time_s``: origin on the hinge, turned to the current yaw."""
        yaw = self.closed_yaw_deg + (self.open_yaw_deg - self.closed_yaw_deg) * self.opening(time_s)
        return Pose(rot_z(yaw), np.array(self.hinge_m, dtype=np.float64))


@dataclass(frozen=True)
class Mover:
    """A textured thing that moves on its own (see the module docstring)."""

    name: str
    kind: str  # one of MOVER_KINDS
    surfaces: tuple[Rectangle, ...]  # in the mover's frame
    motion: PathMotion | SwingMotion

    def pose(self, time_s: float) -> Pose:
        """World pose of the mover's frame at ``time_s`` (seconds on the head's clock)."""
        return self.motion.pose(time_s)

    def rectangles(self, time_s: float) -> tuple[Rectangle, ...]:
        """The mover's surfaces in the world at ``time_s``."""
        pose = self.pose(time_s)
        return tuple(surface.moved(pose) for surface in self.surfaces)

    def corners(self, time_s: float) -> FloatArray:
        """World corners ``(4 * surfaces, 3)`` of its surfaces at ``time_s``."""
        return np.concatenate([rectangle.corners() for rectangle in self.rectangles(time_s)])


def _path_from_dict(data: dict[str, Any], prefix: str) -> PathMotion:
    reject_unknown(data, ("waypoints_m", "speed_m_s", "pause_s", "phase_s"), prefix)
    points = data.get("waypoints_m")
    if not isinstance(points, list) or len(points) < 2:
        raise ConfigError(f"key '{prefix}.waypoints_m': expected a list of at least two [x, y, z] points, got {points!r}")
    waypoints = tuple(get_vector({"p": p}, "p", 3, f"{prefix}.waypoints_m[{i}]") for i, p in enumerate(points))
    try:
        return PathMotion(
            waypoints,  # type: ignore[arg-type]
            speed_m_s=get_float(data, "speed_m_s", prefix, 1.2, minimum=0.0, maximum=20.0, strict_minimum=True),
            pause_s=get_float(data, "pause_s", prefix, 0.5, minimum=0.0),
            phase_s=get_float(data, "phase_s", prefix, 0.0),
        )
    except ValueError as error:
        raise ConfigError(f"key {prefix!r}: {error}") from error


def _hinge_from_dict(data: dict[str, Any], prefix: str) -> SwingMotion:
    reject_unknown(data, ("position_m", "yaw_deg", "period_s", "phase_s"), prefix)
    closed, opened = get_vector(data, "yaw_deg", 2, prefix)
    return SwingMotion(
        get_vector(data, "position_m", 3, prefix),  # type: ignore[arg-type]
        closed,
        opened,
        period_s=get_float(data, "period_s", prefix, 8.0, minimum=0.5, maximum=3600.0),
        phase_s=get_float(data, "phase_s", prefix, 0.0),
    )


def _mover_from_dict(data: dict[str, Any], index: int, seed: int, density: float) -> Mover:
    prefix = f"movers[{index}]"
    if not isinstance(data, dict):
        raise ConfigError(f"key {prefix!r}: expected a mapping, got {data!r}")
    name = get_str(data, "name", prefix, default=f"mover{index}")
    where = f"{prefix} ({name})"
    kind = get_str(data, "kind", where, "object", choices=MOVER_KINDS)
    if ("path" in data) == ("hinge" in data):
        raise ConfigError(f"key {where!r}: needs exactly one of 'path' and 'hinge', got {sorted(k for k in data if k in ('path', 'hinge'))}")
    if "position_m" in data:
        raise ConfigError(f"key '{where}.position_m': a mover's position comes from its path or hinge; remove it")
    hinged = "hinge" in data
    motion: PathMotion | SwingMotion = (
        _hinge_from_dict(get_mapping(data, "hinge", where), f"{where}.hinge") if hinged else _path_from_dict(get_mapping(data, "path", where), f"{where}.path")
    )
    fixed = pose_from_dict(data, where, position_default=[0.0, 0.0, 0.0])
    if hinged:  # the surface's edge on the hinge: it extends along -y from the origin
        box = get_str(data, "type", where, choices=("rectangle", "box")) == "box"
        width = get_vector(data, "size_m", 3 if box else 2, where, positive=True)[1 if box else 0]
        fixed = Pose.from_translation([0.0, -0.5 * width, 0.0]) @ fixed
    surface = {key: value for key, value in data.items() if key not in ("kind", "path", "hinge", "name", "rotation_deg")}
    surfaces = surface_from_dict({**surface, "name": name}, prefix, seed, _SEED_OFFSET + index, density, pose=fixed, name_prefix=MOVER_PREFIX)
    return Mover(name, kind, tuple(surfaces), motion)


def movers_from_list(data: Any, seed: int, density: float) -> tuple[Mover, ...]:
    """The movers of a scene file's ``movers:`` list (``seed``/``density``: the scene's, for the textures)."""
    if not isinstance(data, list):
        raise ConfigError(f"key 'movers': expected a list, got {data!r}")
    return tuple(_mover_from_dict(item, index, seed, density) for index, item in enumerate(data))
