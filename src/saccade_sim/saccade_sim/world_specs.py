"""The phenomena of a messy world, one frozen spec each, with realistic defaults and documented units.

Every numeric field carries its range (``metadata["range"]``); :func:`check_spec` enforces it when
a spec is built in code and :func:`spec_from_dict` when it comes from YAML, both naming the field
and quoting the value. Ranges ``(low, high)`` are pairs with ``low <= high``. What each phenomenon
does to the images is in ``docs/world.md``; the modules that apply them are
:mod:`saccade_sim.photometric`, :mod:`saccade_sim.exposure`, :mod:`saccade_sim.stream`,
:mod:`saccade_sim.movers`, :mod:`saccade_sim.head_fixed` and :mod:`saccade_sim.scene_change`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from saccade_core.validation import integer, number_in_range

from .config_io import ConfigError
from .movers import Mover
from .surfaces import Rectangle

__all__ = [
    "AutoExposureSpec",
    "CompressionSpec",
    "FlickerSpec",
    "FrameDropSpec",
    "HeadFixedSpec",
    "IlluminationSpec",
    "MotionBlurSpec",
    "MoversSpec",
    "RollingShutterSpec",
    "SceneChangeSpec",
    "SensorDefectsSpec",
    "StampJitterSpec",
    "StereoDesyncSpec",
    "VignettingSpec",
    "check_spec",
    "spec_from_dict",
]


def _num(default: float | tuple[float, float], low: float, high: float, unit: str) -> Any:
    return field(default=default, metadata={"range": (low, high), "unit": unit})


def _check_field(item: dataclasses.Field[Any], value: Any, where: str) -> None:
    low, high = item.metadata["range"]
    pair = isinstance(item.default, tuple)
    if pair and not (isinstance(value, tuple) and len(value) == 2):
        raise ValueError(f"{where} must be a [low, high] pair ({item.metadata['unit']}), got {value!r}")
    for number in value if pair else (value,):
        if isinstance(item.default, int):
            integer(f"{where} ({item.metadata['unit']})", number, low, high, floats=False)
        else:
            number_in_range(f"{where} ({item.metadata['unit']})", number, low, high)

    if pair and value[0] > value[1]:
        raise ValueError(f"{where} must be a [low, high] pair with low <= high, got {value!r}")


def check_spec(spec: object) -> None:
    """Raise ``ValueError`` naming the first field of ``spec`` outside its range (or a pair not ordered)."""
    for item in dataclasses.fields(spec):  # type: ignore[arg-type]
        if "range" in item.metadata:
            _check_field(item, getattr(spec, item.name), f"{type(spec).__name__}.{item.name}")


class _Checked:
    def __post_init__(self) -> None:
        check_spec(self)


@dataclass(frozen=True)
class AutoExposureSpec(_Checked):
    """Each camera's own auto-exposure loop: exposure time first, then analog gain, toward a mean grey level."""

    target_dn: float = _num(110.0, 1.0, 254.0, "mean grey level the loop aims at")
    time_constant_s: float = _num(0.4, 0.01, 30.0, "s, the loop's lag")
    time_constant_spread: float = _num(0.3, 0.0, 2.0, "log-normal spread of the lag between the cameras")
    drift: float = _num(0.08, 0.0, 1.0, "std of each camera's slow metering drift, log units")
    drift_period_s: tuple[float, float] = _num((4.0, 40.0), 0.1, 1e5, "s, periods of the drift's components")
    min_exposure_s: float = _num(0.0002, 1e-6, 1.0, "s")
    max_exposure_s: float = _num(0.020, 1e-6, 1.0, "s (at most the frame period)")
    max_gain: float = _num(8.0, 1.0, 256.0, "analog gain, times")

    def __post_init__(self) -> None:
        check_spec(self)
        if self.min_exposure_s > self.max_exposure_s:
            raise ValueError(f"min_exposure_s {self.min_exposure_s!r} exceeds max_exposure_s {self.max_exposure_s!r}")


@dataclass(frozen=True)
class IlluminationSpec(_Checked):
    """The room's light level wandering slowly (clouds, a lamp dimming)."""

    drift: float = _num(0.10, 0.0, 2.0, "std of the log light level")
    drift_period_s: tuple[float, float] = _num((15.0, 120.0), 0.1, 1e5, "s, periods of the drift's components")


@dataclass(frozen=True)
class FlickerSpec(_Checked):
    """Mains lamp flicker integrated over each row's exposure window."""

    frequency_hz: float = _num(100.0, 1.0, 10_000.0, "Hz, the light's modulation (twice the mains: 100 or 120)")
    depth: float = _num(0.10, 0.0, 1.0, "modulation amplitude relative to the mean light")


@dataclass(frozen=True)
class VignettingSpec(_Checked):
    """Radial falloff ``cos(theta)^(4 * strength)`` of each lens, fixed per camera."""

    strength: float = _num(0.35, 0.0, 4.0, "exponent on cos^4 of the off-axis angle")
    spread: float = _num(0.15, 0.0, 1.0, "relative difference of the strength between the cameras")
    centre_offset_px: float = _num(8.0, 0.0, 500.0, "px, std of the falloff centre's offset from the principal point")


@dataclass(frozen=True)
class MotionBlurSpec(_Checked):
    """Integration of the image over each row's exposure window while something moves."""

    max_step_px: float = _num(1.5, 0.05, 100.0, "px, the largest image motion between two sub-exposures")
    max_samples: int = _num(8, 1, 64, "sub-exposures per frame at most")


@dataclass(frozen=True)
class RollingShutterSpec(_Checked):
    """Rows read out one after another: row ``r`` starts ``r / height * readout_s`` after the first."""

    readout_s: float = _num(0.025, 0.0, 1.0, "s from the first row to the last (less than the frame period)")


@dataclass(frozen=True)
class FrameDropSpec(_Checked):
    """Frames lost on the way (USB bandwidth, a busy driver), each camera's independently."""

    probability: float = _num(0.03, 0.0, 0.9, "probability that a camera's frame is lost")


@dataclass(frozen=True)
class StampJitterSpec(_Checked):
    """The stamp is not the true exposure start: a constant offset plus a random error per frame and camera."""

    std_s: float = _num(0.002, 0.0, 1.0, "s, std of the random part")
    offset_s: float = _num(0.004, -1.0, 1.0, "s, the constant part (stamp minus the true exposure start)")


@dataclass(frozen=True)
class CompressionSpec(_Checked):
    """Lossy JPEG (MJPEG) encoding and decoding of every image, each camera at its own quality."""

    quality: int = _num(80, 1, 100, "JPEG quality")
    quality_spread: int = _num(5, 0, 99, "each camera's quality is drawn within +- this")


@dataclass(frozen=True)
class MoversSpec(_Checked):
    """Things that move through the scene: the scene's own ``movers:``, or generated ones where it has none."""

    people: int = _num(1, 0, 20, "people walking (generated)")
    doors: int = _num(1, 0, 20, "doors swinging (generated)")
    objects: int = _num(1, 0, 20, "objects carried across at chest height (generated)")
    walking_speed_m_s: tuple[float, float] = _num((1.0, 1.5), 0.05, 10.0, "m/s")
    carrying_speed_m_s: tuple[float, float] = _num((0.7, 1.2), 0.05, 10.0, "m/s")
    distance_m: tuple[float, float] = _num((1.5, 4.0), 0.3, 100.0, "m from the head to the generated paths")
    movers: tuple[Mover, ...] | None = None  # the movers themselves (None: not resolved for a scene yet)


@dataclass(frozen=True)
class HeadFixedSpec(_Checked):
    """Parts fixed to the head in view: the rig's ``head_fixed:``, or generated ones where it has none."""

    aperture_mm: float = _num(2.0, 0.0, 100.0, "mm, the lens aperture diameter (defocus of near parts)")
    focus_m: float = _num(2.5, 0.05, 1e6, "m, the distance the lenses are focused at")
    parts: tuple[Rectangle, ...] | None = None  # the parts in the tilt frame (None: not resolved for a rig yet)


@dataclass(frozen=True)
class SceneChangeSpec(_Checked):
    """Changes between exploration and centring (on request): boxes moved, a light switched."""

    fraction: float = _num(0.3, 0.0, 1.0, "share of the movable boxes moved (at least one where any is movable)")
    shift_m: tuple[float, float] = _num((0.1, 0.4), 0.0, 10.0, "m, horizontal shift of a moved box")
    yaw_deg: float = _num(20.0, 0.0, 180.0, "deg, largest turn of a moved box")
    max_size_m: float = _num(1.0, 0.01, 100.0, "m, boxes up to this size (largest side) count as movable")
    light_factor: float = _num(0.7, 0.05, 20.0, "light level after the switch, times the level before")


@dataclass(frozen=True)
class SensorDefectsSpec(_Checked):
    """Fixed-pattern noise and defective pixels, fixed per camera."""

    hot_fraction: float = _num(2e-4, 0.0, 0.05, "share of hot pixels")
    hot_dn: float = _num(60.0, 0.0, 255.0, "grey levels a hot pixel adds at the nominal exposure (scales with exposure x gain)")
    dead_fraction: float = _num(5e-5, 0.0, 0.05, "share of dead (black) pixels")
    prnu: float = _num(0.01, 0.0, 0.5, "std of the pixels' relative gain (photo-response non-uniformity)")
    dsnu_dn: float = _num(0.5, 0.0, 50.0, "grey levels, std of the pixels' dark offset (dark-signal non-uniformity)")


@dataclass(frozen=True)
class StereoDesyncSpec(_Checked):
    """The two cameras' exposures are not simultaneous (two free-running cameras)."""

    offset_s: float = _num(0.004, -0.5, 0.5, "s, the right exposure starts this long after the left")
    jitter_s: float = _num(0.0005, 0.0, 0.5, "s, std of the per-frame variation")


def spec_from_dict(cls: type[Any], data: Any, prefix: str, base: Any = None) -> Any:
    """A spec of type ``cls`` from a YAML mapping (``True`` or ``{}``: the ``base`` or default values); ``prefix`` names it."""
    base = base if base is not None else cls()
    if data is True:
        return base
    if not isinstance(data, dict):
        raise ConfigError(f"key {prefix!r}: expected a mapping of settings, true or null, got {data!r}")
    fields = {item.name: item for item in dataclasses.fields(cls) if "range" in item.metadata}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"unknown key(s) {[f'{prefix}.{key}' for key in unknown]}; allowed here: {sorted(fields)}")
    values: dict[str, Any] = {}
    for name, value in data.items():
        values[name] = tuple(value) if isinstance(value, list) else value
        try:
            _check_field(fields[name], values[name], f"key '{prefix}.{name}'")
        except ValueError as error:
            raise ConfigError(str(error)) from error
    try:
        return dataclasses.replace(base, **values)
    except ValueError as error:  # a consistency check across fields
        raise ConfigError(f"key {prefix!r}: {error}") from error
