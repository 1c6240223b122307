"""A simulated head whose cameras and room misbehave: per-camera exposure, JPEG, a thing in front of the target.

Until the simulator's own ``messy`` world lands, this wraps :class:`saccade_sim.head.SimulatedHead`
(a :class:`saccade_core.head.Head`) and alters each captured pair:

* ``exposure``: each camera's gain and offset drawn afresh for every capture, independently
  (gain uniform in ``gain_range``, offset in ``offset_range`` grey levels, clipped to 8 bits): an
  auto-exposure that drifts on its own in each camera;
* ``jpeg``: each image JPEG-compressed and decoded, its quality drawn per image from
  ``jpeg_quality``;
* ``occluder_px``: a textured square of that side (a crop of a ``skimage.data`` photograph, new for
  every :meth:`PerturbedHead.hide`) pasted over the true position of the 3-D point given to
  :meth:`PerturbedHead.hide`, in both images, displaced by up to ``occluder_jitter_px`` per capture
  (it moves): the target is not there.

Every random choice comes from ``random_state``. Evaluation helper for tests and experiments only.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from saccade_core.head import HeadLimits, HeadState, StereoPair
from saccade_sim.ground_truth import GroundTruth
from saccade_sim.head import SimulatedHead
from saccade_sim.textures import PHOTOS, photo

__all__ = ["WORLDS", "Perturbation", "PerturbedHead"]

UInt8Image = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class Perturbation:
    """What the cameras and the room add (see the module docstring)."""

    exposure: bool = False
    jpeg: bool = False
    occluder_px: int = 0  # side of the square over the target after hide(); 0: none
    gain_range: tuple[float, float] = (0.6, 1.4)
    offset_range: tuple[float, float] = (-25.0, 25.0)  # grey levels
    jpeg_quality: tuple[int, int] = (70, 85)  # inclusive
    occluder_jitter_px: float = 8.0


WORLDS: dict[str, Perturbation] = {
    "clean": Perturbation(),
    "exposure": Perturbation(exposure=True),
    "jpeg": Perturbation(jpeg=True),
    "exposure+jpeg": Perturbation(exposure=True, jpeg=True),
    "occluded": Perturbation(occluder_px=81),
    "occluded+exposure+jpeg": Perturbation(exposure=True, jpeg=True, occluder_px=81),
}


class PerturbedHead:
    """A :class:`~saccade_core.head.Head`: ``head`` with ``perturbation`` applied to every captured pair."""

    def __init__(self, head: SimulatedHead, perturbation: Perturbation, random_state: int | np.random.Generator | None = None) -> None:
        self.head = head
        self.perturbation = perturbation
        self.rng = random_state if isinstance(random_state, np.random.Generator) else np.random.default_rng(random_state)
        self._hidden: npt.NDArray[np.float64] | None = None
        self._occluder: UInt8Image | None = None

    @property
    def limits(self) -> HeadLimits:
        return self.head.limits

    @property
    def image_size(self) -> tuple[int, int]:
        return self.head.image_size

    @property
    def ground_truth(self) -> GroundTruth:
        return self.head.ground_truth

    def state(self) -> HeadState:
        return self.head.state()

    def move_to(self, pan: float, tilt: float) -> HeadState:
        return self.head.move_to(pan, tilt)

    def hide(self, point: npt.ArrayLike | None) -> None:
        """Cover the 3-D ``point`` (world metres) in every later capture with a new occluder (``None``: uncover)."""
        side = self.perturbation.occluder_px
        self._hidden = None if point is None or side <= 0 else np.asarray(point, dtype=np.float64).reshape(3)
        if self._hidden is not None:
            source = photo(str(self.rng.choice(PHOTOS)))
            y = int(self.rng.integers(0, source.shape[0] - side))
            x = int(self.rng.integers(0, source.shape[1] - side))
            self._occluder = np.ascontiguousarray(source[y : y + side, x : x + side])

    def capture(self) -> StereoPair:
        pair = self.head.capture()
        images = [pair.left.copy(), pair.right.copy()]
        if self._hidden is not None and self._occluder is not None:
            shift = self.rng.uniform(-1.0, 1.0, 2) * self.perturbation.occluder_jitter_px
            where = self.head.ground_truth.project(self._hidden, (pair.state.pan, pair.state.tilt), centred=False)
            for image, xy in zip(images, where, strict=True):
                _paste(image, self._occluder, np.asarray(xy, dtype=np.float64).reshape(2) + shift)
        images = [self._camera(image) for image in images]
        return StereoPair(left=images[0], right=images[1], stamp=pair.stamp, state=pair.state)

    def _camera(self, image: UInt8Image) -> UInt8Image:
        p = self.perturbation
        if p.exposure:
            gain, offset = self.rng.uniform(*p.gain_range), self.rng.uniform(*p.offset_range)
            image = np.clip(image.astype(np.float32) * gain + offset, 0, 255).astype(np.uint8)
        if p.jpeg:
            quality = int(self.rng.integers(p.jpeg_quality[0], p.jpeg_quality[1] + 1))
            ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
            if not ok:
                raise ValueError(f"OpenCV could not JPEG-encode a {image.shape} image at quality {quality}")
            image = np.asarray(cv2.imdecode(data, cv2.IMREAD_UNCHANGED), dtype=np.uint8)
        return image


def _paste(image: UInt8Image, patch: UInt8Image, centre: npt.NDArray[np.float64]) -> None:
    """Paste ``patch`` centred at ``centre`` (image coordinates) into ``image``, clipped to it."""
    if not np.all(np.isfinite(centre)):
        return
    side = patch.shape[0]
    x0, y0 = int(round(centre[0])) - side // 2, int(round(centre[1])) - side // 2
    h, w = image.shape[:2]
    xa, ya, xb, yb = max(x0, 0), max(y0, 0), min(x0 + side, w), min(y0 + side, h)
    if xa < xb and ya < yb:
        image[ya:yb, xa:xb] = patch[ya - y0 : yb - y0, xa - x0 : xb - x0]
