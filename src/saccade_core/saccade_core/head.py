"""The one seam between the algorithms and a pan-tilt stereo head.

Exploration (``saccade_learner``) and centring (``saccade_controller``) are written once against
:class:`Head`; the direct simulated head (``saccade_sim.head.SimulatedHead``) serves offline
experiments, and the live head (``saccade_ros.head_ros.RosHead``) serves the live graph through
the same interface. A head raises :class:`HeadTimeout` when the unit does not settle or no fresh
stereo pair comes, and :class:`HeadError` for a pair that cannot be used.

Units and conventions (the paper's, used by every core module):

* states ``s = (pan, tilt)`` in **degrees**; positive pan turns the cameras to the left
  (counter-clockwise seen from above), so scene features move right (+x) in the image; positive
  tilt turns the cameras up, so scene features move down (+y) in the image;
* pixel coordinates for the algorithms are **centred**: origin at the image centre, x right,
  y down (see :mod:`saccade_core.pixels`); images themselves are plain ``numpy`` arrays
  indexed ``[row, column]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

__all__ = ["Head", "HeadError", "HeadLimits", "HeadState", "HeadTimeout", "ImageHeader", "StereoPair"]


class HeadTimeout(TimeoutError):
    """The PTU did not settle, or no fresh stereo pair arrived, within the allowed time."""


class HeadError(ValueError):
    """A stereo pair that cannot be used (an encoding not supported, images of different or tiny sizes)."""


@dataclass(frozen=True)
class HeadState:
    """Pan-tilt state ``s = (pan, tilt)`` in degrees."""

    pan: float
    tilt: float

    def as_array(self) -> npt.NDArray[np.float64]:
        """The state as a ``(2,)`` float array ``[pan, tilt]``."""
        return np.array([self.pan, self.tilt], dtype=np.float64)


@dataclass(frozen=True)
class HeadLimits:
    """Reachable states and the step of the unit, in degrees (``ValueError`` naming them when they are no range)."""

    pan_min: float
    pan_max: float
    tilt_min: float
    tilt_max: float
    resolution: float  # degrees per PTU position (step)

    def __post_init__(self) -> None:
        values = (self.pan_min, self.pan_max, self.tilt_min, self.tilt_max, self.resolution)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise ValueError(f"head limits must be finite numbers, got {self!r}")
        if not (self.pan_min <= self.pan_max and self.tilt_min <= self.tilt_max and self.resolution > 0):  # a fixed axis may be one state
            raise ValueError(f"head limits need pan_min <= pan_max, tilt_min <= tilt_max and a resolution > 0, got {self!r}")

    def contains(self, pan: float, tilt: float) -> bool:
        """Whether ``(pan, tilt)`` lies within the limits (inclusive)."""
        return self.pan_min <= pan <= self.pan_max and self.tilt_min <= tilt <= self.tilt_max

    def clip(self, pan: float, tilt: float) -> tuple[float, float]:
        """The nearest state within the limits."""
        return (min(max(pan, self.pan_min), self.pan_max), min(max(tilt, self.tilt_min), self.tilt_max))


@dataclass(frozen=True)
class ImageHeader:
    """Where an image came from, as its message header says: the camera's frame id and the exact stamp."""

    frame_id: str
    sec: int
    nanosec: int


@dataclass(frozen=True)
class StereoPair:
    """Two images taken at the same instant, and the head state at that instant."""

    left: npt.NDArray[np.uint8]  # (height, width) mono, or (height, width, 3) BGR
    right: npt.NDArray[np.uint8]
    stamp: float  # seconds (simulated or wall-clock time)
    state: HeadState  # measured state when the pair was taken
    headers: tuple[ImageHeader, ImageHeader] | None = None  # (left, right) of images received as messages; None otherwise

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the images."""
        return int(self.left.shape[1]), int(self.left.shape[0])


@runtime_checkable
class Head(Protocol):
    """What the algorithms need from a stereo pan-tilt head."""

    @property
    def limits(self) -> HeadLimits:
        """Pan/tilt limits and resolution of the unit."""
        ...

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the camera images."""
        ...

    def state(self) -> HeadState:
        """The current measured state."""
        ...

    def move_to(self, pan: float, tilt: float) -> HeadState:
        """Move to ``(pan, tilt)`` degrees, wait until the motion has settled, return the reached state.

        Raises ``ValueError`` (naming the value) for a target outside :attr:`limits` or not finite.
        """
        ...

    def capture(self) -> StereoPair:
        """Capture a synchronised stereo pair at the current state."""
        ...
