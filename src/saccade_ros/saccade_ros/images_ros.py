"""numpy -> ``sensor_msgs/Image`` for ``mono8``, ``bgr8`` and ``rgb8`` (no cv_bridge: it is not available), and the image QoS.

:func:`image_to_msg` copies a ``uint8`` array (``(h, w)`` for ``mono8``, ``(h, w, 3)`` for the
colour encodings) into a message with a tight row ``step``; errors quote the offending encoding or
shape. The other way, every common encoding and ``CompressedImage``:
:func:`saccade_ros.messages.image_from_message`.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from builtin_interfaces.msg import Time
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Image

from saccade_core.head import StereoPair

__all__ = [
    "ENCODINGS",
    "IMAGE_RELIABILITY",
    "IMAGE_RELIABILITY_HELP",
    "image_publisher_qos",
    "image_to_msg",
    "pair_image_msg",
]

IMAGE_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
IMAGE_RELIABILITY_HELP = (
    "QoS reliability of the image publishers: 'reliable' (default: serves best-effort sensor-data subscribers "
    "too, and a reliable subscriber gets every pair) or 'best_effort' (images larger than a UDP datagram, fragmented, from a "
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


def pair_image_msg(image: npt.NDArray[np.uint8], encoding: str, pair: StereoPair, side: int = 0) -> Image:
    """:func:`image_to_msg` of a picture of ``pair``'s image ``side`` (0 left, 1 right), e.g. a debug drawing on it: stamped
    with that image's exact stamp and its camera's frame id, so that viewers and TF place it with the image it shows (a
    pair not received as messages: its stamp, no frame id)."""
    if pair.headers is None:
        seconds = max(float(pair.stamp), 0.0) if math.isfinite(pair.stamp) else 0.0
        return image_to_msg(image, encoding, Time(sec=int(seconds), nanosec=int((seconds % 1.0) * 1e9)), "")
    header = pair.headers[side]
    return image_to_msg(image, encoding, Time(sec=header.sec, nanosec=header.nanosec), header.frame_id)
