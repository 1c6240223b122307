"""Stereo frame sources (pure, no ROS): V4L2 pairs, a side-by-side device, video files, image folders.

Every source implements :class:`StereoSource`: :meth:`~StereoSource.read` returns
``(left, right, stamp)`` or ``None`` (no pair now: a dropped or late frame), and raises
:class:`SourceExhausted` at the end of a finite recording that does not loop;
:meth:`~StereoSource.close` releases the devices. ``stamp`` is wall-clock seconds
(``time.time()``) taken once per pair, so both images carry the same stamp. Images are
``uint8`` arrays: ``(h, w)`` in ``"mono"`` colour mode, ``(h, w, 3)`` BGR in ``"bgr"`` mode.

:class:`ReopeningSource` wraps a source factory: a failed open or a failed read counts a drop,
closes the source and reopens it after an exponential backoff, without ever blocking the caller.
:func:`open_source` builds a source from a :class:`SourceConfig`.
"""

from __future__ import annotations

import enum
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.validation import integer, non_negative_number, number_in_range, positive_number

__all__ = [
    "CapturePair",
    "ColourMode",
    "ImageFolderPair",
    "ReopeningSource",
    "SideBySideCapture",
    "SourceConfig",
    "SourceError",
    "SourceExhausted",
    "SourceKind",
    "SourceStats",
    "StereoFrame",
    "StereoSource",
    "open_source",
    "split_side_by_side",
]

_log = logging.getLogger(__name__)
Image = npt.NDArray[np.uint8]
StereoFrame = tuple[Image, Image, float]
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


class SourceError(RuntimeError):
    """A source could not be opened or failed while reading; the message names the device or file."""


class SourceExhausted(Exception):
    """A finite source (files without ``loop``) has delivered its last pair."""


class ColourMode(str, enum.Enum):
    """What the images are: single-channel grey or 3-channel BGR (OpenCV's order)."""

    MONO = "mono"
    BGR = "bgr"


class SourceKind(str, enum.Enum):
    """The kinds of source :func:`open_source` builds."""

    V4L2_PAIR = "v4l2_pair"
    SIDE_BY_SIDE = "side_by_side"
    VIDEO_FILES = "video_files"
    IMAGE_FOLDERS = "image_folders"


@runtime_checkable
class StereoSource(Protocol):
    """Where stereo pairs come from."""

    def read(self) -> StereoFrame | None:
        """The next pair ``(left, right, stamp)``, or ``None`` if none is available now.

        Raises :class:`SourceError` if the source failed and :class:`SourceExhausted` at the end.
        """
        ...

    def close(self) -> None:
        """Release the devices or files (idempotent)."""
        ...


def _convert(raw: npt.NDArray[np.generic], mode: ColourMode, where: str) -> Image:
    """``raw`` (grey, BGR or BGRA; 8 or 16 bits) in ``mode``, as ``uint8``."""
    if raw.dtype == np.uint16:
        frame: Image = (raw.astype(np.uint16) >> 8).astype(np.uint8)
    elif raw.dtype == np.uint8:
        frame = raw.astype(np.uint8, copy=False)
    else:
        raise SourceError(f"{where}: unsupported pixel type {raw.dtype} (8 or 16-bit images only)")
    channels = 1 if frame.ndim == 2 else frame.shape[2]
    if mode is ColourMode.MONO:
        if channels == 1:
            return np.ascontiguousarray(frame.reshape(frame.shape[:2]))
        code = cv2.COLOR_BGR2GRAY if channels == 3 else cv2.COLOR_BGRA2GRAY
        return np.asarray(cv2.cvtColor(frame, code), dtype=np.uint8)
    if channels == 1:
        return np.asarray(cv2.cvtColor(frame.reshape(frame.shape[:2]), cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    if channels == 4:
        return np.asarray(cv2.cvtColor(frame, cv2.COLOR_BGRA2BGR), dtype=np.uint8)
    return np.ascontiguousarray(frame)


def _capture_target(spec: str | int) -> str | int:
    """A V4L2 index for ``"0"``/``0``, else the path or URL as given."""
    if isinstance(spec, int):
        return spec
    text = str(spec).strip()
    return int(text) if text.isdigit() else text


def _open_capture(spec: str | int, *, width: int = 0, height: int = 0, fps: float = 0.0, device: bool = True) -> cv2.VideoCapture:
    target = _capture_target(spec)
    capture = cv2.VideoCapture(target)
    if not capture.isOpened():
        capture.release()
        raise SourceError(f"cannot open {'device' if device else 'video file'} {target!r}")
    if device:
        capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # the newest frame, not a stale queue
        if width > 0 and height > 0:
            capture.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        if fps > 0:
            capture.set(cv2.CAP_PROP_FPS, fps)
    return capture


class CapturePair:
    """Two ``cv2.VideoCapture`` streams (V4L2 devices by index or path, or video files).

    Both are grabbed first and decoded afterwards, so the exposures are as close as the devices
    allow. With ``files=True`` the streams are video files: at the end they rewind when ``loop``,
    else :class:`SourceExhausted` is raised; otherwise a failed grab is a :class:`SourceError`.
    ``width``/``height``/``fps``: requested device format (0: the device's default).
    """

    def __init__(
        self,
        left: str | int,
        right: str | int,
        *,
        mode: ColourMode = ColourMode.MONO,
        width: int = 0,
        height: int = 0,
        fps: float = 0.0,
        files: bool = False,
        loop: bool = False,
        clock: Callable[[], float] = time.time,
    ) -> None:
        if files:
            for path in (left, right):
                if not Path(str(path)).is_file():
                    raise SourceError(f"video file {str(path)!r} does not exist")
        self._specs = (left, right)
        self._mode = ColourMode(mode)
        self._files, self._loop, self._clock = files, loop, clock
        opened: list[cv2.VideoCapture] = []
        try:
            for spec in self._specs:
                opened.append(_open_capture(spec, width=width, height=height, fps=fps, device=not files))
        except SourceError:
            for capture in opened:
                capture.release()
            raise
        self._captures: list[cv2.VideoCapture] | None = opened

    def _grab_all(self, captures: Sequence[cv2.VideoCapture]) -> bool:
        grabbed = [capture.grab() for capture in captures]  # grab every one first, even after a failure
        return all(grabbed)

    def read(self) -> StereoFrame | None:
        """Grab both, then decode both; see the class docstring for the end of a file."""
        if self._captures is None:
            raise SourceError(f"source {self._specs!r} is closed")
        captures = self._captures
        if not self._grab_all(captures):
            if not self._files:
                raise SourceError(f"grab failed on {self._specs!r} (device gone or not streaming)")
            if not self._loop:
                raise SourceExhausted(f"end of the video files {self._specs!r}")
            for capture in captures:
                capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
            if not self._grab_all(captures):
                raise SourceError(f"video files {self._specs!r} have no frames")
        stamp = self._clock()
        frames = []
        for spec, capture in zip(self._specs, captures, strict=True):
            ok, frame = capture.retrieve()
            if not ok or frame is None:
                raise SourceError(f"decoding a frame of {spec!r} failed")
            frames.append(_convert(frame, self._mode, str(spec)))
        return frames[0], frames[1], stamp

    def close(self) -> None:
        """Release both captures."""
        captures, self._captures = self._captures, None
        for capture in captures or ():
            capture.release()


class SideBySideCapture:
    """One device delivering both images side by side (left half, right half), e.g. a USB stereo camera."""

    def __init__(
        self,
        device: str | int,
        *,
        mode: ColourMode = ColourMode.MONO,
        width: int = 0,
        height: int = 0,
        fps: float = 0.0,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self._spec = device
        self._mode = ColourMode(mode)
        self._clock = clock
        self._capture: cv2.VideoCapture | None = _open_capture(device, width=width, height=height, fps=fps)

    def read(self) -> StereoFrame | None:
        """One frame split into halves; :class:`SourceError` if the device fails or the width is odd."""
        if self._capture is None:
            raise SourceError(f"side-by-side device {self._spec!r} is closed")
        ok, frame = self._capture.read()
        stamp = self._clock()
        if not ok or frame is None:
            raise SourceError(f"read failed on side-by-side device {self._spec!r}")
        return (*split_side_by_side(_convert(frame, self._mode, str(self._spec)), str(self._spec)), stamp)

    def close(self) -> None:
        """Release the device."""
        capture, self._capture = self._capture, None
        if capture is not None:
            capture.release()


def split_side_by_side(frame: Image, where: str = "frame") -> tuple[Image, Image]:
    """``(left, right)`` halves of a side-by-side frame; :class:`SourceError` for an odd width."""
    width = frame.shape[1]
    if width % 2:
        raise SourceError(f"{where}: a side-by-side frame needs an even width, got {width} pixels")
    half = width // 2
    return np.ascontiguousarray(frame[:, :half]), np.ascontiguousarray(frame[:, half:])


class ImageFolderPair:
    """Two folders of images paired by sorted file name order (``.png``, ``.jpg``, ``.pgm``, ...).

    Both folders must hold the same number of images. At the end: start again when ``loop``,
    else :class:`SourceExhausted`.
    """

    def __init__(
        self,
        left_dir: str | Path,
        right_dir: str | Path,
        *,
        mode: ColourMode = ColourMode.MONO,
        loop: bool = False,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self._mode = ColourMode(mode)
        self._loop, self._clock = loop, clock
        self.left_files = self._list(Path(left_dir))
        self.right_files = self._list(Path(right_dir))
        if len(self.left_files) != len(self.right_files):
            raise SourceError(
                f"image folders differ in length: {str(left_dir)!r} has {len(self.left_files)} images, {str(right_dir)!r} has {len(self.right_files)}"
            )
        self._index = 0

    @staticmethod
    def _list(folder: Path) -> list[Path]:
        if not folder.is_dir():
            raise SourceError(f"image folder {str(folder)!r} does not exist")
        files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
        if not files:
            raise SourceError(f"image folder {str(folder)!r} holds no images ({', '.join(IMAGE_SUFFIXES)})")
        return files

    @property
    def index(self) -> int:
        """How many pairs have been read since the last wrap-around."""
        return self._index

    def read(self) -> StereoFrame | None:
        """The next pair of files; :class:`SourceError` if one cannot be decoded."""
        if self._index >= len(self.left_files):
            if not self._loop:
                raise SourceExhausted(f"all {len(self.left_files)} image pairs delivered")
            self._index = 0
        paths = self.left_files[self._index], self.right_files[self._index]
        self._index += 1
        images = []
        for path in paths:
            image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if image is None:
                raise SourceError(f"cannot decode image {str(path)!r}")
            images.append(_convert(image, self._mode, str(path)))
        return images[0], images[1], self._clock()

    def close(self) -> None:
        """Nothing to release."""


@dataclass(frozen=True)
class SourceStats:
    """Counters of a :class:`ReopeningSource`: pairs delivered, drops (failed opens or reads), reopens."""

    frames: int
    drops: int
    reopens: int
    open: bool
    last_error: str


class ReopeningSource:
    """A source that survives failures: each failure counts a drop and reopens after a backoff.

    ``factory`` opens the underlying source (raising :class:`SourceError` on failure). The first
    retry waits ``backoff`` s, each further failure doubles the wait up to ``max_backoff`` s; a
    pair read successfully resets it. :meth:`read` never sleeps: while waiting it returns
    ``None``. :class:`SourceExhausted` passes through.
    """

    def __init__(
        self,
        factory: Callable[[], StereoSource],
        *,
        backoff: float = 0.5,
        max_backoff: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
        on_error: Callable[[str], None] | None = None,
    ) -> None:
        self._factory = factory
        self._backoff = positive_number("backoff", backoff, unit="s")
        self._max_backoff = number_in_range("max_backoff (s, at least the backoff)", max_backoff, self._backoff)
        self._clock = clock
        self._on_error = on_error or (lambda message: _log.warning("%s", message))
        self._source: StereoSource | None = None
        self._wait = self._backoff
        self._retry_at = -math.inf
        self._frames = self._drops = self._reopens = 0
        self._opened_once = False
        self._last_error = ""

    @property
    def stats(self) -> SourceStats:
        """A snapshot of the counters."""
        return SourceStats(self._frames, self._drops, self._reopens, self._source is not None, self._last_error)

    def _fail(self, message: str) -> None:
        if self._source is not None:
            self._source.close()
            self._source = None
        self._drops += 1
        self._last_error = message
        self._retry_at = self._clock() + self._wait
        self._on_error(f"{message}; drop {self._drops}, retrying in {self._wait:.3g} s")
        self._wait = min(self._wait * 2.0, self._max_backoff)

    def open(self) -> bool:
        """Open now if closed and the backoff has passed; returns whether the source is open."""
        if self._source is not None:
            return True
        if self._clock() < self._retry_at:
            return False
        try:
            self._source = self._factory()
        except SourceError as error:
            self._fail(str(error))
            return False
        if self._opened_once:
            self._reopens += 1
        self._opened_once = True
        return True

    def read(self) -> StereoFrame | None:
        """The next pair, or ``None`` (closed and waiting, or the source had none)."""
        if not self.open():
            return None
        assert self._source is not None
        try:
            frame = self._source.read()
        except SourceError as error:
            self._fail(str(error))
            return None
        if frame is not None:
            self._frames += 1
            self._wait = self._backoff
        return frame

    def close(self) -> None:
        """Close the underlying source."""
        source, self._source = self._source, None
        if source is not None:
            source.close()


@dataclass(frozen=True)
class SourceConfig:
    """What :func:`open_source` opens.

    ``left``/``right``: device indices or paths (``v4l2_pair``), video files (``video_files``) or
    folders (``image_folders``); ``device``: the ``side_by_side`` device. ``width``/``height``/``fps``:
    requested device format (0: default). ``loop``: restart files at the end.
    """

    kind: SourceKind
    left: str = ""
    right: str = ""
    device: str = ""
    mode: ColourMode = ColourMode.MONO
    width: int = 0
    height: int = 0
    fps: float = 0.0
    loop: bool = False

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "kind", SourceKind(self.kind))
            object.__setattr__(self, "mode", ColourMode(self.mode))
        except ValueError as error:
            raise ValueError(f"{error}; kinds: {[k.value for k in SourceKind]}, colour modes: {[m.value for m in ColourMode]}") from error
        needed = ("device",) if self.kind is SourceKind.SIDE_BY_SIDE else ("left", "right")
        empty = [name for name in needed if not str(getattr(self, name)).strip()]
        if empty:
            raise ValueError(f"source kind {self.kind.value!r} needs {' and '.join(needed)}; empty: {empty}")
        integer("width (0: the device's)", self.width, minimum=0)
        integer("height (0: the device's)", self.height, minimum=0)
        non_negative_number("fps (0: the device's)", self.fps)


def open_source(config: SourceConfig, *, clock: Callable[[], float] = time.time) -> StereoSource:
    """Open the source ``config`` describes (:class:`SourceError` if it cannot be opened)."""
    kind, mode = config.kind, config.mode
    if kind is SourceKind.V4L2_PAIR:
        return CapturePair(config.left, config.right, mode=mode, width=config.width, height=config.height, fps=config.fps, clock=clock)
    if kind is SourceKind.SIDE_BY_SIDE:
        return SideBySideCapture(config.device, mode=mode, width=config.width, height=config.height, fps=config.fps, clock=clock)
    if kind is SourceKind.VIDEO_FILES:
        return CapturePair(config.left, config.right, mode=mode, files=True, loop=config.loop, clock=clock)
    return ImageFolderPair(config.left, config.right, mode=mode, loop=config.loop, clock=clock)
