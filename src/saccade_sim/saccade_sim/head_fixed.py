"""Things fixed to the head that the cameras see: a cable hanging in front of a lens, a bracket at an image edge.

They are textured surfaces (:mod:`saccade_sim.surfaces`) in the **tilt frame** (they ride on the
tilt platform with the cameras), so their images never move when the head turns. A rig file lists
them under ``head_fixed:`` (surface mappings, positions in the tilt frame, metres; names become
``head_fixed:<name>``; texture density 3000 texels/m unless given: they are centimetres from the
lens). A rig that lists none gets two generated from its cameras (:func:`generate_head_fixed`):
a dark cable 4 % of the image wide crossing the right part of the left image 7 cm before the lens,
and a bracket along the bottom edge of the right image, 16 cm before it (about 2 % of that image).

Being so near, they are out of focus: a thin lens of aperture diameter ``A`` focused at ``F``
blurs a point at depth ``d`` into a disk of diameter ``A * f_px * |1/d - 1/F|`` pixels
(:func:`defocus_sigma_px` gives the Gaussian of the same second moment, a quarter of that).
"""

from __future__ import annotations

import zlib
from typing import TYPE_CHECKING, Any

import numpy as np

from .config_io import ConfigError
from .surfaces import Rectangle, surface_from_dict
from .textures import texture_spec_from_dict
from .transforms import FLU_FROM_OPENCV, Pose, rot_z

if TYPE_CHECKING:
    from .rig import Rig

__all__ = ["HEAD_FIXED_DENSITY", "HEAD_FIXED_PREFIX", "defocus_sigma_px", "generate_head_fixed", "head_fixed_from_list"]

HEAD_FIXED_PREFIX = "head_fixed:"
HEAD_FIXED_DENSITY = 3000.0  # texels per metre: a texel is a third of a millimetre, about a pixel at 15 cm
_CAMERA_FROM_RECTANGLE = FLU_FROM_OPENCV.T  # a rectangle facing the camera, texture columns along x, rows along y


def defocus_sigma_px(depth_m: float, focal_px: float, aperture_m: float, focus_m: float) -> float:
    """Gaussian sigma (pixels) of the defocus blur of a point at ``depth_m`` for a lens focused at ``focus_m``."""
    return 0.25 * aperture_m * focal_px * abs(1.0 / max(depth_m, 1e-3) - 1.0 / focus_m)


def head_fixed_from_list(data: Any, rig_name: str) -> tuple[Rectangle, ...]:
    """The parts of a rig file's ``head_fixed:`` list (tilt frame; texture seeds derived from the rig's name)."""
    if not isinstance(data, list):
        raise ConfigError(f"key 'head_fixed': expected a list of surfaces, got {data!r}")
    seed = zlib.crc32(rig_name.encode("utf-8"))
    parts: list[Rectangle] = []
    for index, item in enumerate(data):
        if not isinstance(item, dict):
            raise ConfigError(f"key 'head_fixed[{index}]': expected a mapping, got {item!r}")
        parts.extend(surface_from_dict(item, f"head_fixed[{index}]", seed, index, HEAD_FIXED_DENSITY, name_prefix=HEAD_FIXED_PREFIX))
    names = [part.name for part in parts]
    if len(set(names)) != len(names):
        raise ConfigError(f"key 'head_fixed': duplicate names {sorted({n for n in names if names.count(n) > 1})}")
    return tuple(parts)


def _in_camera(rig: Rig, camera: int, rectangle: Rectangle) -> Rectangle:
    """``rectangle`` given in camera ``camera``'s frame (OpenCV axes), moved to the tilt frame."""
    return rectangle.moved(rig.cameras[camera].mount_pose())


def _ray(rig: Rig, camera: int, column: float, row: float) -> np.ndarray:
    """Undistorted ray ``(x, y, 1)`` through the image point at fractions ``(column, row)`` of the image size."""
    width, height = rig.image_size
    return np.asarray(rig.cameras[camera].intrinsics.rays(np.array([column * (width - 1), row * (height - 1)])), dtype=np.float64)


def generate_head_fixed(rig: Rig, seed: int = 0) -> tuple[Rectangle, ...]:
    """A cable before the left lens and a bracket at the bottom edge of the right image, sized from the cameras.

    The cable: 7 cm before the lens at 75 % of the image width, 4 % of the width thick, tilted 12
    degrees, long enough to cross the whole image; dark rubber with a little grain. The bracket: a
    box whose front face is 16 cm before the lens, across 32 % of the width, its top edge at 92 %
    of the height, extending below the image; machined metal with screws and labels.
    """
    width, _ = rig.image_size
    fx = rig.cameras[0].intrinsics.fx
    depth = 0.07
    centre = _ray(rig, 0, 0.75, 0.5) * depth
    top, bottom = _ray(rig, 0, 0.75, 0.0), _ray(rig, 0, 0.75, 1.0)
    length = 1.3 * (bottom[1] - top[1]) * depth
    thickness = 0.04 * width / fx * depth
    rubber = texture_spec_from_dict(
        {"type": "noise", "min_scale_m": 0.0005, "max_scale_m": 0.004, "std": 10, "brightness": -95}, "head_fixed.cable", seed * 2 + 1, HEAD_FIXED_DENSITY
    )
    cable = Rectangle(f"{HEAD_FIXED_PREFIX}cable", Pose(rot_z(12.0) @ _CAMERA_FROM_RECTANGLE, centre), thickness, length, rubber)
    fx_right = rig.cameras[1].intrinsics.fx
    near = 0.16
    edge = _ray(rig, 1, 0.46, 0.92) * near
    box_width, box_height, box_depth = 0.32 * width / fx_right * near, 0.08, 0.04
    metal = {"type": "clutter", "min_size_m": 0.0015, "max_size_m": 0.012, "shapes_per_m2": 4000, "contrast": 0.8}
    box = {"name": "bracket", "type": "box", "size_m": [box_depth, box_width, box_height], "texture": metal}
    # the box in the camera frame: its front face (-x of the box) faces the lens, its top edge at the image point
    box_pose = Pose(_CAMERA_FROM_RECTANGLE, edge + np.array([0.0, 0.5 * box_height, 0.5 * box_depth]))
    faces = surface_from_dict(box, "head_fixed.bracket", seed * 2 + 2, 0, HEAD_FIXED_DENSITY, pose=box_pose, name_prefix=HEAD_FIXED_PREFIX)
    return (_in_camera(rig, 0, cable), *(_in_camera(rig, 1, face) for face in faces))
