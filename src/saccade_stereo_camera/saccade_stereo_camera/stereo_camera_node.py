"""ROS 2 node ``stereo_camera``: stereo pairs from cameras or recordings, with camera_info.

Sources (``source``): ``v4l2_pair`` (``left``/``right``: device index such as ``0`` or a path such
as ``/dev/video2``), ``side_by_side`` (``device``: one device delivering both images, split in
halves), ``video_files`` (``left``/``right``: video files), ``image_folders`` (``left``/``right``:
folders of images, paired in sorted name order); ``loop`` restarts files at the end. At
``rate_hz`` it reads one pair and publishes ``stereo/left/image_raw`` and
``stereo/right/image_raw`` (``encoding``: mono8, bgr8 or rgb8; sensor-data QoS from a reliable
writer unless ``image_reliability`` says otherwise) and
``stereo/{left,right}/camera_info``, all four with the pair's one stamp. ``left_calibration`` /
``right_calibration`` are camera_calibration YAML files, named as camera_info_manager names them
(``package://<package>/<path>``, ``file:///<path>``; or a path, relative to ``config/``: never to the
working directory; :func:`saccade_core.config_paths.resolve_resource`); empty means uncalibrated (K all zeros).
Also PNG or JPEG on ``.../image_raw/compressed`` while something subscribes
(``compressed_format``, ``jpeg_quality``). ``capture_mode`` ``on_request``: the source is still read
at ``rate_hz`` (the device's buffer stays fresh) but a pair is published only for a request on
``stereo/trigger`` (``std_msgs/Header``): the first pair stamped at or after the request's stamp;
``stream_and_request`` publishes every pair (requests are then answered by the stream).
A failing device is closed and reopened with exponential backoff (``reopen_backoff_s`` up to
``max_backoff_s``), each failure counted as a drop; the node keeps running.

Run: ``ros2 run saccade_stereo_camera stereo_camera --ros-args --params-file config/stereo_camera.yaml``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from builtin_interfaces.msg import Time
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header

from saccade_core.config_paths import ConfigNotFound, resolve_resource
from saccade_ros.calibration import CalibrationError, CameraCalibration, load_calibration
from saccade_ros.camera_info_ros import camera_info_from_calibration, uncalibrated_camera_info
from saccade_ros.endpoints import EndpointTable, camera_endpoints
from saccade_ros.image_transport_ros import CAPTURE_MODE_HELP, CAPTURE_MODES, COMPRESSED_FORMATS, TRIGGER_QOS, TRIGGER_TOPIC, CameraPublisher
from saccade_ros.images_ros import ENCODINGS, IMAGE_RELIABILITY_HELP, image_publisher_qos
from saccade_ros.node import spin_node
from saccade_ros.parameters import Choice, ParameterTable, choice, declare, floats, ints, text

from .sources import ColourMode, ReopeningSource, SourceConfig, SourceExhausted, SourceKind, open_source

__all__ = ["ENDPOINTS", "NODE_NAME", "PARAMETERS", "StereoCameraNode", "main", "time_from_seconds"]

NODE_NAME = "stereo_camera"


PARAMETERS: ParameterTable = (
    ("source", "v4l2_pair", Choice("kind of source", tuple(k.value for k in SourceKind))),
    ("left", "0", text("left device (index or path), video file or image folder")),
    ("right", "1", text("right device (index or path), video file or image folder")),
    ("device", "", text("the side_by_side device (index or path)")),
    ("loop", False, text("restart video files / image folders at the end")),
    ("encoding", "mono8", Choice("published encoding", tuple(sorted(ENCODINGS)))),
    ("width", 0, ints("requested device width per camera of a pair, pixels (0: the device's default)", 0, 8192)),
    ("height", 0, ints("requested device height, pixels (0: the device's default)", 0, 8192)),
    ("fps", 0.0, floats("requested device frame rate, Hz (0: the device's default)", 0.0, 240.0)),
    ("rate_hz", 15.0, floats("rate at which pairs are read and published, Hz", 0.1, 240.0)),
    ("image_reliability", "reliable", Choice(IMAGE_RELIABILITY_HELP, ("reliable", "best_effort"))),
    ("capture_mode", "stream", Choice(CAPTURE_MODE_HELP, CAPTURE_MODES)),
    ("compressed_format", "png", Choice("format on the .../compressed image topics (png: lossless; jpeg: smaller)", COMPRESSED_FORMATS)),
    ("jpeg_quality", 90, ints("JPEG quality of the compressed topics", 1, 100)),
    (
        "left_calibration",
        "",
        text(
            "camera_calibration YAML of the left camera: package://<pkg>/<path> (in its share), "
            "file:///<path>, an absolute path or one relative to config/ ('' : uncalibrated)"
        ),
    ),
    ("right_calibration", "", text("camera_calibration YAML of the right camera (as left_calibration)")),
    (
        "left_frame_id",
        "left_camera_optical_frame",
        text("frame id of the left images and camera_info (the robot model's left optical frame, saccade_description)"),
    ),
    ("right_frame_id", "right_camera_optical_frame", text("frame id of the right images and camera_info")),
    ("reopen_backoff_s", 0.5, floats("first wait before reopening a failed source, s (doubles up to max_backoff_s)", 0.01, 60.0)),
    ("max_backoff_s", 10.0, floats("longest wait between reopen attempts, s", 0.01, 600.0)),
)

ENDPOINTS: EndpointTable = camera_endpoints("capture_mode on_request or stream_and_request")
"""Topics, services and actions (``saccade_ros.endpoints``; docs/nodes.md is made from this and :data:`PARAMETERS`)."""


def time_from_seconds(seconds: float) -> Time:
    """A ``builtin_interfaces/Time`` for ``seconds`` since the epoch."""
    nanoseconds = round(seconds * 1e9)
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


class StereoCameraNode(Node):
    """The ``stereo_camera`` node (see the module docstring)."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)  # type: ignore[arg-type]
        declare(self, PARAMETERS)
        get = self._value
        self.encoding = str(get("encoding"))
        if self.encoding not in ENCODINGS:
            raise ValueError(f"encoding must be one of {sorted(ENCODINGS)}, got {self.encoding!r}")
        config = SourceConfig(
            kind=str(get("source")),  # type: ignore[arg-type]
            left=str(get("left")),
            right=str(get("right")),
            device=str(get("device")),
            mode=ColourMode.MONO if self.encoding == "mono8" else ColourMode.BGR,
            width=int(get("width")),  # type: ignore[call-overload]
            height=int(get("height")),  # type: ignore[call-overload]
            fps=float(get("fps")),  # type: ignore[arg-type]
            loop=bool(get("loop")),
        )
        if float(get("max_backoff_s")) < float(get("reopen_backoff_s")):  # type: ignore[arg-type]
            raise ValueError(f"max_backoff_s ({get('max_backoff_s')}) must be >= reopen_backoff_s ({get('reopen_backoff_s')})")
        self.calibrations: tuple[CameraCalibration | None, CameraCalibration | None] = (
            self._calibration(str(get("left_calibration"))),
            self._calibration(str(get("right_calibration"))),
        )
        self.frame_ids = (str(get("left_frame_id")), str(get("right_frame_id")))
        self.source = ReopeningSource(
            lambda: open_source(config),
            backoff=float(get("reopen_backoff_s")),  # type: ignore[arg-type]
            max_backoff=float(get("max_backoff_s")),  # type: ignore[arg-type]
            on_error=lambda message: self.get_logger().warning(message),
        )
        image_qos = image_publisher_qos(str(get("image_reliability")))
        self._cameras = tuple(
            CameraPublisher(
                self,
                f"stereo/{s}/image_raw",
                image_qos,
                compressed_format=choice(self, "compressed_format"),
                jpeg_quality=int(get("jpeg_quality")),  # type: ignore[call-overload]
            )
            for s in ("left", "right")
        )
        self._on_request = choice(self, "capture_mode") == "on_request"
        self._requested_at: float | None = None  # the oldest unanswered request's stamp, s
        if choice(self, "capture_mode") != "stream":
            self.create_subscription(Header, TRIGGER_TOPIC, self._on_trigger, TRIGGER_QOS)
        self._info_pubs = tuple(self.create_publisher(CameraInfo, f"stereo/{s}/camera_info", 10) for s in ("left", "right"))
        self._warned_size = False
        self._timer = self.create_timer(1.0 / float(get("rate_hz")), self._tick)  # type: ignore[arg-type]
        self.get_logger().info(f"{config.kind.value} source {self._describe(config)} as {self.encoding} at {get('rate_hz')} Hz")

    def _value(self, name: str) -> object:
        return self.get_parameter(name).value

    @staticmethod
    def _describe(config: SourceConfig) -> str:
        return repr(config.device) if config.kind is SourceKind.SIDE_BY_SIDE else f"{config.left!r} + {config.right!r}"

    def _calibration(self, path: str) -> CameraCalibration | None:
        if not path:
            self.get_logger().warning("no calibration file given: publishing uncalibrated camera_info (K all zeros)")
            return None
        try:
            resolved = resolve_resource(path)
        except (ValueError, ConfigNotFound) as error:
            raise CalibrationError(f"calibration {path!r}: {error}") from error
        return load_calibration(resolved)  # CalibrationError names the path and the key

    def _on_trigger(self, request: Header) -> None:
        stamp = request.stamp.sec + 1e-9 * request.stamp.nanosec
        if self._requested_at is None:
            self._requested_at = stamp

    def _tick(self) -> None:
        try:
            frame = self.source.read()
        except SourceExhausted as end:
            self.get_logger().info(f"{end}: {self.source.stats.frames} pairs published; no more frames")
            self._timer.cancel()
            return
        if frame is None:
            return
        left, right, seconds = frame
        if self._on_request:
            if self._requested_at is None or seconds < self._requested_at:
                return  # read (the device's buffer stays fresh), not asked for
            self._requested_at = None
        stamp = time_from_seconds(seconds)
        for side, image in enumerate((left, right)):
            self._publish(side, image, stamp)

    def _publish(self, side: int, image: npt.NDArray[np.uint8], stamp: Time) -> None:
        if self.encoding == "rgb8":
            image = np.ascontiguousarray(image[:, :, ::-1])
        frame_id, calibration = self.frame_ids[side], self.calibrations[side]
        self._cameras[side].publish(image, self.encoding, stamp, frame_id)
        height, width = image.shape[:2]
        if calibration is None:
            self._info_pubs[side].publish(uncalibrated_camera_info(width, height, stamp, frame_id))
            return
        if (calibration.width, calibration.height) != (width, height) and not self._warned_size:
            self._warned_size = True
            self.get_logger().error(
                f"calibration {calibration.camera_name!r} is for {calibration.width}x{calibration.height} images, the source delivers {width}x{height}"
            )
        self._info_pubs[side].publish(camera_info_from_calibration(calibration, stamp, frame_id))

    def close(self) -> None:
        """Release the source."""
        self.source.close()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point: spin until SIGINT, SIGTERM or SIGHUP (exit 0); exit status 2 on bad parameters or calibration files."""
    return spin_node(StereoCameraNode, NODE_NAME, args, threads=1, errors=(CalibrationError,))


if __name__ == "__main__":
    raise SystemExit(main())
