"""One image decoder for every common encoding, and the live head refusing what cannot be used (no crash)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image

from saccade_ros.head_ros import HeadError
from saccade_ros.messages import IMAGE_ENCODINGS, image_from_message
from saccade_ros.stereo_capture_ros import _mono

RNG = np.random.default_rng(3)
BGR = RNG.integers(0, 256, (24, 32, 3), dtype=np.uint8)


def _image(encoding: str, data: np.ndarray, *, bigendian: int = 0) -> Image:
    h, w = data.shape[:2]
    raw = np.ascontiguousarray(data).tobytes()
    return Image(height=h, width=w, encoding=encoding, is_bigendian=bigendian, step=len(raw) // h, data=raw)


def test_every_encoding_decodes_to_the_same_pixels() -> None:
    grey = cv2.cvtColor(BGR, cv2.COLOR_BGR2GRAY)
    assert np.array_equal(image_from_message(_image("rgb8", BGR[:, :, ::-1]), "sensor_msgs/msg/Image"), BGR)
    assert np.array_equal(image_from_message(_image("bgra8", cv2.cvtColor(BGR, cv2.COLOR_BGR2BGRA)), "sensor_msgs/msg/Image"), BGR)
    wide = grey.astype(np.uint16) * 256 + 77  # 16-bit samples keep their high byte, either byte order
    assert np.array_equal(image_from_message(_image("mono16", wide.astype("<u2")), "sensor_msgs/msg/Image"), grey)
    assert np.array_equal(image_from_message(_image("mono16", wide.astype(">u2"), bigendian=1), "sensor_msgs/msg/Image"), grey)
    uyvy = np.zeros((24, 32, 2), np.uint8)
    uyvy[:, :, 1] = grey  # luma in every second byte, neutral chroma
    uyvy[:, :, 0] = 128
    out = image_from_message(_image("yuv422", uyvy), "sensor_msgs/msg/Image")
    assert out.shape == (24, 32, 3) and np.array_equal(out[:, :, 0], out[:, :, 2])  # neutral chroma: grey
    assert np.corrcoef(out[:, :, 1].ravel(), grey.ravel())[0, 1] > 0.995  # the luma (video range, 16-235, stretched)
    bayer = np.zeros((24, 32), np.uint8)
    bayer[0::2, 0::2], bayer[0::2, 1::2], bayer[1::2, 0::2], bayer[1::2, 1::2] = 200, 100, 100, 50  # R G / G B
    out = image_from_message(_image("bayer_rggb8", bayer), "sensor_msgs/msg/Image")
    assert out.shape == (24, 32, 3) and tuple(out[12, 16]) == pytest.approx((50, 100, 200), abs=2)  # B, G, R
    assert {"mono8", "mono16", "bgr8", "rgb8", "bgra8", "rgba8", "yuv422", "bayer_rggb8", "bayer_grbg8"} <= set(IMAGE_ENCODINGS)


def test_what_cannot_be_used_is_a_head_error_naming_it() -> None:
    with pytest.raises(HeadError, match=r"left image cannot be used: image encoding '32FC1' is not supported"):
        _mono(serialize_message(_image("32FC1", np.zeros((20, 20, 4), np.uint8))), "left")
    with pytest.raises(HeadError, match=r"right image cannot be used: mono8 image of 0x0 pixels"):
        _mono(serialize_message(Image(encoding="mono8")), "right")
    with pytest.raises(HeadError, match=r"left image of 2x2 px is too small"):
        _mono(serialize_message(_image("mono8", np.zeros((2, 2), np.uint8))), "left")
    with pytest.raises(HeadError, match=r"does not deserialise as sensor_msgs/Image \(11 bytes\)"):
        _mono(b"\x00\x01\x00\x00garbage", "left")
    short = _image("mono8", np.zeros((20, 20), np.uint8))
    short.data = short.data[:100]
    with pytest.raises(HeadError, match=r"step 20 and 100 data bytes do not hold the pixels"):
        _mono(serialize_message(short), "left")
