"""``sensor_msgs/CameraInfo`` <-> :class:`~saccade_ros.calibration.CameraCalibration`."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from sensor_msgs.msg import CameraInfo

from saccade_ros.calibration import CameraCalibration

__all__ = ["calibration_from_camera_info", "camera_info_from_calibration", "uncalibrated_camera_info"]


def camera_info_from_calibration(calibration: CameraCalibration, stamp: Time | None = None, frame_id: str = "") -> CameraInfo:
    """The ``CameraInfo`` message of ``calibration`` (no binning, full-image region of interest)."""
    msg = CameraInfo()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.width, msg.height = calibration.width, calibration.height
    msg.distortion_model = calibration.distortion_model
    msg.d = list(calibration.d)
    msg.k = list(calibration.k)
    msg.r = list(calibration.r)
    msg.p = list(calibration.p)
    return msg


def uncalibrated_camera_info(width: int, height: int, stamp: Time | None = None, frame_id: str = "") -> CameraInfo:
    """``CameraInfo`` of an uncalibrated camera: the image size, ``K`` all zeros (REP 104)."""
    msg = CameraInfo()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.width, msg.height = int(width), int(height)
    return msg


def calibration_from_camera_info(msg: CameraInfo, camera_name: str = "camera") -> CameraCalibration:
    """A :class:`CameraCalibration` from a message (``ValueError`` subclass if it is not calibrated)."""
    return CameraCalibration(
        int(msg.width),
        int(msg.height),
        camera_name,
        tuple(float(v) for v in msg.k),
        tuple(float(v) for v in msg.d),
        tuple(float(v) for v in msg.r),
        tuple(float(v) for v in msg.p),
        msg.distortion_model or "plumb_bob",
    )
