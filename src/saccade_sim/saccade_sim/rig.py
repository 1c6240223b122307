"""The stereo pan-tilt rig: PTU model, camera mounting and intrinsics, imaging parameters; kinematics.

Frames (REP 103, metres): the **base** frame has its origin on the pan axis at the unit's mounting
plate, x forward, y left, z up; the **pan** frame turns with the pan axis (``Rz(pan)``, positive pan
turns the cameras left, counter-clockwise seen from above); the **tilt** frame has its origin on the
tilt axis at ``tilt_axis_m`` in the pan frame and turns with the tilt axis (``Ry(-tilt)``, positive
tilt turns the cameras up). Each camera's optical centre sits at ``position_m`` in the tilt frame,
i.e. *off* both rotation axes, which is what makes near and far points move differently (parallax).
Camera frames are OpenCV's (x right, y down, z along the optical axis). ``head_fixed:`` lists parts
fixed to the tilt platform that the cameras see (:mod:`saccade_sim.head_fixed`); they appear only in
a world with the ``head_fixed`` phenomenon (:mod:`saccade_sim.world`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from saccade_core.head import HeadLimits

from .camera import Intrinsics
from .config_io import (
    ConfigError,
    get_float,
    get_mapping,
    get_str,
    get_vector,
    load_yaml_mapping,
    reject_unknown,
    resolve_config,
)
from .head_fixed import head_fixed_from_list
from .motion import move_duration
from .surfaces import Rectangle
from .transforms import FLU_FROM_OPENCV, Pose, rot_x, rot_y, rot_z

__all__ = ["CameraSpec", "ImagingSpec", "PtuSpec", "Rig", "load_rig"]


@dataclass(frozen=True)
class PtuSpec:
    """A pan-tilt unit like the PTU-D46: limits, step size, speed and acceleration (degrees, seconds)."""

    pan_min_deg: float
    pan_max_deg: float
    tilt_min_deg: float
    tilt_max_deg: float
    resolution_deg: float  # degrees per position step, both axes
    max_speed_deg_s: float
    acceleration_deg_s2: float
    settle_time_s: float = 0.0  # added to every non-zero move
    base_speed_deg_s: float = 0.0  # start/stop speed reached at once (stepper base rate)

    @property
    def limits(self) -> HeadLimits:
        """The limits as the algorithms see them."""
        return HeadLimits(self.pan_min_deg, self.pan_max_deg, self.tilt_min_deg, self.tilt_max_deg, self.resolution_deg)

    @property
    def pan_limit_steps(self) -> tuple[int, int]:
        """The reachable pan positions ``(min, max)`` in steps (within the limits in degrees)."""
        return math.ceil(self.pan_min_deg / self.resolution_deg - 1e-9), math.floor(self.pan_max_deg / self.resolution_deg + 1e-9)

    @property
    def tilt_limit_steps(self) -> tuple[int, int]:
        """The reachable tilt positions ``(min, max)`` in steps (within the limits in degrees)."""
        return math.ceil(self.tilt_min_deg / self.resolution_deg - 1e-9), math.floor(self.tilt_max_deg / self.resolution_deg + 1e-9)

    def to_steps(self, pan: float, tilt: float) -> tuple[int, int]:
        """The nearest reachable positions (steps) for ``(pan, tilt)`` degrees, clamped to the limits."""
        pan_lo, pan_hi = self.pan_limit_steps
        tilt_lo, tilt_hi = self.tilt_limit_steps
        pan_steps = min(max(round(pan / self.resolution_deg), pan_lo), pan_hi)
        tilt_steps = min(max(round(tilt / self.resolution_deg), tilt_lo), tilt_hi)
        return int(pan_steps), int(tilt_steps)

    def from_steps(self, pan_steps: int, tilt_steps: int) -> tuple[float, float]:
        """Degrees of the positions ``(pan_steps, tilt_steps)``."""
        return pan_steps * self.resolution_deg, tilt_steps * self.resolution_deg

    def quantise(self, pan: float, tilt: float) -> tuple[float, float]:
        """``(pan, tilt)`` degrees rounded to the nearest reachable step, as the real unit does."""
        return self.from_steps(*self.to_steps(pan, tilt))

    def move_duration(self, start: tuple[float, float], target: tuple[float, float]) -> float:
        """Seconds from ``start`` to ``target`` (degrees), both axes moving at once (trapezoidal
        profiles, :func:`saccade_sim.motion.move_duration`), plus settling."""
        speed, accel, base = self.max_speed_deg_s, self.acceleration_deg_s2, self.base_speed_deg_s
        pan_time = move_duration(target[0] - start[0], speed, accel, base)
        tilt_time = move_duration(target[1] - start[1], speed, accel, base)
        moving = max(pan_time, tilt_time)
        return moving + self.settle_time_s if moving > 0.0 else 0.0


@dataclass(frozen=True)
class CameraSpec:
    """One camera: intrinsics, and its mounting on the tilt platform."""

    name: str
    intrinsics: Intrinsics
    position_m: tuple[float, float, float]  # optical centre in the tilt frame (x fwd, y left, z up)
    roll_deg: float = 0.0  # right-handed about the forward axis
    pitch_deg: float = 0.0  # positive looks up
    yaw_deg: float = 0.0  # positive looks left

    def mount_pose(self) -> Pose:
        """Tilt-frame pose of the camera frame (OpenCV axes)."""
        rotation = rot_z(self.yaw_deg) @ rot_y(-self.pitch_deg) @ rot_x(self.roll_deg) @ FLU_FROM_OPENCV
        return Pose(rotation, np.array(self.position_m, dtype=np.float64))


@dataclass(frozen=True)
class ImagingSpec:
    """Optics and sensor effects applied after the geometric rendering."""

    blur_sigma_px: float = 0.6  # Gaussian point-spread function, pixels
    read_noise_dn: float = 1.5  # standard deviation of additive noise, 8-bit grey levels
    shot_noise_gain: float = 0.015  # signal-dependent noise variance per grey level (DN^2 / DN)
    frame_rate_hz: float = 30.0  # capture period of the simulated cameras
    background_dn: float = 40.0  # grey level where no surface is hit


@dataclass(frozen=True)
class Rig:
    """A stereo pair on a pan-tilt unit, with its forward kinematics."""

    name: str
    ptu: PtuSpec
    tilt_axis_m: tuple[float, float, float]  # tilt axis origin in the pan frame (x fwd, y left, z up)
    cameras: tuple[CameraSpec, CameraSpec]  # (left, right)
    imaging: ImagingSpec
    head_fixed: tuple[Rectangle, ...] = ()  # parts fixed to the tilt platform, tilt frame (shown only in a world with head_fixed)

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of both cameras, pixels."""
        return self.cameras[0].intrinsics.image_size

    @property
    def baseline_m(self) -> float:
        """Distance between the optical centres, metres."""
        return float(np.linalg.norm(np.subtract(self.cameras[0].position_m, self.cameras[1].position_m)))

    def tilt_pose(self, pan: float, tilt: float) -> Pose:
        """Base-frame pose of the tilt frame at ``(pan, tilt)`` degrees."""
        return Pose.from_rotation(rot_z(pan)) @ Pose(rot_y(-tilt), np.array(self.tilt_axis_m, dtype=np.float64))

    def camera_pose(self, camera: int, pan: float, tilt: float, base_pose: Pose | None = None) -> Pose:
        """World (or base, if ``base_pose`` is None) pose of camera ``camera`` (0 left, 1 right).

        ``x_world = pose.rotation @ x_camera + pose.translation``; camera axes are OpenCV's.
        """
        if camera not in (0, 1):
            raise ValueError(f"camera must be 0 (left) or 1 (right), got {camera!r}")
        pose = self.tilt_pose(pan, tilt) @ self.cameras[camera].mount_pose()
        return pose if base_pose is None else base_pose @ pose

    def camera_poses(self, pan: float, tilt: float, base_pose: Pose | None = None) -> tuple[Pose, Pose]:
        """``(left, right)`` camera poses at ``(pan, tilt)`` degrees (see :meth:`camera_pose`)."""
        return self.camera_pose(0, pan, tilt, base_pose), self.camera_pose(1, pan, tilt, base_pose)

    @staticmethod
    def from_yaml(path: str | Path) -> Rig:
        """Load and validate a rig file (see ``config/rigs/bumblebee_ptu_d46.yaml``)."""
        path = Path(path)
        try:
            return Rig.from_dict(load_yaml_mapping(path))
        except ConfigError as error:
            raise ConfigError(f"rig {str(path)!r}: {error}") from error

    @staticmethod
    def from_dict(data: dict[str, Any]) -> Rig:
        """Build and validate a rig from the mapping of a rig file."""
        reject_unknown(data, ("name", "image_size", "ptu", "tilt_axis_m", "cameras", "imaging", "head_fixed"))
        width, height = get_vector(data, "image_size", 2, positive=True)
        if width != int(width) or height != int(height):
            raise ConfigError(f"key 'image_size': expected integers, got {data['image_size']!r}")
        cameras_data = get_mapping(data, "cameras")
        reject_unknown(cameras_data, ("left", "right"), "cameras")
        left = _camera_from_dict(cameras_data, "left", (int(width), int(height)))
        right = _camera_from_dict(cameras_data, "right", (int(width), int(height)))
        name = get_str(data, "name")
        rig = Rig(
            name=name,
            ptu=_ptu_from_dict(get_mapping(data, "ptu")),
            tilt_axis_m=get_vector(data, "tilt_axis_m", 3),  # type: ignore[arg-type]
            cameras=(left, right),
            imaging=_imaging_from_dict(get_mapping(data, "imaging", default={})),
            head_fixed=head_fixed_from_list(data.get("head_fixed", []), name),
        )
        if rig.baseline_m < 1e-3:
            raise ConfigError(f"cameras: baseline {rig.baseline_m:.4g} m is not a stereo pair")
        return rig


def load_rig(name_or_path: str | Path = "bumblebee_ptu_d46") -> Rig:
    """A rig by file path or by name in ``config/rigs`` (e.g. ``"bumblebee_ptu_d46"``)."""
    return Rig.from_yaml(resolve_config(name_or_path, "rigs"))


def _ptu_from_dict(data: dict[str, Any]) -> PtuSpec:
    allowed = ("pan_limits_deg", "tilt_limits_deg", "resolution_deg", "max_speed_deg_s", "acceleration_deg_s2", "settle_time_s", "base_speed_deg_s")
    reject_unknown(data, allowed, "ptu")
    pan = get_vector(data, "pan_limits_deg", 2, "ptu")
    tilt = get_vector(data, "tilt_limits_deg", 2, "ptu")
    for key, (low, high) in (("pan_limits_deg", pan), ("tilt_limits_deg", tilt)):
        if not -180.0 <= low < high <= 180.0:
            raise ConfigError(f"key 'ptu.{key}': need -180 <= min < max <= 180, got {[low, high]!r}")
    return PtuSpec(
        pan_min_deg=pan[0],
        pan_max_deg=pan[1],
        tilt_min_deg=tilt[0],
        tilt_max_deg=tilt[1],
        resolution_deg=get_float(data, "resolution_deg", "ptu", minimum=0.0, maximum=5.0, strict_minimum=True),
        max_speed_deg_s=get_float(data, "max_speed_deg_s", "ptu", minimum=0.0, strict_minimum=True),
        acceleration_deg_s2=get_float(data, "acceleration_deg_s2", "ptu", minimum=0.0, strict_minimum=True),
        settle_time_s=get_float(data, "settle_time_s", "ptu", 0.0, minimum=0.0),
        base_speed_deg_s=get_float(data, "base_speed_deg_s", "ptu", 0.0, minimum=0.0),
    )


def _camera_from_dict(cameras: dict[str, Any], side: str, size: tuple[int, int]) -> CameraSpec:
    prefix = f"cameras.{side}"
    data = get_mapping(cameras, side, "cameras")
    reject_unknown(data, ("position_m", "rotation_deg", "focal_px", "principal_point_px", "distortion"), prefix)
    fx, fy = get_vector(data, "focal_px", 2, prefix, positive=True)
    cx, cy = get_vector(data, "principal_point_px", 2, prefix)
    width, height = size
    if not (0.0 < cx < width - 1 and 0.0 < cy < height - 1):
        raise ConfigError(f"key '{prefix}.principal_point_px': must lie inside the {width}x{height} image, got {[cx, cy]!r}")
    distortion = get_vector(data, "distortion", 5, prefix, default=[0.0, 0.0, 0.0, 0.0, 0.0])
    rotation = get_mapping(data, "rotation_deg", prefix, default={})
    reject_unknown(rotation, ("roll", "pitch", "yaw"), f"{prefix}.rotation_deg")
    intrinsics = Intrinsics(width, height, fx, fy, cx, cy, distortion)  # type: ignore[arg-type]
    try:
        intrinsics.check_invertible()
    except ValueError as error:
        raise ConfigError(f"key '{prefix}.distortion': {error}") from error
    return CameraSpec(
        name=side,
        intrinsics=intrinsics,
        position_m=get_vector(data, "position_m", 3, prefix),  # type: ignore[arg-type]
        roll_deg=get_float(rotation, "roll", f"{prefix}.rotation_deg", 0.0, minimum=-45.0, maximum=45.0),
        pitch_deg=get_float(rotation, "pitch", f"{prefix}.rotation_deg", 0.0, minimum=-45.0, maximum=45.0),
        yaw_deg=get_float(rotation, "yaw", f"{prefix}.rotation_deg", 0.0, minimum=-45.0, maximum=45.0),
    )


def _imaging_from_dict(data: dict[str, Any]) -> ImagingSpec:
    defaults = ImagingSpec()
    allowed = ("blur_sigma_px", "read_noise_dn", "shot_noise_gain", "frame_rate_hz", "background_dn")
    reject_unknown(data, allowed, "imaging")
    return ImagingSpec(
        blur_sigma_px=get_float(data, "blur_sigma_px", "imaging", defaults.blur_sigma_px, minimum=0.0, maximum=10.0),
        read_noise_dn=get_float(data, "read_noise_dn", "imaging", defaults.read_noise_dn, minimum=0.0, maximum=64.0),
        shot_noise_gain=get_float(data, "shot_noise_gain", "imaging", defaults.shot_noise_gain, minimum=0.0, maximum=4.0),
        frame_rate_hz=get_float(data, "frame_rate_hz", "imaging", defaults.frame_rate_hz, minimum=0.0, strict_minimum=True),
        background_dn=get_float(data, "background_dn", "imaging", defaults.background_dn, minimum=0.0, maximum=255.0),
    )
