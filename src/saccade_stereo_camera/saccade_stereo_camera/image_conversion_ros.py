"""``sensor_msgs/Image`` <-> numpy for ``mono8``, ``bgr8`` and ``rgb8`` (no cv_bridge: it is not available).

:func:`image_to_msg` copies a ``uint8`` array (``(h, w)`` for ``mono8``, ``(h, w, 3)`` for the
colour encodings) into a message with a tight row ``step``; :func:`msg_to_image` returns an array
view of the message's data (honouring a padded ``step``), optionally converted to another of the
three encodings. Errors quote the offending encoding, shape or size.
"""

from __future__ import annotations

import struct

import numpy as np
import numpy.typing as npt
from builtin_interfaces.msg import Time
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Image

__all__ = [
    "ENCODINGS",
    "IMAGE_RELIABILITY",
    "IMAGE_RELIABILITY_HELP",
    "cdr_header_stamp",
    "image_publisher_qos",
    "image_to_msg",
    "msg_to_image",
]

IMAGE_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
IMAGE_RELIABILITY_HELP = (
    "QoS reliability of the image publishers: 'reliable' (default: serves best-effort sensor-data subscribers "
    "too, and a reliable subscriber gets every pair) or 'best_effort' (fragmented 640x480 images from a "
    "best-effort writer were lost in a third of the pairs under load)"
)

ENCODINGS = {"mono8": 1, "bgr8": 3, "rgb8": 3}


def _channels(encoding: str) -> int:
    try:
        return ENCODINGS[encoding]
    except KeyError:
        raise ValueError(f"unsupported image encoding {encoding!r}; supported: {sorted(ENCODINGS)}") from None


def image_publisher_qos(reliability: str = "reliable") -> QoSProfile:
    """Sensor-data QoS (keep last 5, volatile) for image publishers, with the reliability asked for.

    A reliable writer matches best-effort (sensor-data) subscribers as well as reliable ones; with
    Fast DDS, best-effort delivery of large fragmented images drops many of them when the
    processes are busy (measured: the left image of a pair lost in about a third of the pairs),
    while reliable-to-reliable delivery loses none.
    """
    try:
        policy = IMAGE_RELIABILITY[reliability]
    except KeyError:
        raise ValueError(f"image_reliability must be one of {sorted(IMAGE_RELIABILITY)}, got {reliability!r}") from None
    profile = qos_profile_sensor_data
    return QoSProfile(history=profile.history, depth=profile.depth, reliability=policy, durability=profile.durability)


def image_to_msg(image: npt.NDArray[np.uint8], encoding: str, stamp: Time | None = None, frame_id: str = "") -> Image:
    """A ``sensor_msgs/Image`` holding a copy of ``image`` in ``encoding`` (``mono8``, ``bgr8``, ``rgb8``).

    The array's channel order must already be the encoding's (no conversion here).
    """
    channels = _channels(encoding)
    array = np.asarray(image)
    if array.dtype != np.uint8:
        raise ValueError(f"{encoding} needs a uint8 array, got {array.dtype}")
    shape_ok = array.ndim == 2 if channels == 1 else (array.ndim == 3 and array.shape[2] == channels)
    if channels == 1 and array.ndim == 3 and array.shape[2] == 1:
        array, shape_ok = array[:, :, 0], True
    if not shape_ok:
        want = "(h, w)" if channels == 1 else f"(h, w, {channels})"
        raise ValueError(f"{encoding} needs an array of shape {want}, got {array.shape}")
    msg = Image()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(array.shape[0]), int(array.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = msg.width * channels
    msg.data = np.ascontiguousarray(array).tobytes()
    return msg


def msg_to_image(msg: Image, encoding: str | None = None) -> npt.NDArray[np.uint8]:
    """The image of ``msg`` as a ``uint8`` array, converted to ``encoding`` if given.

    Conversions: among ``mono8``, ``bgr8``, ``rgb8`` (colour to grey with ITU-R 601 weights, as
    OpenCV does; grey to colour by replication). A view of ``msg.data`` when no conversion is needed.
    """
    channels = _channels(msg.encoding)
    target = msg.encoding if encoding is None else encoding
    _channels(target)
    row = msg.width * channels
    if msg.step < row:
        raise ValueError(f"image step {msg.step} is shorter than a row of {msg.width} x {channels} bytes")
    data = np.frombuffer(msg.data, dtype=np.uint8) if not isinstance(msg.data, np.ndarray) else msg.data.view(np.uint8)
    if data.size < msg.step * msg.height:
        raise ValueError(f"image data holds {data.size} bytes, {msg.height} rows of step {msg.step} need {msg.step * msg.height}")
    rows = data[: msg.step * msg.height].reshape(msg.height, msg.step)[:, :row]
    image = rows.reshape(msg.height, msg.width) if channels == 1 else rows.reshape(msg.height, msg.width, channels)
    if target == msg.encoding:
        return image
    if target == "mono8":
        rgb = image[:, :, ::-1] if msg.encoding == "bgr8" else image
        grey = rgb.astype(np.float32) @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
        return np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    if msg.encoding == "mono8":
        return np.repeat(image[:, :, None], 3, axis=2)
    return np.ascontiguousarray(image[:, :, ::-1])  # bgr8 <-> rgb8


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
