"""saccade_stereo_camera without DDS: frame sources, reopening, calibration files, image conversion."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image

from saccade_ros.calibration import CalibrationError, CameraCalibration, load_calibration, save_calibration
from saccade_ros.camera_info_ros import calibration_from_camera_info, camera_info_from_calibration
from saccade_ros.images_ros import image_to_msg
from saccade_ros.messages import cdr_header_stamp, image_from_message
from saccade_stereo_camera.sources import (
    CapturePair,
    ImageFolderPair,
    ReopeningSource,
    SideBySideCapture,
    SourceConfig,
    SourceError,
    SourceExhausted,
    StereoSource,
    open_source,
)

REPO = Path(__file__).resolve().parents[2]
IMAGE = "sensor_msgs/msg/Image"


def pattern(index: int, side: int, shape: tuple[int, int] = (48, 64)) -> np.ndarray:
    """A grey image that tells its index and side: a ramp plus ``40 * index + 7 * side``."""
    ramp = np.add.outer(np.arange(shape[0]), np.arange(shape[1])).astype(np.int64) % 32
    return (ramp + 40 * index + 7 * side).astype(np.uint8)


def write_folders(root: Path, count: int) -> tuple[Path, Path]:
    dirs = root / "left", root / "right"
    for side, folder in enumerate(dirs):
        folder.mkdir(parents=True)
        for i in range(count):
            assert cv2.imwrite(str(folder / f"frame_{i:03d}.png"), pattern(i, side))
        (folder / "notes.txt").write_text("not an image")
    return dirs


def write_video(path: Path, frames: list[np.ndarray], fps: float = 10.0) -> Path:
    height, width = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), fps, (width, height), isColor=True)
    assert writer.isOpened()
    for frame in frames:
        writer.write(frame if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
    writer.release()
    return path


def read_all(source: StereoSource, limit: int = 50) -> list[tuple[np.ndarray, np.ndarray, float]]:
    out = []
    with pytest.raises(SourceExhausted):
        for _ in range(limit):
            frame = source.read()
            assert frame is not None
            out.append(frame)
    return out


def test_image_folders_pair_in_sorted_order_then_end_or_loop(tmp_path: Path) -> None:
    left, right = write_folders(tmp_path, 3)
    pairs = read_all(ImageFolderPair(left, right))
    assert len(pairs) == 3
    for i, (l_img, r_img, stamp) in enumerate(pairs):
        assert np.array_equal(l_img, pattern(i, 0)) and np.array_equal(r_img, pattern(i, 1)) and stamp > 1e9
    looping = ImageFolderPair(left, right, loop=True)
    got = [looping.read() for _ in range(7)]
    assert [int(f[0][0, 0]) // 40 for f in got if f is not None] == [0, 1, 2, 0, 1, 2, 0]
    colour = ImageFolderPair(left, right, mode="bgr").read()
    assert colour is not None and colour[0].shape == (48, 64, 3)


def test_image_folders_errors_name_the_folder(tmp_path: Path) -> None:
    left, right = write_folders(tmp_path, 2)
    (right / "frame_001.png").unlink()
    with pytest.raises(SourceError, match="has 2 images.*has 1"):
        ImageFolderPair(left, right)
    with pytest.raises(SourceError, match="does not exist"):
        ImageFolderPair(tmp_path / "nowhere", right)


def test_video_file_pair_and_side_by_side_device(tmp_path: Path) -> None:
    lefts = [pattern(i, 0) for i in range(4)]
    rights = [pattern(i, 1) for i in range(4)]
    lp, rp = write_video(tmp_path / "l.avi", lefts), write_video(tmp_path / "r.avi", rights)
    pairs = read_all(open_source(SourceConfig("video_files", left=str(lp), right=str(rp))))
    assert len(pairs) == 4
    for i, (l_img, r_img, _) in enumerate(pairs):
        assert np.abs(l_img.astype(int) - lefts[i]).max() <= 2 and np.abs(r_img.astype(int) - rights[i]).max() <= 2
    looped = CapturePair(str(lp), str(rp), files=True, loop=True)
    assert sum(looped.read() is not None for _ in range(9)) == 9
    # A side-by-side "device": cv2.VideoCapture opens a file path the way it opens /dev/videoN.
    sbs = write_video(tmp_path / "sbs.avi", [np.hstack([a, b]) for a, b in zip(lefts, rights, strict=True)])
    device = SideBySideCapture(str(sbs))
    l_img, r_img, _ = device.read()  # type: ignore[misc]
    assert l_img.shape == (48, 64) and np.abs(l_img.astype(int) - lefts[0]).max() <= 2
    assert np.abs(r_img.astype(int) - rights[0]).max() <= 2
    device.close()
    with pytest.raises(SourceError, match="does not exist"):
        CapturePair(str(tmp_path / "missing.avi"), str(rp), files=True)


class FlakySource:
    """Fails to open ``fail_opens`` times, then delivers ``reads`` pairs and fails a read."""

    opened = 0

    def __init__(self, plan: list[str]) -> None:
        step = plan.pop(0)
        if step == "open-fails":
            raise SourceError("cannot open device 7")
        FlakySource.opened += 1
        self.reads = int(step)

    def read(self):  # type: ignore[no-untyped-def]
        if self.reads == 0:
            raise SourceError("grab failed on device 7")
        self.reads -= 1
        image = np.zeros((2, 2), np.uint8)
        return image, image, 1.0

    def close(self) -> None:
        pass


def test_reopening_source_counts_drops_and_backs_off_exponentially() -> None:
    now = [0.0]
    plan = ["open-fails", "open-fails", "2", "1"]
    errors: list[str] = []
    source = ReopeningSource(lambda: FlakySource(plan), backoff=0.5, max_backoff=1.5, clock=lambda: now[0], on_error=errors.append)

    def at(t: float) -> bool:
        now[0] = t
        return source.read() is not None

    assert not at(0.0)  # open fails: drop 1, retry after 0.5 s
    assert not at(0.4)  # still waiting: nothing tried
    assert not at(0.5)  # second failure: drop 2, retry after 1.0 s
    assert not at(1.4)
    assert at(1.5) and at(1.6)  # opened: two pairs
    assert not at(1.7)  # read fails: drop 3; the wait was reset by the good pairs: 0.5 s
    assert not at(2.1)
    assert at(2.2)  # reopened
    stats = source.stats
    assert (stats.frames, stats.drops, stats.reopens, stats.open) == (3, 3, 1, True)
    assert "grab failed on device 7" in stats.last_error and len(errors) == 3 and "retrying in 0.5 s" in errors[2]


def test_calibration_yaml_round_trip_in_camera_calibration_format(tmp_path: Path) -> None:
    cal = CameraCalibration.from_pinhole(640, 480, 461.8, 460.9, 322.7, 236.1, (-0.28, 0.08, 0.0006, -0.0004, 0.0), camera_name="left", tx=-55.4)
    path = save_calibration(cal, tmp_path / "left.yaml")
    data = yaml.safe_load(path.read_text())
    assert list(data) == [
        "image_width",
        "image_height",
        "camera_name",
        "camera_matrix",
        "distortion_model",
        "distortion_coefficients",
        "rectification_matrix",
        "projection_matrix",
    ]
    assert data["camera_matrix"] == {"rows": 3, "cols": 3, "data": [461.8, 0.0, 322.7, 0.0, 460.9, 236.1, 0.0, 0.0, 1.0]}
    assert data["projection_matrix"]["data"][3] == -55.4
    assert load_calibration(path) == cal
    msg = camera_info_from_calibration(cal, frame_id="cam")
    assert list(msg.k) == list(cal.k) and msg.distortion_model == "plumb_bob" and msg.width == 640
    assert calibration_from_camera_info(msg, "left") == cal
    for name in ("bumblebee_ptu_d46_left", "bumblebee_ptu_d46_right"):
        assert load_calibration(REPO / "config" / "camera_info" / f"{name}.yaml").camera_name == name


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d.pop("camera_matrix"), r"missing key\(s\) \['camera_matrix'\]"),
        (lambda d: d["camera_matrix"].update(rows=2), "expected a 3x3 matrix, got 2x3"),
        (lambda d: d["camera_matrix"]["data"].pop(), "expected 3\\*3 numbers"),
        (lambda d: d["distortion_coefficients"]["data"].__setitem__(0, "x"), r"key 'distortion_coefficients.data\[0\]' must be a number, got 'x'"),
        (lambda d: d.update(image_width=-5), "key 'image_width' must be an integer >= 1, got -5"),
        (lambda d: d["distortion_coefficients"].update(cols=4, data=[0.0] * 4), "'plumb_bob' takes 5 coefficients, got 4"),
    ],
)
def test_bad_calibration_files_name_the_file_and_key(tmp_path: Path, edit, words: str) -> None:  # type: ignore[no-untyped-def]
    data = CameraCalibration.from_pinhole(64, 48, 50.0, 50.0, 32.0, 24.0).to_mapping()
    edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(CalibrationError, match=words) as info:
        load_calibration(path)
    assert str(path) in str(info.value)


def test_missing_and_unparsable_calibration_files(tmp_path: Path) -> None:
    with pytest.raises(CalibrationError, match="cannot be read"):
        load_calibration(tmp_path / "absent.yaml")
    (tmp_path / "junk.yaml").write_text("image_width: [1,\n")
    with pytest.raises(CalibrationError, match="not valid YAML"):
        load_calibration(tmp_path / "junk.yaml")


def test_image_messages_round_trip() -> None:
    grey = pattern(2, 0)
    msg = image_to_msg(grey, "mono8", frame_id="f")
    assert (msg.width, msg.height, msg.step, msg.encoding, msg.header.frame_id) == (64, 48, 64, "mono8", "f")
    assert np.array_equal(image_from_message(msg, IMAGE), grey)
    bgr = np.dstack([grey, grey // 2, grey // 3])
    assert np.array_equal(image_from_message(image_to_msg(bgr, "bgr8"), IMAGE), bgr)
    assert np.array_equal(image_from_message(image_to_msg(bgr[:, :, ::-1].copy(), "rgb8"), IMAGE), bgr)
    padded = Image(height=2, width=3, encoding="mono8", step=4, data=bytes([1, 2, 3, 0, 4, 5, 6, 0]))
    assert image_from_message(padded, IMAGE).tolist() == [[1, 2, 3], [4, 5, 6]]
    with pytest.raises(ValueError, match="unsupported image encoding 'bayer_rggb8'"):
        image_to_msg(grey, "bayer_rggb8")
    with pytest.raises(ValueError, match=r"shape \(h, w, 3\), got \(48, 64\)"):
        image_to_msg(grey, "rgb8")
    with pytest.raises(ValueError, match="5 data bytes do not hold the pixels"):
        image_from_message(Image(height=2, width=3, encoding="mono8", step=3, data=bytes(5)), IMAGE)


def test_cdr_header_stamp_reads_the_stamp_of_serialised_images_without_decoding_them() -> None:
    msg = image_to_msg(pattern(3, 1), "mono8", stamp=Time(sec=1765700000, nanosec=123456789), frame_id="left_camera_optical_frame")
    raw = serialize_message(msg)
    assert cdr_header_stamp(raw) == (1765700000, 123456789)
    big_endian = b"\x00\x00\x00\x00" + (1765700001).to_bytes(4, "big") + (7).to_bytes(4, "big")
    assert cdr_header_stamp(big_endian) == (1765700001, 7)
    with pytest.raises(ValueError, match="at least 12 bytes, got 5"):
        cdr_header_stamp(raw[:5])
    with pytest.raises(ValueError, match="encapsulation 0007"):
        cdr_header_stamp(b"\x00\x07" + raw[2:])
