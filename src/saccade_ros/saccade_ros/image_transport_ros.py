"""Publishing a camera's images raw and compressed, and the capture trigger: what a slow link between robot and workstation needs.

:class:`CameraPublisher` publishes each image of one camera the way ``image_transport`` does:
``sensor_msgs/Image`` on ``<topic>`` and ``sensor_msgs/CompressedImage`` on ``<topic>/compressed``,
each only while something subscribes to it (DDS sends a message only to matched readers, and an
image nobody wants is not encoded). Compression: ``png`` (lossless; the sensor noise of a real or
simulated camera leaves about 1.6x) or ``jpeg`` (lossy, about 4x at quality 90); the
``format`` field follows ``compressed_image_transport`` (``"mono8; png compressed mono8"``).

The capture trigger: a camera node that supports it subscribes :data:`TRIGGER_TOPIC`
(``std_msgs/Header``: the stamp is when the client asked) and exposes a pair when one arrives
(:data:`CAPTURE_MODES`: ``stream`` free-running only, ``on_request`` only when asked,
``stream_and_request`` both). With ``on_request`` a link carries one pair per capture instead of
the whole stream.
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CompressedImage, Image

from saccade_ros.images_ros import image_to_msg

__all__ = [
    "CAPTURE_MODES",
    "CAPTURE_MODE_HELP",
    "COMPRESSED_FORMATS",
    "TRIGGER_QOS",
    "TRIGGER_TOPIC",
    "CameraPublisher",
    "compress",
]

COMPRESSED_FORMATS = ("png", "jpeg")
CAPTURE_MODES = ("stream", "on_request", "stream_and_request")
CAPTURE_MODE_HELP = (
    "'stream': pairs at rate_hz; 'on_request': a pair only for each message on stereo/trigger (std_msgs/Header), "
    "exposed when it arrives: one pair per capture crosses a slow link instead of the stream; "
    "'stream_and_request': both"
)
TRIGGER_TOPIC = "stereo/trigger"
TRIGGER_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)  # latest wins; a lost one is sent again


def compress(image: npt.NDArray[np.uint8], encoding: str, compressed_format: str, jpeg_quality: int = 90) -> tuple[bytes, str]:
    """``(bytes, format)`` of ``image`` (channel order of ``encoding``) as PNG or JPEG; ``format`` as image_transport writes it."""
    if compressed_format not in COMPRESSED_FORMATS:
        raise ValueError(f"compressed format must be one of {COMPRESSED_FORMATS}, got {compressed_format!r}")
    if not 1 <= int(jpeg_quality) <= 100:
        raise ValueError(f"jpeg_quality must be in [1, 100], got {jpeg_quality!r}")
    pixels = image[:, :, ::-1] if encoding == "rgb8" else image  # OpenCV writes BGR
    if compressed_format == "png":
        ok, data = cv2.imencode(".png", pixels, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    else:
        ok, data = cv2.imencode(".jpg", pixels, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    if not ok:
        raise ValueError(f"OpenCV could not encode a {image.shape} {encoding} image as {compressed_format}")
    stored = "bgr8" if encoding == "rgb8" else encoding
    return data.tobytes(), f"{encoding}; {compressed_format} compressed {stored}"


class CameraPublisher:
    """One camera's ``Image`` on ``topic`` and ``CompressedImage`` on ``topic/compressed``, each only when subscribed.

    ``always``: publish the raw topic even without subscribers (a node rendering for its own sake).
    """

    def __init__(self, node: Node, topic: str, qos: QoSProfile, *, compressed_format: str = "png", jpeg_quality: int = 90, always: bool = False) -> None:
        compress(np.zeros((2, 2), np.uint8), "mono8", compressed_format, jpeg_quality)  # validates both, naming the value
        self.topic = topic
        self.compressed_format = compressed_format
        self.jpeg_quality = int(jpeg_quality)
        self.always = always
        self._raw = node.create_publisher(Image, topic, qos)
        self._compressed = node.create_publisher(CompressedImage, f"{topic}/compressed", qos)

    @property
    def wanted(self) -> bool:
        """Does anything subscribe to either topic (or ``always``)?"""
        return self.always or self._raw.get_subscription_count() > 0 or self._compressed.get_subscription_count() > 0

    def publish(self, image: npt.NDArray[np.uint8], encoding: str, stamp: Time, frame_id: str) -> None:
        """Publish ``image`` (``mono8``/``bgr8``/``rgb8``) on the topics that have subscribers."""
        if self.always or self._raw.get_subscription_count() > 0:
            self._raw.publish(image_to_msg(image, encoding, stamp, frame_id))
        if self._compressed.get_subscription_count() > 0:
            data, fmt = compress(image, encoding, self.compressed_format, self.jpeg_quality)
            msg = CompressedImage(format=fmt, data=data)
            msg.header.stamp = stamp
            msg.header.frame_id = frame_id
            self._compressed.publish(msg)
