"""Motion-done detection from sampled positions (pure; the driver feeds it).

The PTU-D46 reports whole positions (steps). An axis is *done* when

* it reports exactly the commanded target (integer steps: an exact, meaningful comparison), or
* it has reported the same position for at least ``settle`` seconds (it stopped short: a halt,
  a limit hit, a stall, a command from elsewhere). ``settle`` is never shorter than 2.5 steps
  at the axis' speed, so a slow axis is not taken for a stopped one.

Otherwise it is moving (also when only one sample was taken: unknown counts as moving).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["AxisTracker"]


@dataclass
class _Seen:
    position: int
    first: float  # when this position was first seen, s
    last: float  # when it was last seen, s


class AxisTracker:
    """Tracks one axis: its commanded target and when its reported position last changed."""

    def __init__(self, settle: float = 0.1) -> None:
        if not settle > 0:
            raise ValueError(f"settle must be > 0 s, got {settle!r}")
        self._settle = float(settle)
        self._speed = 0.0  # positions/s, 0 if unknown
        self.target: int | None = None
        self._seen: _Seen | None = None
        self._commanded_at: float | None = None
        self._last_position: int | None = None

    @property
    def speed(self) -> float:
        """The axis' desired speed, positions/s (0 if unknown)."""
        return self._speed

    @property
    def last_position(self) -> int | None:
        """The last position sampled since the last command, else ``None``."""
        return self._seen.position if self._seen is not None else self._last_position

    def settle_time(self) -> float:
        """Seconds without a change after which the axis counts as stopped."""
        return max(self._settle, 2.5 / self._speed) if self._speed > 0 else self._settle

    def set_speed(self, positions_per_s: float) -> None:
        """The axis' desired speed, positions/s (0 if unknown)."""
        self._speed = max(float(positions_per_s), 0.0)

    def commanded(self, target: int | None, now: float) -> None:
        """A new target was sent at ``now`` (``None``: halted, reset, or otherwise unknown)."""
        self.target = target
        if self._seen is not None:
            self._last_position = self._seen.position
        self._seen = None
        self._commanded_at = now

    def observe(self, position: int, now: float) -> bool:
        """Record a sampled position; returns whether the axis is still moving."""
        seen = self._seen
        if seen is None or seen.position != position:
            self._seen = seen = _Seen(position, now, now)
        else:
            seen.last = now
        if self.target is not None and position == self.target:
            return False
        return now - seen.first < self.settle_time()

    def needs_second_look(self, now: float) -> bool:
        """Whether one fresh sample cannot tell: the last sample (or command) is over a settle time old.

        Right after a command one sample suffices (the axis has just been told to move).
        """
        last = self._seen.last if self._seen is not None else self._commanded_at
        return last is None or now - last > self.settle_time()
