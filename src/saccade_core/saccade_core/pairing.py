"""Left and right images paired by their stamps: the one pairing rule of the live head, the observer and the bags.

Pure Python: no ROS, no numpy.
"""

from __future__ import annotations

from typing import Generic, TypeVar

__all__ = ["StampPairer"]

P = TypeVar("P")  # what the caller attaches to an image (messages, bytes, arrays)


class StampPairer(Generic[P]):
    """Left and right images paired by equal stamps (within ``tolerance`` s), in order of completion.

    An image pairs with the waiting image of the other side whose stamp is nearest to its own (two
    exposures can lie within the tolerance, e.g. a stream frame and a pair exposed on request, and
    their halves can arrive interleaved). Keeps the latest ``keep`` unpaired images per side; an image
    whose partner never comes is dropped.
    """

    def __init__(self, tolerance: float = 1e-3, keep: int = 8) -> None:
        self.tolerance, self.keep = float(tolerance), int(keep)
        self._pending: tuple[list[tuple[float, P]], list[tuple[float, P]]] = ([], [])

    def add(self, side: int, stamp: float, image: P) -> tuple[float, P, P] | None:
        """Add the ``side`` (0 left, 1 right) image stamped ``stamp``; ``(stamp, left, right)`` when it completes a pair,
        ``stamp`` the later of the two images' stamps (the pair's, whichever side arrived last)."""
        mine, other = self._pending[side], self._pending[1 - side]
        near = [(abs(s - stamp), k) for k, (s, _) in enumerate(other) if abs(s - stamp) <= self.tolerance]
        match = min(near)[1] if near else None
        if match is None:
            mine.append((stamp, image))
            del mine[: -self.keep]
            return None
        partner_stamp, partner = other.pop(match)
        del other[:match]  # older unpaired images of the other side will never pair
        later = max(stamp, partner_stamp)
        return (later, image, partner) if side == 0 else (later, partner, image)
