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

``include: [name_or_path, ...]`` adds the surfaces of other scene files (their head placement and
movers are ignored). ``movers: [...]`` lists things that move through the room on their own
(:mod:`saccade_sim.movers`); they appear only in a world with the ``movers`` phenomenon
(:mod:`saccade_sim.world`). A texture's ``seed`` defaults to one derived from the scene ``seed``
and the surface's index, so every surface looks different but the scene is the same on every load.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .config_io import (
    ConfigError,
    get_float,
    get_int,
    get_mapping,
    get_str,
    load_yaml_mapping,
    reject_unknown,
    resolve_config,
)
from .movers import Mover, movers_from_list
from .surfaces import BOX_FACES, Rectangle, pose_from_dict, surface_from_dict
from .transforms import Pose

__all__ = ["BOX_FACES", "Rectangle", "Scene", "load_scene"]


@dataclass(frozen=True)
class Scene:
    """Everything the cameras can see, and the pose of the pan-tilt base in the world."""

    name: str
    head_pose: Pose  # world pose of the PTU base frame
    rectangles: tuple[Rectangle, ...]
    source: str = ""  # file it came from, for messages
    movers: tuple[Mover, ...] = ()  # things that move on their own (shown only in a world with movers)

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


def _scene_from_dict(data: dict[str, Any], base_dir: Path, source: str, chain: tuple[Path, ...]) -> Scene:
    reject_unknown(data, ("name", "seed", "texels_per_m", "head", "include", "surfaces", "movers"))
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
        rectangles.extend(surface_from_dict(surface, prefix, seed, index, density))
    names = [rectangle.name for rectangle in rectangles]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ConfigError(f"duplicate surface names {duplicates}")
    if not rectangles:
        raise ConfigError("the scene has no surfaces")
    movers = movers_from_list(data.get("movers", []), seed, density)
    mover_names = [mover.name for mover in movers]
    clashes = sorted({n for n in mover_names if mover_names.count(n) > 1})
    if clashes:
        raise ConfigError(f"key 'movers': duplicate mover names {clashes}")
    return Scene(name=name, head_pose=pose_from_dict(head, "head"), rectangles=tuple(rectangles), source=source, movers=movers)
