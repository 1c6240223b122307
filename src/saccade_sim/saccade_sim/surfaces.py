"""Textured planar surfaces: the rectangle, the box as six rectangles, and their parsing from YAML.

Shared by the static scene (:mod:`saccade_sim.scene`), the things that move through it
(:mod:`saccade_sim.movers`) and the parts fixed to the head (:mod:`saccade_sim.head_fixed`).
Frames are REP 103 (x forward, y left, z up, metres); orientations are ``rotation_deg: {yaw,
pitch, roll}`` = ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` applied to a canonical pose:

* a **rectangle** of ``size_m: [width, height]`` centred at ``position_m``, canonically upright
  and facing -x (a wall in front of a viewer at the origin looking along +x). Its texture's
  columns run to the viewer's right (-y) and its rows downwards (-z);
* a **box** of ``size_m: [x, y, z]`` centred at ``position_m`` = six one-sided rectangles with
  outward normals, named ``front`` (-x), ``back`` (+x), ``left`` (+y), ``right`` (-y), ``top`` (+z)
  and ``bottom`` (-z); ``texture`` is used for every face unless ``faces: {front: {...}}`` overrides it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from .config_io import ConfigError, get_bool, get_float, get_mapping, get_str, get_vector, reject_unknown
from .textures import TextureSpec, texture_size, texture_spec_from_dict
from .transforms import Pose, rot_y, rot_z, rotation_from_ypr

__all__ = ["BOX_FACES", "SURFACE_KEYS", "Rectangle", "derived_seed", "pose_from_dict", "surface_from_dict"]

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
# the keys a surface mapping may have (a rectangle also ``two_sided``, a box ``faces``)
SURFACE_KEYS = ("name", "type", "position_m", "rotation_deg", "size_m", "texture")


@dataclass(frozen=True)
class Rectangle:
    """A textured planar rectangle (metres, in its parent's frame: the world for a scene)."""

    name: str
    pose: Pose  # pose of the rectangle frame in the parent frame; origin at the centre
    width_m: float
    height_m: float
    texture: TextureSpec
    two_sided: bool = True  # False: seen only from the front (box faces)

    @property
    def u_axis(self) -> FloatArray:
        """Unit direction of increasing texture column."""
        return np.asarray(self.pose.rotation @ _U_AXIS, dtype=np.float64)

    @property
    def v_axis(self) -> FloatArray:
        """Unit direction of increasing texture row."""
        return np.asarray(self.pose.rotation @ _V_AXIS, dtype=np.float64)

    @property
    def normal(self) -> FloatArray:
        """Unit normal on the front side."""
        return np.cross(self.v_axis, self.u_axis)

    @property
    def origin(self) -> FloatArray:
        """Position of the texture's top-left corner (metres)."""
        return self.pose.translation - 0.5 * self.width_m * self.u_axis - 0.5 * self.height_m * self.v_axis

    def corners(self) -> FloatArray:
        """The four corners ``(4, 3)``: top-left, top-right, bottom-right, bottom-left."""
        o, u, v = self.origin, self.width_m * self.u_axis, self.height_m * self.v_axis
        return np.stack([o, o + u, o + u + v, o + v])

    def moved(self, pose: Pose, name: str | None = None) -> Rectangle:
        """The same rectangle carried by the rigid motion ``pose`` (new parent frame), optionally renamed."""
        return replace(self, pose=pose @ self.pose, name=self.name if name is None else name)


def pose_from_dict(data: dict[str, Any], prefix: str, *, position_default: Any = None) -> Pose:
    """The pose of ``position_m`` and ``rotation_deg`` in ``data`` (``position_default``: position when absent)."""
    if position_default is None:
        position = get_vector(data, "position_m", 3, prefix)
    else:
        position = get_vector(data, "position_m", 3, prefix, default=position_default)
    rotation = get_mapping(data, "rotation_deg", prefix, default={})
    where = f"{prefix}.rotation_deg" if prefix else "rotation_deg"
    reject_unknown(rotation, ("yaw", "pitch", "roll"), where)
    angles = [get_float(rotation, key, where, 0.0, minimum=-360.0, maximum=360.0) for key in ("yaw", "pitch", "roll")]
    return Pose(rotation_from_ypr(*angles), np.array(position))


def derived_seed(base_seed: int, *indices: int) -> int:
    """A texture seed derived from ``base_seed`` and the indices of a surface (every surface looks different)."""
    return int(np.random.SeedSequence([base_seed, *indices]).generate_state(1)[0])


def _check_texture_size(texture: TextureSpec, size_m: tuple[float, float], where: str) -> None:
    if texture.kind == "photo":
        return  # photos are stretched over the surface at their own size
    try:
        texture_size(texture, size_m)
    except ValueError as error:
        raise ConfigError(f"key {where!r}: {error}") from error


def surface_from_dict(
    data: dict[str, Any],
    prefix: str,
    seed: int,
    index: int,
    density: float,
    *,
    extra_keys: tuple[str, ...] = (),
    pose: Pose | None = None,
    name_prefix: str = "",
) -> list[Rectangle]:
    """The rectangles of one ``rectangle`` or ``box`` mapping (``prefix`` names it in errors).

    ``seed`` and ``index`` derive the texture seeds, ``density`` is the default texels per metre;
    ``extra_keys`` are allowed beside the surface keys (a mover's motion), ``pose`` replaces
    ``position_m``/``rotation_deg`` (which then may be absent), ``name_prefix`` goes before every name.
    """
    kind = get_str(data, "type", prefix, choices=("rectangle", "box"))
    name = get_str(data, "name", prefix, default=f"surface{index}")
    prefix = f"{prefix} ({name})"
    if pose is None:
        pose = pose_from_dict(data, prefix)
    texture_data = get_mapping(data, "texture", prefix)
    if kind == "rectangle":
        reject_unknown(data, SURFACE_KEYS + ("two_sided",) + extra_keys, prefix)
        width, height = get_vector(data, "size_m", 2, prefix, positive=True)
        texture = texture_spec_from_dict(texture_data, f"{prefix}.texture", derived_seed(seed, index), density)
        _check_texture_size(texture, (width, height), f"{prefix}.texture")
        return [Rectangle(name_prefix + name, pose, width, height, texture, get_bool(data, "two_sided", prefix, True))]
    reject_unknown(data, SURFACE_KEYS + ("faces",) + extra_keys, prefix)
    size = get_vector(data, "size_m", 3, prefix, positive=True)
    faces = get_mapping(data, "faces", prefix, default={})
    reject_unknown(faces, tuple(BOX_FACES), f"{prefix}.faces")
    rectangles = []
    for face_index, (face, (rotation, offset, (wi, hi))) in enumerate(BOX_FACES.items()):
        if face in faces:
            texture = texture_spec_from_dict(
                get_mapping(faces, face, f"{prefix}.faces"), f"{prefix}.faces.{face}", derived_seed(seed, index, face_index), density
            )
        else:  # the shared texture: a different seed on every face, even when the seed is given
            texture = texture_spec_from_dict(texture_data, f"{prefix}.texture", derived_seed(seed, index, face_index), density)
            if "seed" in texture_data:
                texture = replace(texture, seed=derived_seed(texture.seed, face_index))
        _check_texture_size(texture, (size[wi], size[hi]), f"{prefix}.faces.{face}" if face in faces else f"{prefix}.texture")
        centre = np.array([offset[0] * size[0], offset[1] * size[1], offset[2] * size[2]])
        face_pose = pose @ Pose(rotation, centre)
        rectangles.append(Rectangle(f"{name_prefix}{name}.{face}", face_pose, size[wi], size[hi], texture, two_sided=False))
    return rectangles
