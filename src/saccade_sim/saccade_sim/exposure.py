"""Exposing a frame in a messy world: when each row sees what, and what light, lens and sensor make of it.

:class:`WorldRenderer` wraps a :class:`~saccade_sim.render.Renderer` and a resolved
:class:`~saccade_sim.world.WorldProfile`. For each camera of a frame starting at ``start_s``
(seconds on the head's clock; the right camera later by the stereo desync):

1. the camera's auto-exposure loop picks its exposure time and gain from what it metered last
   (:mod:`saccade_sim.auto_exposure`), else the world's fixed ``exposure_s`` at gain 1;
2. the geometry is drawn at the instants the frame's rows integrate over (:mod:`saccade_sim.shutter`):
   one instant when nothing in view moves (the renderer's kept image of a head at rest),
   otherwise enough sub-exposures that the image moves at most ``max_step_px`` between two
   (head motion from the trajectory, movers from their projected corners), averaged per row over
   its exposure window (motion blur) and its own start (rolling shutter), then blurred by the optics;
3. the head-fixed parts are laid over it, defocused by their nearness (:mod:`saccade_sim.head_fixed`);
4. the sensor: irradiance times light level (slow drift, the scene's light switch), flicker over
   each row's window, vignetting and pixel gains, exposure and gain; plus dark signal (hot
   pixels); sensor noise scaled by the analog gain; saturation and 8 bits; dead pixels;
5. JPEG at the camera's quality.

A world whose phenomena change no image (frame drops, stamp jitter, scene change alone, its light
not switched) renders exactly as the plain renderer. State: the auto-exposure loops, the scene (changes) and its light switch.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.units import radians

from .auto_exposure import AutoExposure
from .head_fixed import defocus_sigma_px
from .photometric import CameraPattern, SlowDrift, camera_pattern, flicker_gain, jpeg_roundtrip
from .random_streams import stream
from .render import Region, Renderer, sensor_noise
from .scene_change import SceneChange, change_scene
from .shutter import row_starts, row_weights, sample_times
from .tiles import TileSet
from .world import WorldProfile
from .world_specs import MotionBlurSpec

__all__ = ["CameraExposure", "FrameExposure", "Trajectory", "WorldRenderer"]

Float32Image = npt.NDArray[np.float32]
UInt8Image = npt.NDArray[np.uint8]
Trajectory = Callable[[float], tuple[float, float]]  # time (s) -> (pan, tilt) degrees
_THUMBNAIL = (80, 60)  # the auto-exposure's metering resolution (width, height)


@dataclass(frozen=True)
class CameraExposure:
    """How one camera exposed a frame (true values, seconds on the head's clock)."""

    start_s: float  # exposure start of the first row
    exposure_s: float  # each row's exposure time
    gain: float  # analog gain
    readout_s: float  # first row to last row (0: global shutter)
    samples: int  # sub-exposures drawn (1: nothing in view moved)
    height: int  # rows

    @property
    def mid_s(self) -> float:
        """Middle of the frame's exposure (middle row, middle of its window)."""
        return self.start_s + 0.5 * self.readout_s + 0.5 * self.exposure_s

    def row_time(self, rows: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Middle of the exposure window of image rows ``rows`` (pixels, top row 0; fractions allowed)."""
        return self.start_s + np.asarray(rows, dtype=np.float64) * (self.readout_s / self.height) + 0.5 * self.exposure_s


@dataclass(frozen=True)
class FrameExposure:
    """How a stereo frame was exposed: its number and each camera's exposure."""

    frame: int
    cameras: tuple[CameraExposure, CameraExposure]

    @property
    def start_s(self) -> float:
        """The left camera's exposure start (the frame's true time)."""
        return self.cameras[0].start_s


class WorldRenderer:
    """Frames of a rig in a scene under a world's phenomena (see the module docstring); deterministic for ``seed``."""

    def __init__(self, renderer: Renderer, world: WorldProfile, seed: int = 0) -> None:
        if not world.resolved:
            world = world.resolve(renderer.rig, renderer.scene)
        self.renderer = renderer
        self.world = world
        self.seed = int(seed)
        self.light_factor = 1.0  # the scene's light switch (scene changes)
        self.scene_changes = 0
        rig = renderer.rig
        self._patterns = tuple(
            camera_pattern(
                renderer.canvases[c],
                rig.image_size,
                stream(world.seed, "camera_pattern", c),
                vignetting=world.vignetting,
                defects=world.sensor_defects,
                compression=world.compression,
            )
            for c in (0, 1)
        )
        self._metering = tuple(_thumbnail(p.gain_map) if p.gain_map is not None else None for p in self._patterns)
        self._auto = None  # each camera's loop lag is the camera's (world seed), its metering drift happens (head seed)
        if world.auto_exposure is not None:
            self._auto = AutoExposure(
                world.auto_exposure,
                world.exposure_s,
                (stream(world.seed, "auto_exposure", 0), stream(world.seed, "auto_exposure", 1)),
                (stream(self.seed, "auto_exposure", 0, 1), stream(self.seed, "auto_exposure", 1, 1)),
            )
        self._light = (
            SlowDrift(world.illumination.drift, world.illumination.drift_period_s, stream(self.seed, "illumination"))
            if world.illumination is not None
            else None
        )
        self._flicker_phase = float(stream(self.seed, "flicker").uniform(0.0, 2.0 * math.pi))
        self._movers = tuple(world.movers.movers or ()) if world.movers is not None else ()
        self._mover_local = tuple(TileSet.of(mover.surfaces, renderer.max_tile_m) for mover in self._movers)  # in each mover's frame
        self._overlays = tuple(self._head_fixed_overlay(c) for c in (0, 1))

    def change_scene(self) -> SceneChange | None:
        """Apply the world's scene change to the scene drawn in the frames that follow (:mod:`saccade_sim.scene_change`); None
        when the world has none. :attr:`renderer` is then the changed scene's."""
        spec = self.world.scene_change
        if spec is None:
            return None
        self.scene_changes += 1
        rng = stream(self.seed, "scene_change", self.scene_changes)
        scene, change = change_scene(self.renderer.scene, self.renderer.rig, spec, rng, self.scene_changes)
        self.renderer = self.renderer.for_scene(scene)
        self.light_factor = change.light_factor
        return change

    def light(self, time_s: float) -> float:
        """The room's light level at ``time_s`` relative to the scene's nominal light."""
        drift = math.exp(self._light(time_s)) if self._light is not None else 1.0
        return drift * self.light_factor

    def desync_s(self, frame: int) -> float:
        """How much later the right camera's exposure of ``frame`` starts than the left's, seconds."""
        spec = self.world.stereo_desync
        if spec is None:
            return 0.0
        return spec.offset_s + spec.jitter_s * float(stream(self.seed, "stereo_desync", frame).standard_normal())

    def render_pair(self, trajectory: Trajectory, start_s: float, frame: int, *, noise: bool = True) -> tuple[tuple[UInt8Image, UInt8Image], FrameExposure]:
        """``((left, right), exposure)`` of frame ``frame`` exposed from ``start_s`` while the head follows ``trajectory``."""
        starts = (float(start_s), float(start_s) + self.desync_s(frame))
        if not self.world.changes_images and self.light_factor == 1.0:
            pan, tilt = trajectory(starts[0])
            images = self.renderer.render_pair(pan, tilt, seed=self.seed, frame=frame, noise=noise)
            height = self.renderer.rig.image_size[1]
            plain = CameraExposure(starts[0], self.world.exposure_s, 1.0, 0.0, 1, height)
            return images, FrameExposure(frame, (plain, plain))
        left, right = self.renderer.on_cameras(lambda c: self._camera(c, trajectory, starts[c], frame, noise))
        return (left[0], right[0]), FrameExposure(frame, (left[1], right[1]))

    # -- one camera ---------------------------------------------------------------------------
    def _camera(self, camera: int, trajectory: Trajectory, start: float, frame: int, noise: bool) -> tuple[UInt8Image, CameraExposure]:
        world = self.world
        settings = self._auto.settings(camera, start) if self._auto is not None else (world.exposure_s, 1.0)
        exposure, gain = settings if settings is not None else (world.exposure_s, 1.0)
        readout = world.rolling_shutter.readout_s if world.rolling_shutter is not None else 0.0
        optical, samples = self._optical(camera, trajectory, start, exposure, readout)
        overlay = self._overlays[camera]
        if overlay is not None:
            optical = optical * overlay[0] + overlay[1]
        if self._auto is not None:
            self._auto.meter(camera, start, self._meter(camera, optical, start))
            if settings is None:
                exposure, gain = self._auto.settings(camera, start) or (world.exposure_s, 1.0)
        image = self._sense(camera, optical, start, exposure, gain, readout, frame, noise)
        quality = self._patterns[camera].jpeg_quality
        if quality is not None:
            image = jpeg_roundtrip(image, quality)
        return image, CameraExposure(start, exposure, gain, readout, samples, image.shape[0])

    def _optical(self, camera: int, trajectory: Trajectory, start: float, exposure: float, readout: float) -> tuple[Float32Image, int]:
        """The optical image of the frame (float32, after the optics' blur) and how many instants it was drawn at."""
        renderer, world = self.renderer, self.world
        integrate = world.motion_blur is not None
        height = renderer.rig.image_size[1]
        span = readout + exposure if integrate else readout * (height - 1) / height  # every row's window, or its start
        shown = self._movers_in_view(camera, trajectory, start, span)
        count = 1 if span <= 0.0 else self._sample_count(camera, trajectory, start, span, shown)
        times = sample_times(start, span, count, integrate=integrate) if count > 1 else np.array([start])
        poses = [trajectory(float(t)) for t in times]
        if not shown and all(pose == poses[0] for pose in poses):
            optical = renderer.optical(camera, *poses[0])
            return optical.astype(np.float32, copy=optical.dtype != np.float32), 1
        tiles = [self._mover_tiles(shown, float(t)) for t in times]
        weights = row_weights(row_starts(start, readout, height), exposure, times, integrate=integrate) if count > 1 else None
        if all(pose == poses[0] for pose in poses):  # only movers move: the rest of the image is the resting head's
            region = _union([renderer.image_region(camera, *poses[0], t) for t in tiles if t is not None])
            if region is not None:
                combined = renderer.draw(camera, *poses[0]).astype(np.float32)
                x0, y0, x1, y1 = region
                if x1 > x0 and y1 > y0:
                    parts = [renderer.draw(camera, *poses[0], t, region=region) for t in tiles]
                    combined[y0:y1, x0:x1] = _average(parts, None if weights is None else weights[y0:y1])
                return renderer.optics(combined), count
        drawn = [renderer.draw(camera, *pose, t) for pose, t in zip(poses, tiles, strict=True)]
        return renderer.optics(_average(drawn, weights)), count

    def _mover_tiles(self, movers: list[int], time_s: float) -> TileSet | None:
        """The tiles of the movers ``movers`` (indices) at ``time_s``, world frame (None: none)."""
        if not movers:
            return None
        return TileSet.joined([self._mover_local[i].moved(self._movers[i].pose(time_s)) for i in movers])

    def _movers_in_view(self, camera: int, trajectory: Trajectory, start: float, span: float) -> list[int]:
        """Indices of the movers camera ``camera`` sees at the start, middle or end of the frame's span."""
        instants = [start] if span <= 0.0 else [start, start + 0.5 * span, start + span]
        return [
            i
            for i, mover in enumerate(self._movers)
            if any(self.renderer.in_view(camera, *trajectory(t), self._mover_local[i].moved(mover.pose(t))) for t in instants)
        ]

    def _sample_count(self, camera: int, trajectory: Trajectory, start: float, span: float, shown: list[int]) -> int:
        """Instants to draw so that the image moves at most ``max_step_px`` between two (the head, the movers in view)."""
        spec = self.world.motion_blur or MotionBlurSpec()
        rig = self.renderer.rig
        intrinsics = rig.cameras[camera].intrinsics
        ends = [trajectory(start), trajectory(start + 0.5 * span), trajectory(start + span)]
        turn = max(math.hypot(a[0] - b[0], a[1] - b[1]) for a in ends for b in ends)
        moved = radians(turn) * max(intrinsics.fx, intrinsics.fy)
        if shown:
            to_camera = rig.camera_pose(camera, *ends[0], self.renderer.scene.head_pose).inverse()
            before = to_camera.apply(np.concatenate([self._mover_local[i].moved(self._movers[i].pose(start)).corners.reshape(-1, 3) for i in shown]))
            after = to_camera.apply(np.concatenate([self._mover_local[i].moved(self._movers[i].pose(start + span)).corners.reshape(-1, 3) for i in shown]))
            ahead = (before[:, 2] > 0.05) & (after[:, 2] > 0.05)
            if np.any(ahead):
                moved += float(np.linalg.norm(intrinsics.project(after[ahead]) - intrinsics.project(before[ahead]), axis=1).max())
        if moved < 0.25:
            return 1
        return int(min(spec.max_samples, 1 + math.ceil(moved / spec.max_step_px)))

    def _head_fixed_overlay(self, camera: int) -> tuple[Float32Image, Float32Image] | None:
        """``(transmission, premultiplied image)`` of the head-fixed parts over camera ``camera``'s image (None: none)."""
        spec = self.world.head_fixed
        parts = spec.parts if spec is not None else None
        if not parts:
            return None
        assert spec is not None
        rig, renderer = self.renderer.rig, self.renderer
        to_camera = rig.cameras[camera].mount_pose().inverse()
        local = [part.moved(to_camera) for part in parts]
        depth = [float(np.mean(part.corners()[:, 2])) for part in local]
        height, width = rig.image_size[1], rig.image_size[0]
        transmission = np.ones((height, width), np.float32)
        premultiplied = np.zeros((height, width), np.float32)
        focal = rig.cameras[camera].intrinsics.fx
        for index in np.argsort(depth)[::-1].tolist():  # far to near
            if depth[index] <= 0.0:
                continue
            image, coverage = renderer.draw_camera_frame(camera, [local[index]])
            if not np.any(coverage > 0.0):
                continue
            sigma = math.hypot(defocus_sigma_px(depth[index], focal, spec.aperture_mm * 1e-3, spec.focus_m), rig.imaging.blur_sigma_px)
            if sigma > 0.0:
                image = np.asarray(cv2.GaussianBlur(image * coverage, (0, 0), sigma), np.float32)
                coverage = np.asarray(cv2.GaussianBlur(coverage, (0, 0), sigma), np.float32)
            else:
                image = image * coverage
            transmission *= 1.0 - coverage
            premultiplied = premultiplied * (1.0 - coverage) + image
        return transmission, premultiplied

    def _meter(self, camera: int, optical: Float32Image, time_s: float) -> Float32Image:
        """What the camera's metering sees: a thumbnail of the irradiance at the nominal exposure (vignetting, light)."""
        thumbnail = np.asarray(cv2.resize(optical, _THUMBNAIL, interpolation=cv2.INTER_AREA), np.float32) * np.float32(self.light(time_s))
        pattern = self._metering[camera]
        return thumbnail * pattern if pattern is not None else thumbnail

    def _sense(self, camera: int, optical: Float32Image, start: float, exposure: float, gain: float, readout: float, frame: int, noise: bool) -> UInt8Image:
        """The sensor's 8-bit image of ``optical`` (see the module docstring, step 4)."""
        world, imaging = self.world, self.renderer.rig.imaging
        pattern: CameraPattern = self._patterns[camera]
        scale = exposure * gain / world.exposure_s * self.light(start)
        rows = None
        if world.flicker is not None:
            rows = (scale * flicker_gain(row_starts(start, readout, optical.shape[0]), exposure, world.flicker, self._flicker_phase)).astype(np.float32)
        signal = optical * rows[:, None] if rows is not None else optical * np.float32(scale)
        if pattern.gain_map is not None:
            signal *= pattern.gain_map
        if pattern.dark_dn is not None:
            signal += pattern.dark_dn * np.float32(exposure * gain / world.exposure_s)
        np.maximum(signal, 0.0, out=signal)
        if noise and (imaging.read_noise_dn > 0.0 or imaging.shot_noise_gain > 0.0):
            rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([self.seed, frame, camera])))
            image = sensor_noise(signal, imaging.read_noise_dn * gain, imaging.shot_noise_gain * gain, rng)
        else:
            np.clip(signal, 0.0, 255.0, out=signal)
            image = np.rint(signal).astype(np.uint8)
        if pattern.dead is not None:
            image.reshape(-1)[pattern.dead] = 0
        return image


def _average(images: list[UInt8Image], weights: npt.NDArray[np.float32] | None) -> Float32Image:
    """The sub-exposures ``images`` averaged with per-row ``weights`` ``(rows, len(images))`` (one image: itself)."""
    if weights is None or len(images) == 1:
        return images[0].astype(np.float32)
    combined = np.zeros(images[0].shape, np.float32)
    for k, image in enumerate(images):
        combined += image.astype(np.float32) * weights[:, k : k + 1]
    return combined


def _union(regions: list[Region | None]) -> Region | None:
    """The bounding rectangle of ``regions`` (empty ones ignored); None if any is None (unbounded)."""
    if any(region is None for region in regions):
        return None
    filled = [r for r in regions if r is not None and r[2] > r[0] and r[3] > r[1]]
    if not filled:
        return (0, 0, 0, 0)
    return min(r[0] for r in filled), min(r[1] for r in filled), max(r[2] for r in filled), max(r[3] for r in filled)


def _thumbnail(image: Float32Image) -> Float32Image:
    return np.asarray(cv2.resize(image, _THUMBNAIL, interpolation=cv2.INTER_AREA), np.float32)
