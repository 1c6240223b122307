"""Camera calibration files in the standard ROS ``camera_calibration`` YAML format (pure, no ROS).

The format is the one ``camera_calibration`` writes and ``camera_info_manager`` reads::

    image_width: <width px>
    image_height: <height px>
    camera_name: left
    camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}
    distortion_model: plumb_bob
    distortion_coefficients: {rows: 1, cols: 5, data: [k1, k2, p1, p2, k3]}
    rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}
    projection_matrix: {rows: 3, cols: 4, data: [fx', 0, cx', Tx, 0, fy', cy', Ty, 0, 0, 1, 0]}

Units: pixels (focal lengths, principal point), ``Tx = -fx' * baseline`` in pixel-metres for the
right camera of a stereo pair, as in ``sensor_msgs/CameraInfo``. Matrices are kept row-major as
flat tuples, exactly like the message fields.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from saccade_core.validation import finite_number, integer, reraised_as

__all__ = ["CalibrationError", "CameraCalibration", "load_calibration", "save_calibration"]

_IDENTITY3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
_MODELS = {"plumb_bob": (5,), "rational_polynomial": (8,), "equidistant": (4,)}
_KEYS = (
    "image_width",
    "image_height",
    "camera_name",
    "camera_matrix",
    "distortion_model",
    "distortion_coefficients",
    "rectification_matrix",
    "projection_matrix",
)


class CalibrationError(ValueError):
    """A calibration file or mapping is missing, unreadable or malformed; the message names the key."""


@dataclass(frozen=True)
class CameraCalibration:
    """One camera's calibration, as ``sensor_msgs/CameraInfo`` holds it (pixels, row-major tuples).

    ``k`` (9): intrinsic matrix; ``d``: distortion coefficients of ``distortion_model``
    (``plumb_bob``: k1 k2 p1 p2 k3); ``r`` (9): rectification rotation; ``p`` (12): projection
    matrix of the rectified image.
    """

    width: int
    height: int
    camera_name: str
    k: tuple[float, ...]
    d: tuple[float, ...]
    r: tuple[float, ...] = _IDENTITY3
    p: tuple[float, ...] = ()
    distortion_model: str = "plumb_bob"

    def __post_init__(self) -> None:
        for name, value in (("width", self.width), ("height", self.height)):
            with reraised_as(CalibrationError):
                integer(f"image_{name}", value, minimum=1)
        for attr, name, size in (("k", "camera_matrix", 9), ("r", "rectification_matrix", 9)):
            object.__setattr__(self, attr, _floats(name, getattr(self, attr), size))
        if not self.p:
            k = self.k
            object.__setattr__(self, "p", (k[0], k[1], k[2], 0.0, k[3], k[4], k[5], 0.0, k[6], k[7], k[8], 0.0))
        object.__setattr__(self, "p", _floats("projection_matrix", self.p, 12))
        if not isinstance(self.distortion_model, str) or not self.distortion_model:
            raise CalibrationError(f"distortion_model must be a name like 'plumb_bob', got {self.distortion_model!r}")
        sizes = _MODELS.get(self.distortion_model)
        if sizes is not None and len(self.d) not in sizes:
            raise CalibrationError(f"distortion_coefficients: model {self.distortion_model!r} takes {sizes[0]} coefficients, got {len(self.d)}")
        object.__setattr__(self, "d", _floats("distortion_coefficients", self.d, len(self.d)))

    @property
    def fx(self) -> float:
        """Focal length along x, pixels."""
        return self.k[0]

    @property
    def fy(self) -> float:
        """Focal length along y, pixels."""
        return self.k[4]

    @property
    def cx(self) -> float:
        """Principal point x, pixels (image coordinates)."""
        return self.k[2]

    @property
    def cy(self) -> float:
        """Principal point y, pixels (image coordinates)."""
        return self.k[5]

    @staticmethod
    def from_pinhole(
        width: int,
        height: int,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        distortion: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0),
        *,
        camera_name: str = "camera",
        tx: float = 0.0,
    ) -> CameraCalibration:
        """A calibration of a pinhole camera with ``plumb_bob`` distortion and no rectification.

        ``tx`` is the projection matrix' ``Tx`` (``-fx * baseline`` for the right camera of a pair).
        """
        k = (float(fx), 0.0, float(cx), 0.0, float(fy), float(cy), 0.0, 0.0, 1.0)
        p = (float(fx), 0.0, float(cx), float(tx), 0.0, float(fy), float(cy), 0.0, 0.0, 0.0, 1.0, 0.0)
        return CameraCalibration(int(width), int(height), camera_name, k, tuple(float(c) for c in distortion), _IDENTITY3, p)

    @staticmethod
    def from_mapping(data: Mapping[str, Any], source: str = "<mapping>") -> CameraCalibration:
        """Parse the mapping of a calibration file; :class:`CalibrationError` names ``source`` and the key."""
        if not isinstance(data, Mapping):
            raise CalibrationError(f"{source}: top level must be a mapping, got {type(data).__name__}")
        missing = [k for k in _KEYS if k not in data and k != "projection_matrix"]
        if missing:
            raise CalibrationError(f"{source}: missing key(s) {missing}; a camera_calibration file needs {list(_KEYS)}")
        try:
            width, height = _integer(data, "image_width"), _integer(data, "image_height")
            k = _matrix(data, "camera_matrix", 3, 3)
            model = data["distortion_model"]
            d = _matrix(data, "distortion_coefficients", 1, None)
            r = _matrix(data, "rectification_matrix", 3, 3)
            p = _matrix(data, "projection_matrix", 3, 4) if "projection_matrix" in data else ()
            return CameraCalibration(width, height, str(data["camera_name"]), k, d, r, p, model)
        except CalibrationError as error:
            raise CalibrationError(f"{source}: {error}") from error

    def to_mapping(self) -> dict[str, Any]:
        """The mapping written to a calibration file."""

        def matrix(rows: int, cols: int, values: tuple[float, ...]) -> dict[str, Any]:
            return {"rows": rows, "cols": cols, "data": [float(v) for v in values]}

        return {
            "image_width": self.width,
            "image_height": self.height,
            "camera_name": self.camera_name,
            "camera_matrix": matrix(3, 3, self.k),
            "distortion_model": self.distortion_model,
            "distortion_coefficients": matrix(1, len(self.d), self.d),
            "rectification_matrix": matrix(3, 3, self.r),
            "projection_matrix": matrix(3, 4, self.p),
        }

    def to_yaml(self) -> str:
        """The calibration as YAML text in ``camera_calibration``'s layout."""
        return str(yaml.safe_dump(self.to_mapping(), sort_keys=False, default_flow_style=None))


def load_calibration(path: str | os.PathLike[str]) -> CameraCalibration:
    """Read a calibration file; :class:`CalibrationError` (naming the path) if missing or malformed."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise CalibrationError(f"calibration file {str(path)!r} cannot be read: {error.strerror or error}") from error
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise CalibrationError(f"calibration file {str(path)!r} is not valid YAML: {error}") from error
    return CameraCalibration.from_mapping(data, f"calibration file {str(path)!r}")


def save_calibration(calibration: CameraCalibration, path: str | os.PathLike[str]) -> Path:
    """Write ``calibration`` to ``path`` atomically (a temporary file renamed over it); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as stream:
            stream.write(calibration.to_yaml())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _floats(name: str, values: Sequence[float], size: int) -> tuple[float, ...]:
    if len(values) != size:
        raise CalibrationError(f"{name}: expected {size} numbers, got {len(values)}")
    with reraised_as(CalibrationError):
        return tuple(finite_number(f"{name}[{index}]", value) for index, value in enumerate(values))


def _integer(data: Mapping[str, Any], key: str) -> int:
    with reraised_as(CalibrationError):
        return integer(f"key {key!r}", data[key], minimum=1)


def _matrix(data: Mapping[str, Any], key: str, rows: int, cols: int | None) -> tuple[float, ...]:
    """A ``{rows, cols, data}`` matrix as a flat tuple; ``cols=None`` accepts any number of columns."""
    entry = data[key]
    if not isinstance(entry, Mapping) or not {"rows", "cols", "data"} <= set(entry):
        raise CalibrationError(f"key {key!r}: expected a mapping with rows, cols and data, got {entry!r}")
    got_rows, got_cols, values = entry["rows"], entry["cols"], entry["data"]
    if got_rows != rows or (cols is not None and got_cols != cols):
        want = f"{rows}x{cols}" if cols is not None else f"{rows}xN"
        raise CalibrationError(f"key {key!r}: expected a {want} matrix, got {got_rows!r}x{got_cols!r}")
    if not isinstance(values, list) or len(values) != got_rows * got_cols:
        raise CalibrationError(f"key '{key}.data': expected {got_rows}*{got_cols} numbers, got {values!r}")
    with reraised_as(CalibrationError):
        return tuple(finite_number(f"key '{key}.data[{index}]'", value) for index, value in enumerate(values))
