"""Scene model: textured rectangles and boxes in a world frame, and where the head stands.

World frame (REP 103, metres): x forward, y left, z up. Orientations are ``rotation_deg:
{yaw, pitch, roll}`` = ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` applied to a canonical pose:

* a **rectangle** of ``size_m: [width, height]`` centred at ``position_m``, canonically upright
  and facing -x (a wall in front of a viewer at the origin looking along +x). Its texture's
  columns run to the viewer's right (-y) and its rows downwards (-z). ``yaw: 90`` makes a wall on
  the left (+y) facing the origin, ``pitch: 90`` a floor (facing up), ``pitch: -90`` a ceiling;
* a **box** of ``size_m: [x, y, z]`` centred at ``position_m`` = six one-sided rectangles with
  outward normals, named ``front`` (-x), ``back`` (+x), ``left`` (+y), ``right`` (-y), ``top`` (+z)
  and ``bottom`` (-z); ``texture`` is used for every face unless ``faces: {front: {...}}`` overrides it.

``include: [name_or_path, ...]`` adds the surfaces of other scene files (their head placement is
ignored). A texture's ``seed`` defaults to one derived from the scene ``seed`` and the surface's
index, so every surface looks different but the scene is the same on every load.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .config_io import (
    ConfigError,
    get_bool,
    get_float,
    get_int,
    get_mapping,
    get_str,
    get_vector,
    load_yaml_mapping,
    reject_unknown,
    resolve_config,
)
from .textures import TextureSpec, texture_size, texture_spec_from_dict
from .transforms import Pose, rot_y, rot_z, rotation_from_ypr

__all__ = ["BOX_FACES", "Rectangle", "Scene", "load_scene"]

FloatArray = npt.NDArray[np.float64]

# Canonical rectangle axes: texture columns (u), texture rows (v), front normal.
_U_AXIS = np.array([0.0, -1.0, 0.0])
_V_AXIS = np.array([0.0, 0.0, -1.0])

# face name -> (rotation in the box frame, centre offset as fractions of the size, (width, height) size indices)
BOX_FACES: dict[str, tuple[FloatArray, tuple[float, float, float], tuple[int, int]]] = {
    "front": (np.eye(3), (-0.5, 0.0, 0.0), (1, 2)),
    "back": (rot_z(180.0), (0.5, 0.0, 0.0), (1, 2)),
    "left": (rot_z(-90.0), (0.0, 0.5, 0.0), (0, 2)),
    "right": (rot_z(90.0), (0.0, -0.5, 0.0), (0, 2)),
    "top": (rot_y(90.0), (0.0, 0.0, 0.5), (1, 0)),
    "bottom": (rot_y(-90.0), (0.0, 0.0, -0.5), (1, 0)),
}


@dataclass(frozen=True)
class Rectangle:
    """A textured planar rectangle (metres, world frame)."""

    name: str
    pose: Pose  # world pose of the rectangle frame; origin at the centre
    width_m: float
    height_m: float
    texture: TextureSpec
    two_sided: bool = True  # False: seen only from the front (box faces)

    @property
    def u_axis(self) -> FloatArray:
        """Unit world direction of increasing texture column."""
        return np.asarray(self.pose.rotation @ _U_AXIS, dtype=np.float64)

    @property
    def v_axis(self) -> FloatArray:
        """Unit world direction of increasing texture row."""
        return np.asarray(self.pose.rotation @ _V_AXIS, dtype=np.float64)

    @property
    def normal(self) -> FloatArray:
        """Unit world normal on the front side."""
        return np.cross(self.v_axis, self.u_axis)

    @property
    def origin(self) -> FloatArray:
        """World position of the texture's top-left corner (metres)."""
        return self.pose.translation - 0.5 * self.width_m * self.u_axis - 0.5 * self.height_m * self.v_axis

    def corners(self) -> FloatArray:
        """The four world corners ``(4, 3)``: top-left, top-right, bottom-right, bottom-left."""
        o, u, v = self.origin, self.width_m * self.u_axis, self.height_m * self.v_axis
        return np.stack([o, o + u, o + u + v, o + v])


@dataclass(frozen=True)
class Scene:
    """Everything the cameras can see, and the pose of the pan-tilt base in the world."""

    name: str
    head_pose: Pose  # world pose of the PTU base frame
    rectangles: tuple[Rectangle, ...]
    source: str = ""  # file it came from, for messages

    def rectangle(self, name: str) -> Rectangle:
        """The rectangle called ``name`` (box faces are ``"<box>.<face>"``)."""
        for rectangle in self.rectangles:
            if rectangle.name == name:
                return rectangle
        raise KeyError(f"scene {self.name!r} has no surface {name!r}")

    @staticmethod
    def from_yaml(path: str | Path) -> Scene:
        """Load and validate a scene file (see ``config/scenes/lab.yaml``)."""
        return _load_scene_file(Path(path).resolve(), ())

    @staticmethod
    def from_dict(data: dict[str, Any], base_dir: str | Path = ".", source: str = "<dict>") -> Scene:
        """Build and validate a scene from the mapping of a scene file (includes resolve from ``base_dir``)."""
        return _scene_from_dict(data, Path(base_dir), source, ())


@functools.lru_cache(maxsize=16)
def _cached_scene(path: Path, mtime_ns: int) -> Scene:
    return Scene.from_yaml(path)


def load_scene(name_or_path: str | Path = "lab") -> Scene:
    """A scene by file path or by name in ``config/scenes`` (e.g. ``"lab"``, ``"lab_near"``); cached per file version."""
    path = resolve_config(name_or_path, "scenes").resolve()
    return _cached_scene(path, path.stat().st_mtime_ns)


def _load_scene_file(path: Path, chain: tuple[Path, ...]) -> Scene:
    if path in chain:
        raise ConfigError(f"scene {str(path)!r}: include cycle through {[str(p) for p in chain]}")
    try:
        return _scene_from_dict(load_yaml_mapping(path), path.parent, str(path), chain + (path,))
    except ConfigError as error:
        if str(error).startswith("scene "):
            raise
        raise ConfigError(f"scene {str(path)!r}: {error}") from error


def _pose_from(data: dict[str, Any], prefix: str) -> Pose:
    position = get_vector(data, "position_m", 3, prefix)
    rotation = get_mapping(data, "rotation_deg", prefix, default={})
    where = f"{prefix}.rotation_deg" if prefix else "rotation_deg"
    reject_unknown(rotation, ("yaw", "pitch", "roll"), where)
    angles = [get_float(rotation, key, where, 0.0, minimum=-360.0, maximum=360.0) for key in ("yaw", "pitch", "roll")]
    return Pose(rotation_from_ypr(*angles), np.array(position))


def _derived_seed(scene_seed: int, *indices: int) -> int:
    return int(np.random.SeedSequence([scene_seed, *indices]).generate_state(1)[0])


def _scene_from_dict(data: dict[str, Any], base_dir: Path, source: str, chain: tuple[Path, ...]) -> Scene:
    reject_unknown(data, ("name", "seed", "texels_per_m", "head", "include", "surfaces"))
    name = get_str(data, "name")
    seed = get_int(data, "seed", default=0, minimum=0)
    density = get_float(data, "texels_per_m", default=250.0, minimum=1.0, maximum=1e5)
    head = get_mapping(data, "head", default={"position_m": [0.0, 0.0, 0.0]})
    reject_unknown(head, ("position_m", "rotation_deg"), "head")
    rectangles: list[Rectangle] = []
    includes = data.get("include", [])
    if not isinstance(includes, list) or not all(isinstance(item, str) for item in includes):
        raise ConfigError(f"key 'include': expected a list of scene names or paths, got {includes!r}")
    for item in includes:
        candidate = base_dir / item
        try:
            path = candidate if candidate.is_file() else resolve_config(item, "scenes")
        except ConfigError as error:
            raise ConfigError(f"key 'include': {error}") from error
        rectangles.extend(_load_scene_file(path.resolve(), chain).rectangles)
    surfaces = data.get("surfaces", [])
    if not isinstance(surfaces, list):
        raise ConfigError(f"key 'surfaces': expected a list, got {surfaces!r}")
    for index, surface in enumerate(surfaces):
        prefix = f"surfaces[{index}]"
        if not isinstance(surface, dict):
            raise ConfigError(f"key {prefix!r}: expected a mapping, got {surface!r}")
        rectangles.extend(_surface_from_dict(surface, prefix, seed, index, density))
    names = [rectangle.name for rectangle in rectangles]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ConfigError(f"duplicate surface names {duplicates}")
    if not rectangles:
        raise ConfigError("the scene has no surfaces")
    return Scene(name=name, head_pose=_pose_from(head, "head"), rectangles=tuple(rectangles), source=source)


def _check_texture_size(texture: TextureSpec, size_m: tuple[float, float], where: str) -> None:
    if texture.kind == "photo":
        return  # photos are stretched over the surface at their own size
    try:
        texture_size(texture, size_m)
    except ValueError as error:
        raise ConfigError(f"key {where!r}: {error}") from error


def _surface_from_dict(data: dict[str, Any], prefix: str, seed: int, index: int, density: float) -> list[Rectangle]:
    kind = get_str(data, "type", prefix, choices=("rectangle", "box"))
    common = ("name", "type", "position_m", "rotation_deg", "size_m", "texture")
    name = get_str(data, "name", prefix, default=f"surface{index}")
    prefix = f"{prefix} ({name})"
    pose = _pose_from(data, prefix)
    texture_data = get_mapping(data, "texture", prefix)
    if kind == "rectangle":
        reject_unknown(data, common + ("two_sided",), prefix)
        width, height = get_vector(data, "size_m", 2, prefix, positive=True)
        texture = texture_spec_from_dict(texture_data, f"{prefix}.texture", _derived_seed(seed, index), density)
        _check_texture_size(texture, (width, height), f"{prefix}.texture")
        return [Rectangle(name, pose, width, height, texture, get_bool(data, "two_sided", prefix, True))]
    reject_unknown(data, common + ("faces",), prefix)
    size = get_vector(data, "size_m", 3, prefix, positive=True)
    faces = get_mapping(data, "faces", prefix, default={})
    reject_unknown(faces, tuple(BOX_FACES), f"{prefix}.faces")
    rectangles = []
    for face_index, (face, (rotation, offset, (wi, hi))) in enumerate(BOX_FACES.items()):
        if face in faces:
            texture = texture_spec_from_dict(get_mapping(faces, face, f"{prefix}.faces"), f"{prefix}.faces.{face}", _derived_seed(seed, index, face_index), density)
        else:  # the shared texture: a different seed on every face, even when the seed is given
            texture = texture_spec_from_dict(texture_data, f"{prefix}.texture", _derived_seed(seed, index, face_index), density)
            if "seed" in texture_data:
                texture = replace(texture, seed=_derived_seed(texture.seed, face_index))
        _check_texture_size(texture, (size[wi], size[hi]), f"{prefix}.faces.{face}" if face in faces else f"{prefix}.texture")
        centre = np.array([offset[0] * size[0], offset[1] * size[1], offset[2] * size[2]])
        face_pose = pose @ Pose(rotation, centre)
        rectangles.append(Rectangle(f"{name}.{face}", face_pose, size[wi], size[hi], texture, two_sided=False))
    return rectangles
