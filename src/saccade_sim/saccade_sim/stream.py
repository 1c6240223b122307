"""What happens to frames on their way from the cameras: lost frames and imprecise stamps.

Properties of a camera's stream, not of its images: the ``sim`` node does not publish a lost
frame and stamps the others with :meth:`FrameStream.stamp`; the direct head skips a pair of which
either image was lost (its clock moves on a frame period per lost pair) and stamps the pair with
the left camera's stamp. Decisions are deterministic in ``(seed, frame, camera)``.
"""

from __future__ import annotations

from .random_streams import stream
from .world_specs import FrameDropSpec, StampJitterSpec

__all__ = ["FrameStream"]


class FrameStream:
    """Frame drops and stamp errors of the two cameras' streams (either may be off: ``None``)."""

    def __init__(self, drops: FrameDropSpec | None, jitter: StampJitterSpec | None, seed: int = 0) -> None:
        self.drops = drops
        self.jitter = jitter
        self.seed = int(seed)

    def dropped(self, frame: int, camera: int) -> bool:
        """Whether camera ``camera``'s image of frame ``frame`` is lost."""
        if self.drops is None or self.drops.probability <= 0.0:
            return False
        return bool(stream(self.seed, "frame_drops", frame, camera).random() < self.drops.probability)

    def pair_dropped(self, frame: int) -> bool:
        """Whether either image of frame ``frame`` is lost."""
        return self.dropped(frame, 0) or self.dropped(frame, 1)

    def stamp(self, true_s: float, frame: int, camera: int) -> float:
        """The stamp camera ``camera``'s image of frame ``frame`` carries, for a true exposure start ``true_s`` (s)."""
        if self.jitter is None:
            return float(true_s)
        error = self.jitter.std_s * float(stream(self.seed, "stamp_jitter", frame, camera).standard_normal())
        return float(true_s) + self.jitter.offset_s + error
