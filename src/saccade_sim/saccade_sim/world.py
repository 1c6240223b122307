"""The world the cameras see beyond the clean room: which phenomena are on, with what strengths.

A :class:`WorldProfile` holds one optional spec per phenomenon (:mod:`saccade_sim.world_specs`;
``None`` = off). :func:`load_world` builds one from

* ``"clean"``: nothing added (the default; images byte-identical to the plain renderer's);
* ``"messy"``: every phenomenon with the defaults of ``config/worlds/messy.yaml``;
* a phenomenon's name (:data:`PHENOMENA`), a group (``"photometric"``: auto-exposure,
  illumination, flicker, vignetting, compression) or a comma-separated combination
  (``"compression,movers"``), each with the messy defaults;
* a world YAML file (a path, or a name in ``config/worlds``): ``name``, ``base`` (a name or
  combination above to start from; default ``clean``), ``seed``, ``exposure_s`` and one key per
  phenomenon: a mapping of settings (overriding the base's or the defaults), ``true`` (defaults)
  or ``null``/``false`` (off);
* a mapping with the same keys as such a file.

``seed`` (default 0) fixes what belongs to the world and its cameras: generated movers and
head-fixed parts, each camera's vignetting, pixel defects, JPEG quality and loop lag. What happens
over time (drifts, flicker phase, drops, jitter, scene changes) follows the head's seed.
:meth:`WorldProfile.resolve` fills in the movers (the scene's own ``movers:``, else generated from
its geometry) and the head-fixed parts (the rig's ``head_fixed:``, else generated from its
cameras), so any rig and scene work.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from saccade_core.validation import integer

from .config_io import ConfigError, get_float, get_int, get_str, load_yaml_mapping, reject_unknown, resolve_config
from .world_specs import (
    AutoExposureSpec,
    CompressionSpec,
    FlickerSpec,
    FrameDropSpec,
    HeadFixedSpec,
    IlluminationSpec,
    MotionBlurSpec,
    MoversSpec,
    RollingShutterSpec,
    SceneChangeSpec,
    SensorDefectsSpec,
    StampJitterSpec,
    StereoDesyncSpec,
    VignettingSpec,
    spec_from_dict,
)

if TYPE_CHECKING:
    from .rig import Rig
    from .scene import Scene

__all__ = ["GROUPS", "PHENOMENA", "WORLD_NAMES", "WorldProfile", "load_world", "override_world"]

PHENOMENA: dict[str, type[Any]] = {
    "auto_exposure": AutoExposureSpec,
    "illumination": IlluminationSpec,
    "flicker": FlickerSpec,
    "vignetting": VignettingSpec,
    "motion_blur": MotionBlurSpec,
    "rolling_shutter": RollingShutterSpec,
    "frame_drops": FrameDropSpec,
    "stamp_jitter": StampJitterSpec,
    "compression": CompressionSpec,
    "movers": MoversSpec,
    "head_fixed": HeadFixedSpec,
    "scene_change": SceneChangeSpec,
    "sensor_defects": SensorDefectsSpec,
    "stereo_desync": StereoDesyncSpec,
}
GROUPS: dict[str, tuple[str, ...]] = {"photometric": ("auto_exposure", "illumination", "flicker", "vignetting", "compression")}
WORLD_NAMES: tuple[str, ...] = ("clean", "messy", *GROUPS, *PHENOMENA)
# phenomena whose effect depends on when a frame is exposed: the head's clock must advance honestly
_TIMED = ("auto_exposure", "illumination", "flicker", "motion_blur", "rolling_shutter", "frame_drops", "stamp_jitter", "movers", "stereo_desync")
# phenomena that do not change a delivered image
_NOT_IN_IMAGES = ("frame_drops", "stamp_jitter", "scene_change")


@dataclass(frozen=True)
class WorldProfile:
    """Which phenomena a world adds to the clean simulation (``None``: off) and with what strengths."""

    name: str = "clean"
    seed: int = 0  # the world's own properties (see the module docstring)
    exposure_s: float = 0.010  # exposure time of both cameras without auto-exposure, and its nominal exposure, s
    auto_exposure: AutoExposureSpec | None = None
    illumination: IlluminationSpec | None = None
    flicker: FlickerSpec | None = None
    vignetting: VignettingSpec | None = None
    motion_blur: MotionBlurSpec | None = None
    rolling_shutter: RollingShutterSpec | None = None
    frame_drops: FrameDropSpec | None = None
    stamp_jitter: StampJitterSpec | None = None
    compression: CompressionSpec | None = None
    movers: MoversSpec | None = None
    head_fixed: HeadFixedSpec | None = None
    scene_change: SceneChangeSpec | None = None
    sensor_defects: SensorDefectsSpec | None = None
    stereo_desync: StereoDesyncSpec | None = None

    def __post_init__(self) -> None:
        integer("WorldProfile.seed", self.seed, minimum=0)
        if not (isinstance(self.exposure_s, (int, float)) and 1e-6 <= self.exposure_s <= 1.0):
            raise ValueError(f"WorldProfile.exposure_s must lie in [1e-06, 1.0] s, got {self.exposure_s!r}")
        for name, kind in PHENOMENA.items():
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise TypeError(f"WorldProfile.{name} must be a {kind.__name__} or None, got {value!r}")

    @property
    def active(self) -> tuple[str, ...]:
        """Names of the phenomena that are on, in :data:`PHENOMENA` order."""
        return tuple(name for name in PHENOMENA if getattr(self, name) is not None)

    @property
    def is_clean(self) -> bool:
        """Whether nothing is added."""
        return not self.active

    @property
    def time_dependent(self) -> bool:
        """Whether a frame depends on when it is exposed (a head must then keep honest time)."""
        return any(getattr(self, name) is not None for name in _TIMED)

    @property
    def changes_images(self) -> bool:
        """Whether any phenomenon alters a delivered image (frame drops, stamp jitter and scene changes do not)."""
        return any(name not in _NOT_IN_IMAGES for name in self.active)

    @property
    def resolved(self) -> bool:
        """Whether movers and head-fixed parts (where on) are filled in."""
        return (self.movers is None or self.movers.movers is not None) and (self.head_fixed is None or self.head_fixed.parts is not None)

    def only(self, *names: str) -> WorldProfile:
        """The same world with only the phenomena ``names`` on."""
        unknown = [name for name in names if name not in PHENOMENA]
        if unknown:
            raise ValueError(f"unknown phenomena {unknown}; known: {list(PHENOMENA)}")
        off: dict[str, Any] = {name: None for name in PHENOMENA if name not in names}
        return dataclasses.replace(self, **off)

    def resolve(self, rig: Rig, scene: Scene) -> WorldProfile:
        """This world with its movers and head-fixed parts filled in for ``rig`` and ``scene``; checks the timing
        against the rig's frame period (``ValueError`` naming the value)."""
        period = 1.0 / rig.imaging.frame_rate_hz
        for what, value in (
            ("exposure_s", self.exposure_s),
            ("auto_exposure.max_exposure_s", self.auto_exposure.max_exposure_s if self.auto_exposure else 0.0),
            ("rolling_shutter.readout_s", self.rolling_shutter.readout_s if self.rolling_shutter else 0.0),
        ):
            if value >= period:
                raise ValueError(f"world {self.name!r}: {what} {value!r} s must be shorter than the frame period {period:.4g} s of rig {rig.name!r}")
        world = self
        if self.movers is not None and self.movers.movers is None:
            from .mover_generation import generate_movers  # noqa: PLC0415

            movers = scene.movers or generate_movers(scene, rig, self.movers, self.seed)
            world = dataclasses.replace(world, movers=dataclasses.replace(self.movers, movers=tuple(movers)))
        if self.head_fixed is not None and self.head_fixed.parts is None:
            from .head_fixed import generate_head_fixed  # noqa: PLC0415

            parts = rig.head_fixed or generate_head_fixed(rig, self.seed)
            world = dataclasses.replace(world, head_fixed=dataclasses.replace(self.head_fixed, parts=tuple(parts)))
        return world


def load_world(name_or_spec: str | Path | WorldProfile | dict[str, Any] = "clean", rig: Rig | None = None, scene: Scene | None = None) -> WorldProfile:
    """The world named by ``name_or_spec`` (see the module docstring), resolved when ``rig`` and ``scene`` are given.

    Raises :class:`~saccade_sim.config_io.ConfigError` naming a bad name, key or value.
    """
    if isinstance(name_or_spec, WorldProfile):
        world = name_or_spec
    elif isinstance(name_or_spec, dict):
        world = _world_from_dict(name_or_spec, "<mapping>")
    elif isinstance(name_or_spec, (str, Path)):
        world = _world_from_name(str(name_or_spec).strip())
    else:
        raise ConfigError(f"world must be a name, a YAML path, a mapping or a WorldProfile, got {name_or_spec!r}")
    if rig is not None and scene is not None:
        try:
            world = world.resolve(rig, scene)
        except ValueError as error:
            raise ConfigError(str(error)) from error
    return world


def _is_path(text: str) -> bool:
    return text.endswith((".yaml", ".yml")) or "/" in text or Path(text).is_file()


def _world_from_name(text: str) -> WorldProfile:
    if not text:
        raise ConfigError(f"world name is empty; known: {list(WORLD_NAMES)} or a YAML path")
    if _is_path(text):
        return _world_file(resolve_config(text, "worlds"))
    parts = [part.strip() for part in text.split(",")]
    if len(parts) == 1 and parts[0] not in WORLD_NAMES:
        return _world_file(_named_file(parts[0]))
    world = WorldProfile(name=text)
    messy = _messy()
    for part in parts:
        if part == "clean":
            continue
        if part == "messy":
            names: tuple[str, ...] = messy.active
        elif part in GROUPS:
            names = GROUPS[part]
        elif part in PHENOMENA:
            names = (part,)
        else:
            raise ConfigError(f"unknown world {part!r} in {text!r}; known: {list(WORLD_NAMES)}, a name in config/worlds or a YAML path")
        world = dataclasses.replace(world, seed=messy.seed, exposure_s=messy.exposure_s, **{name: getattr(messy, name) for name in names})
    return world


def _named_file(name: str) -> Path:
    try:
        return resolve_config(name, "worlds")
    except ConfigError as error:
        raise ConfigError(f"unknown world {name!r}; known: {list(WORLD_NAMES)}, a name in config/worlds or a YAML path ({error})") from error


def _world_file(path: Path) -> WorldProfile:
    try:
        return _world_from_dict(load_yaml_mapping(path), str(path))
    except ConfigError as error:
        raise ConfigError(f"world {str(path)!r}: {error}") from error


@functools.lru_cache(maxsize=1)
def _messy() -> WorldProfile:
    """The messy defaults: ``config/worlds/messy.yaml`` where the configuration has it, else the specs' defaults
    (the same values: a test holds them together)."""
    builtin = WorldProfile(name="messy", **{name: kind() for name, kind in PHENOMENA.items()})
    try:
        path = resolve_config("messy", "worlds")
    except ConfigError:
        return builtin
    return _world_file(path)


def _world_from_dict(data: dict[str, Any], source: str) -> WorldProfile:
    reject_unknown(data, ("name", "base", "seed", "exposure_s", *PHENOMENA))
    base_name = get_str(data, "base", default="clean").strip()
    if base_name != "clean" and (base_name == Path(source).stem or _is_path(base_name)):
        raise ConfigError(f"key 'base': must name a world, not this file or another path, got {base_name!r}")
    base = _world_from_name(base_name) if base_name != "clean" else WorldProfile()
    default_name = Path(source).stem if source != "<mapping>" else base.name
    return _apply(base, {key: value for key, value in data.items() if key != "base"}, default_name)


def _apply(base: WorldProfile, data: dict[str, Any], default_name: str) -> WorldProfile:
    """``base`` with the settings of ``data`` (the keys of a world file but ``base``)."""
    reject_unknown(data, ("name", "seed", "exposure_s", *PHENOMENA))
    changes: dict[str, Any] = {
        "name": get_str(data, "name", default=default_name),
        "seed": get_int(data, "seed", default=base.seed, minimum=0),
        "exposure_s": get_float(data, "exposure_s", default=base.exposure_s, minimum=1e-6, maximum=1.0),
    }
    for name, kind in PHENOMENA.items():
        if name not in data:
            continue
        value = data[name]
        changes[name] = None if value is None or value is False else spec_from_dict(kind, value, name, getattr(base, name))
    return dataclasses.replace(base, **changes)


def override_world(world: WorldProfile, overrides: dict[str, Any]) -> WorldProfile:
    """``world`` with ``overrides`` applied: the keys of a world file but ``base`` (a phenomenon's settings, ``true``,
    ``null``); a phenomenon that is off is switched on with the messy defaults under the settings given."""
    if not isinstance(overrides, dict):
        raise ConfigError(f"world overrides must be a mapping, got {overrides!r}")
    messy = _messy()
    start = dataclasses.replace(
        world, **{name: getattr(messy, name) for name in PHENOMENA if getattr(world, name) is None and overrides.get(name) not in (None, False)}
    )
    return _apply(start, overrides, world.name)
