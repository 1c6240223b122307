"""Changes to the room between exploration and centring: boxes moved, a light switched.

:func:`change_scene` moves some of the scene's boxes (its six-faced groups ``<name>.front`` ...
``<name>.bottom`` no larger than ``max_size_m`` and not around the head): a ``fraction`` of them, at
least one where any is movable, each shifted horizontally by ``shift_m`` and turned about its
vertical axis by up to ``yaw_deg``, no further than the free space in that direction allows (ray
casting from the box's centre; a box with no room in 20 tries stays). The light switch is a
factor on the room's light level (:class:`~saccade_sim.exposure.WorldRenderer`): the n-th
change switches it to ``light_factor`` when n is odd and back to 1 when even.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .ground_truth import GroundTruth
from .rig import Rig
from .scene import BOX_FACES, Scene
from .transforms import Pose, rot_z
from .world_specs import SceneChangeSpec

__all__ = ["SceneChange", "change_scene", "movable_boxes"]


@dataclass(frozen=True)
class SceneChange:
    """What a scene change did: each moved box (name, shift in metres (x, y), turn in degrees) and the light after it."""

    moved: tuple[tuple[str, tuple[float, float], float], ...]
    light_factor: float  # the room's light level after the change, relative to the scene's own


def movable_boxes(scene: Scene, max_size_m: float) -> list[str]:
    """Names of the scene's boxes (all six faces present) of at most ``max_size_m`` whose inside is not the head's place."""
    faces: dict[str, list[str]] = {}
    for rectangle in scene.rectangles:
        stem, _, face = rectangle.name.rpartition(".")
        if stem and face in BOX_FACES:
            faces.setdefault(stem, []).append(face)
    head = scene.head_pose.translation
    names = []
    for stem, present in faces.items():
        if sorted(present) != sorted(BOX_FACES):
            continue
        corners = np.concatenate([scene.rectangle(f"{stem}.{face}").corners() for face in BOX_FACES])
        low, high = corners.min(axis=0), corners.max(axis=0)
        if max(high - low) <= max_size_m and not np.all((low <= head) & (head <= high)):
            names.append(stem)
    return names


def _box_centre(scene: Scene, stem: str) -> np.ndarray:
    return np.asarray(np.mean([scene.rectangle(f"{stem}.{face}").pose.translation for face in BOX_FACES], axis=0))


def change_scene(scene: Scene, rig: Rig, spec: SceneChangeSpec, rng: np.random.Generator, count: int) -> tuple[Scene, SceneChange]:
    """``scene`` with some boxes moved (see the module docstring) and what changed; ``count`` is this change's number (1, 2, ...)."""
    candidates = movable_boxes(scene, spec.max_size_m)
    chosen = []
    if candidates and spec.fraction > 0.0:
        number = min(len(candidates), max(1, round(spec.fraction * len(candidates))))
        chosen = sorted(rng.choice(len(candidates), size=number, replace=False).tolist())
    truth = GroundTruth(rig, scene)
    moves: dict[str, Pose] = {}
    report = []
    for index in chosen:
        stem = candidates[index]
        centre = _box_centre(scene, stem)
        corners = np.concatenate([scene.rectangle(f"{stem}.{face}").corners() for face in BOX_FACES])
        for _ in range(20):
            angle = rng.uniform(0.0, 2.0 * math.pi)
            direction = np.array([math.cos(angle), math.sin(angle), 0.0])
            reach = float(np.max((corners - centre) @ direction))  # the box's extent that way
            free = float(truth.raycast(centre, direction[None])[0][0]) - reach - 0.02
            shift = rng.uniform(*spec.shift_m)
            if free >= shift:
                break
        else:
            continue
        turn = float(rng.uniform(-spec.yaw_deg, spec.yaw_deg))
        offset = shift * direction
        moves[stem] = Pose.from_translation(centre + offset) @ Pose.from_rotation(rot_z(turn)) @ Pose.from_translation(-centre)
        report.append((stem, (float(offset[0]), float(offset[1])), turn))
    rectangles = tuple(r.moved(moves[r.name.rpartition(".")[0]]) if r.name.rpartition(".")[0] in moves else r for r in scene.rectangles)
    light = spec.light_factor if count % 2 == 1 else 1.0
    return dataclasses.replace(scene, rectangles=rectangles), SceneChange(tuple(report), light)
