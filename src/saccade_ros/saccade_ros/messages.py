"""Decoded messages to numpy: ``sensor_msgs/Image`` and ``sensor_msgs/CompressedImage`` pixels, stamps, joint
states, ``saccade_interfaces/Saccade`` records.

The one image decoder of the project (the live head, the observer, bags), the one place where
joint angles in messages become degrees and the reading half of the Saccade message <-> record
conversion (the writing half: :mod:`saccade_ros.saccade_msg_ros`).

The inputs are any objects with the messages' attributes: rclpy's messages (the learner node's
``observe`` mode), ``mcap-ros2-support`` dynamic messages (:meth:`saccade_bag.reader.BagReader.decode`)
and rosbags' all qualify. Images come out as the learner takes them: ``(h, w)`` ``uint8`` for grey
images, ``(h, w, 3)`` ``uint8`` BGR for colour ones. Angles in radians (ROS) go to degrees (core)
here. Pure: no ROS imports.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.pixels import to_centred
from saccade_core.saccade_record import KIND_CENTER, KIND_EXPLORE, SaccadeRecord
from saccade_core.units import degrees, radians
from saccade_core.validation import finite_number

__all__ = [
    "IMAGE_ENCODINGS",
    "IMAGE_TYPES",
    "JointCommand",
    "SaccadeMessage",
    "cdr_header_stamp",
    "command_deg",
    "command_target_deg",
    "image_from_message",
    "joint_positions_deg",
    "pan_tilt_deg",
    "pan_tilt_rad",
    "saccade_from_message",
    "saccade_states_deg",
    "stamp_seconds",
]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
# encoding -> (bytes per sample, samples per pixel, OpenCV conversion to mono or BGR); the Bayer names follow
# cv_bridge (ROS' bayer_rggb8 is OpenCV's BayerBG layout)
_RAW = {
    "mono8": (1, 1, None),
    "8UC1": (1, 1, None),
    "bgr8": (1, 3, None),
    "rgb8": (1, 3, cv2.COLOR_RGB2BGR),
    "bgra8": (1, 4, cv2.COLOR_BGRA2BGR),
    "rgba8": (1, 4, cv2.COLOR_RGBA2BGR),
    "8UC3": (1, 3, None),
    "mono16": (2, 1, None),
    "16UC1": (2, 1, None),
    "yuv422": (1, 2, cv2.COLOR_YUV2BGR_UYVY),
    "uyvy": (1, 2, cv2.COLOR_YUV2BGR_UYVY),
    "yuv422_yuy2": (1, 2, cv2.COLOR_YUV2BGR_YUY2),
    "yuyv": (1, 2, cv2.COLOR_YUV2BGR_YUY2),
    "bayer_rggb8": (1, 1, cv2.COLOR_BayerBG2BGR),
    "bayer_bggr8": (1, 1, cv2.COLOR_BayerRG2BGR),
    "bayer_gbrg8": (1, 1, cv2.COLOR_BayerGR2BGR),
    "bayer_grbg8": (1, 1, cv2.COLOR_BayerGB2BGR),
}
IMAGE_ENCODINGS = tuple(sorted(_RAW))


@dataclass(frozen=True)
class JointCommand:
    """What a ``ptu/cmd`` message asks for: targets in degrees, speeds in deg/s (``None``: the joint, or its speed,
    left out; a speed of 0: the unit's current speed). Every value given is finite."""

    pan: float | None
    tilt: float | None
    pan_speed: float | None = None
    tilt_speed: float | None = None


def pan_tilt_deg(pan_tilt_rad: npt.ArrayLike) -> tuple[float, float]:
    """``(pan, tilt)`` radians (messages, REP 103) as degrees (the core)."""
    pan, tilt = np.asarray(pan_tilt_rad, dtype=np.float64).reshape(2).tolist()
    return degrees(pan), degrees(tilt)


def pan_tilt_rad(pan_tilt_deg: npt.ArrayLike) -> tuple[float, float]:
    """``(pan, tilt)`` degrees (the core) as radians (messages)."""
    pan, tilt = np.asarray(pan_tilt_deg, dtype=np.float64).reshape(2).tolist()
    return radians(pan), radians(tilt)


def stamp_seconds(stamp: Any) -> float:
    """A ``builtin_interfaces/Time`` as seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def image_from_message(msg: Any, msg_type: str) -> npt.NDArray[np.uint8]:
    """The 8-bit pixels (mono, or BGR) of a decoded ``Image`` or ``CompressedImage`` (PNG, JPEG, ...) message.

    ``Image`` encodings: :data:`IMAGE_ENCODINGS` (mono8/16, bgr8, rgb8, bgra8, rgba8, yuv422 (UYVY) and
    YUYV, the four Bayer patterns); 16-bit samples keep their high byte, colour arrives as BGR.
    Raises ``ValueError`` naming the encoding, size or format that cannot be used.
    """
    if msg_type == "sensor_msgs/msg/CompressedImage":
        array = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_UNCHANGED)
        if array is None:
            raise ValueError(f"cannot decode a compressed image of format {msg.format!r} ({len(msg.data)} bytes)")
        if array.dtype != np.uint8:
            raise ValueError(f"compressed image of format {msg.format!r} decodes to {array.dtype}, need 8-bit")
        if array.ndim == 3 and array.shape[2] == 4:
            array = cv2.cvtColor(array, cv2.COLOR_BGRA2BGR)
        if array.ndim == 3 and array.shape[2] == 1:
            array = array[:, :, 0]
        return np.ascontiguousarray(array, dtype=np.uint8)
    if msg_type != "sensor_msgs/msg/Image":
        raise ValueError(f"not an image message type: {msg_type!r} (expected one of {IMAGE_TYPES})")
    encoding = str(msg.encoding)
    if encoding not in _RAW:
        raise ValueError(f"image encoding {encoding!r} is not supported (8-bit encodings: {sorted(_RAW)})")
    size, channels, conversion = _RAW[encoding]
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if width <= 0 or height <= 0:
        raise ValueError(f"{encoding} image of {width}x{height} pixels: nothing to use")
    row = width * channels * size
    data = np.frombuffer(bytes(msg.data), np.uint8)
    if step < row or data.size < step * height:
        raise ValueError(f"{encoding} image {width}x{height}: step {step} and {data.size} data bytes do not hold the pixels")
    pixels = data[: step * height].reshape(height, step)[:, :row]
    if size == 2:  # 16-bit samples: their high byte
        wide = np.ascontiguousarray(pixels).view(">u2" if int(getattr(msg, "is_bigendian", 0)) else "<u2")
        pixels = (wide >> 8).astype(np.uint8)
    image = pixels.reshape(height, width) if channels == 1 else pixels.reshape(height, width, channels)
    if conversion is not None:
        image = np.asarray(cv2.cvtColor(image, conversion), dtype=np.uint8)
    return np.ascontiguousarray(image, dtype=np.uint8)


def joint_positions_deg(msg: Any, joint_names: Sequence[str]) -> tuple[float, float] | None:
    """``(pan, tilt)`` degrees of a decoded ``JointState`` (matched by name; by order when it has no names).

    ``None`` when the message does not hold both joints finite (e.g. another joint group on the same topic).
    """
    names = list(msg.name)
    positions = [float(p) for p in msg.position]
    if names:
        index = {n: k for k, n in enumerate(names)}
        values = [positions[index[j]] if j in index and index[j] < len(positions) else math.nan for j in joint_names]
    else:
        values = positions[:2] if len(positions) >= 2 else [math.nan, math.nan]
    if not all(math.isfinite(v) for v in values):
        return None
    return pan_tilt_deg(values)


def command_deg(msg: Any, joint_names: Sequence[str]) -> JointCommand:
    """What a ``ptu/cmd`` message (``sensor_msgs/JointState``, rclpy's or a bag's decoded one) asks for.

    The rules: with ``name`` set, the names are distinct and among ``joint_names`` (another joint
    group on the topic is refused, not half-read), positions (and velocities, if any) are matched
    to them by name, and a joint left out keeps its position; without names, ``position`` is
    ``[pan, tilt]``. ``velocity`` is empty or one speed per position (0: the unit's current speed).
    Every position and velocity is finite. ``ValueError`` naming the problem and the value otherwise.
    """
    pan_name, tilt_name = joint_names
    positions, velocities, names = [float(p) for p in msg.position], [float(v) for v in msg.velocity], list(msg.name)
    if names:
        unknown = [n for n in names if n not in (pan_name, tilt_name)]
        if unknown or len(set(names)) != len(names):
            raise ValueError(f"joint names {names!r} must be distinct and among {[pan_name, tilt_name]!r}")
        if len(positions) != len(names):
            raise ValueError(f"{len(names)} joint names but {len(positions)} positions")
    else:
        if len(positions) != 2:
            raise ValueError(f"without joint names position must be [pan, tilt] (2 values), got {len(positions)}")
        names = [pan_name, tilt_name]
    if velocities and len(velocities) != len(positions):
        raise ValueError(f"velocity must be empty or have one value per position ({len(positions)}), got {len(velocities)}")
    for what, values in (("position (rad)", positions), ("velocity (rad/s)", velocities)):
        for name, value in zip(names, values, strict=False):
            finite_number(f"{name} {what}", value)
    target = dict(zip(names, (degrees(p) for p in positions), strict=True))
    speed = dict(zip(names, (degrees(v) for v in velocities), strict=False)) if velocities else {}
    return JointCommand(target.get(pan_name), target.get(tilt_name), speed.get(pan_name), speed.get(tilt_name))


def command_target_deg(msg: Any, joint_names: Sequence[str]) -> tuple[float, float]:
    """The targets of a ``ptu/cmd`` message read by :func:`command_deg`: ``(pan, tilt)`` degrees, NaN for a joint left out."""
    command = command_deg(msg, joint_names)
    return (math.nan if command.pan is None else command.pan), (math.nan if command.tilt is None else command.tilt)


def cdr_header_stamp(raw: bytes) -> tuple[int, int]:
    """``(sec, nanosec)`` of the ``std_msgs/Header`` that begins a serialised (CDR) message.

    For ``raw=True`` subscriptions of stamped messages (``sensor_msgs/Image``, ``CameraInfo``, ...):
    pairing by stamp without deserialising the 300 kB of pixels that follow the header. The first
    four bytes are the CDR encapsulation (byte 1: 0 big-endian, 1 little-endian); the stamp's int32
    seconds and uint32 nanoseconds follow at offset 4.
    """
    if len(raw) < 12:
        raise ValueError(f"a serialised stamped message needs at least 12 bytes, got {len(raw)}")
    if raw[1] not in (0, 1):
        raise ValueError(f"unknown CDR encapsulation {bytes(raw[:2]).hex()} (expected 0000 or 0001)")
    sec, nanosec = struct.unpack_from("<iI" if raw[1] == 1 else ">iI", raw, 4)
    return int(sec), int(nanosec)


_VECTOR_FIELDS = ("left_before_x", "left_before_y", "right_before_x", "right_before_y", "left_after_x", "left_after_y", "right_after_x", "right_after_y")


@dataclass(frozen=True)
class SaccadeMessage:
    """What a ``saccade_interfaces/Saccade`` message says, in the core's units (degrees, centred pixels, seconds).

    ``record.points`` holds the motion vectors observed on both sides of the move (those whose ``after``
    is NaN, and all of them when no image size was given, are left out; ``n_vectors`` counts every
    vector of the message). Stamps are NaN where the message has a zero stamp (unknown).
    """

    record: SaccadeRecord  # its stamp is end_stamp
    start_stamp: float
    end_stamp: float
    command_stamp: float  # header.stamp: when the move was commanded
    predicted_error: float  # px, NaN for exploration
    achieved_error: float  # px, NaN when not measured
    success: bool
    message: str
    n_vectors: int
    frame_id: str


def _known_stamp(stamp: Any) -> float:
    seconds = stamp_seconds(stamp)
    return seconds if seconds > 0 else math.nan


def saccade_states_deg(msg: Any) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    """``(start, target, reached)`` ``(pan, tilt)`` degrees of a ``Saccade`` or ``CentringSaccade`` message (radians)."""
    return (pan_tilt_deg((msg.start_pan, msg.start_tilt)), pan_tilt_deg((msg.target_pan, msg.target_tilt)), pan_tilt_deg((msg.reached_pan, msg.reached_tilt)))


def saccade_from_message(msg: Any, image_size: tuple[int, int] | None = None) -> SaccadeMessage:
    """The :class:`SaccadeMessage` of a decoded ``saccade_interfaces/Saccade`` (rclpy, mcap or rosbags message).

    The inverse of :func:`saccade_ros.saccade_msg_ros.saccade_msg`. ``image_size`` ``(width, height)`` of
    the images the vectors were measured in converts them to centred pixels; without it the record
    has no points. Raises ``ValueError`` naming the field for an unknown kind or a non-finite state.
    """
    kind = int(msg.kind)
    if kind not in (KIND_EXPLORE, KIND_CENTER):
        raise ValueError(f"Saccade message kind {kind} is neither KIND_EXPLORE (0) nor KIND_CENTER (1)")
    start, target, reached = saccade_states_deg(msg)
    vectors = list(msg.motion_vectors)
    points = np.empty((0, 8))
    if image_size is not None and vectors:
        raw = np.array([[float(getattr(v, name)) for name in _VECTOR_FIELDS] for v in vectors], dtype=np.float64)
        raw = raw[np.all(np.isfinite(raw), axis=1)]
        points = to_centred(raw.reshape(-1, 4, 2), image_size).reshape(-1, 8)
    end_stamp = _known_stamp(msg.end_stamp)
    rejected = int(getattr(msg, "rejected_vectors", 0))  # absent in bags recorded before the field existed
    record = SaccadeRecord(
        start=np.array(start), end=np.array(reached), target=np.array(target), points=points, stamp=end_stamp, kind=kind, n_rejected=rejected
    )
    return SaccadeMessage(
        record=record,
        start_stamp=_known_stamp(msg.start_stamp),
        end_stamp=end_stamp,
        command_stamp=_known_stamp(msg.header.stamp),
        predicted_error=float(msg.predicted_error),
        achieved_error=float(msg.achieved_error),
        success=bool(msg.success),
        message=str(msg.message),
        n_vectors=len(vectors),
        frame_id=str(msg.header.frame_id),
    )
