"""What light, lens and sensor add to the drawn image: slow drifts, flicker, vignetting, fixed patterns, JPEG.

All of it is a pure function of its inputs (seeded generators in, arrays out); the composition per
frame is :mod:`saccade_sim.exposure`. Grey levels are the renderer's: a surface's texture grey is
what a camera at the world's nominal exposure (``exposure_s``, gain 1) records in steady light.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from .render import Canvas
from .world_specs import CompressionSpec, FlickerSpec, SensorDefectsSpec, VignettingSpec

__all__ = ["CameraPattern", "SlowDrift", "camera_pattern", "flicker_gain", "jpeg_roundtrip", "vignetting_map"]

Float32Image = npt.NDArray[np.float32]
UInt8Image = npt.NDArray[np.uint8]


class SlowDrift:
    """A smooth random function of time with standard deviation ``std``: ``components`` sinusoids whose periods are
    log-uniform in ``period_s``, random phases and Rayleigh amplitudes (scaled to the exact ``std``)."""

    def __init__(self, std: float, period_s: tuple[float, float], rng: np.random.Generator, components: int = 6) -> None:
        low, high = period_s
        self.periods = np.exp(rng.uniform(math.log(low), math.log(high), components))
        self.phases = rng.uniform(0.0, 2.0 * math.pi, components)
        amplitudes = rng.rayleigh(1.0, components)
        self.amplitudes = amplitudes * (std / math.sqrt(0.5 * float(np.sum(amplitudes**2)))) if std > 0.0 else np.zeros(components)

    def __call__(self, time_s: float) -> float:
        """The drift at ``time_s`` (seconds)."""
        return float(np.sum(self.amplitudes * np.cos(2.0 * math.pi * time_s / self.periods + self.phases)))


def flicker_gain(row_starts_s: npt.NDArray[np.float64], exposure_s: float, spec: FlickerSpec, phase: float) -> npt.NDArray[np.float64]:
    """Light of each row relative to its mean: ``1 + depth * <cos(2 pi f t + phase)>`` over ``[start, start + exposure]``.

    An exposure of a whole number of flicker periods averages the flicker out; a short one sees it whole.
    """
    omega = 2.0 * math.pi * spec.frequency_hz
    if exposure_s * omega < 1e-6:
        mean = np.cos(omega * row_starts_s + phase)
    else:
        mean = (np.sin(omega * (row_starts_s + exposure_s) + phase) - np.sin(omega * row_starts_s + phase)) / (omega * exposure_s)
    return np.asarray(1.0 + spec.depth * mean, dtype=np.float64)


def vignetting_map(canvas: Canvas, image_size: tuple[int, int], strength: float, offset_px: tuple[float, float]) -> Float32Image:
    """``cos(theta)^(4 * strength)`` per image pixel, ``theta`` the angle of its (undistorted) ray to the axis through
    the principal point moved by ``offset_px``."""
    width, height = image_size
    if canvas.resample:
        x = (canvas.map_x.astype(np.float64) - canvas.cx - offset_px[0]) / canvas.fx
        y = (canvas.map_y.astype(np.float64) - canvas.cy - offset_px[1]) / canvas.fy
    else:
        columns, rows = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
        x, y = (columns - canvas.cx - offset_px[0]) / canvas.fx, (rows - canvas.cy - offset_px[1]) / canvas.fy
    cos_theta = 1.0 / np.sqrt(1.0 + x * x + y * y)
    return np.asarray(cos_theta ** (4.0 * strength), dtype=np.float32)


@dataclass(frozen=True)
class CameraPattern:
    """What is fixed about one camera: its gain map (vignetting times pixel gains), dark pattern, dead pixels, JPEG quality."""

    gain_map: Float32Image | None  # (h, w) relative response; None: 1 everywhere
    dark_dn: Float32Image | None  # (h, w) dark offset in grey levels at the nominal exposure (hot pixels, DSNU); None: 0
    dead: npt.NDArray[np.intp] | None  # flat indices of dead pixels
    jpeg_quality: int | None  # None: no compression


def camera_pattern(
    canvas: Canvas,
    image_size: tuple[int, int],
    rng: np.random.Generator,
    *,
    vignetting: VignettingSpec | None,
    defects: SensorDefectsSpec | None,
    compression: CompressionSpec | None,
) -> CameraPattern:
    """One camera's fixed pattern, drawn from ``rng`` (the camera's own stream: each camera differs)."""
    width, height = image_size
    gain: Float32Image | None = None
    if vignetting is not None:
        strength = max(0.0, vignetting.strength * (1.0 + vignetting.spread * float(rng.uniform(-1.0, 1.0))))
        offset = (float(rng.normal(0.0, vignetting.centre_offset_px)), float(rng.normal(0.0, vignetting.centre_offset_px)))
        gain = vignetting_map(canvas, image_size, strength, offset)
    dark: Float32Image | None = None
    dead: npt.NDArray[np.intp] | None = None
    if defects is not None:
        prnu = (1.0 + defects.prnu * rng.standard_normal((height, width))).astype(np.float32)
        gain = prnu if gain is None else gain * prnu
        dark = (defects.dsnu_dn * rng.standard_normal((height, width))).astype(np.float32)
        count = width * height
        hot = rng.choice(count, size=round(defects.hot_fraction * count), replace=False)
        dark.reshape(-1)[hot] += (defects.hot_dn * rng.exponential(1.0, len(hot))).astype(np.float32)
        dead = np.sort(rng.choice(count, size=round(defects.dead_fraction * count), replace=False)).astype(np.intp)
    quality = None
    if compression is not None:
        spread = compression.quality_spread
        quality = int(min(max(compression.quality + int(rng.integers(-spread, spread + 1)), 1), 100))
    return CameraPattern(gain, dark, dead, quality)


def jpeg_roundtrip(image: UInt8Image, quality: int) -> UInt8Image:
    """``image`` encoded as a baseline JPEG at ``quality`` and decoded again (the MJPEG camera's artefacts)."""
    ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError(f"OpenCV could not encode a {image.shape} image as JPEG at quality {quality}")
    decoded = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE)
    return np.asarray(decoded, dtype=np.uint8)
