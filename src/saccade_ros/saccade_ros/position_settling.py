"""When a move has settled, judged from the reported positions alone. Pure (no ROS); degrees, seconds.

For a driver that publishes only ``joint_states`` (no ``ptu/moving``, no ``ptu/arrived``, e.g.
flir_ptu at 10 Hz): the head has settled once two consecutive samples measured after the command
agree (within ``agree``: half a step) and lie within ``tolerance`` of the target; the settling time
counts from the first of them, the first sample that found the head at the target. With the step
not yet known (``tolerance`` ``None``) the head must have left where it started and come to rest,
or stay put for ``REST_SAMPLES`` samples (a move too short for the unit to make).
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["PositionSettling"]

Position = tuple[float, float]


def _distance(a: Sequence[float], b: Sequence[float]) -> float:
    return max(abs(a[0] - b[0]), abs(a[1] - b[1]))


class PositionSettling:
    """One move's settling from its samples (see the module docstring).

    ``origin``: the last position before the command (``None``: not known); ``target`` [deg];
    ``commanded_at``: when the command was sent (samples measured earlier do not count), in the
    samples' clock [s]; ``tolerance`` [deg] or ``None``; ``agree`` [deg].
    """

    REST_SAMPLES = 5  # at rest where it started, step unknown: this many samples (0.5 s at 10 Hz) say it stays

    def __init__(self, origin: Position | None, target: Position, commanded_at: float, tolerance: float | None, agree: float) -> None:
        if not agree > 0 or (tolerance is not None and not tolerance > 0):
            raise ValueError(f"agree and tolerance must be > 0 deg, got {agree!r}, {tolerance!r}")
        self.origin, self.target, self.commanded_at = origin, target, float(commanded_at)
        self.tolerance, self.agree = tolerance, float(agree)
        self._last: tuple[float, Position] | None = None
        self._run_start: float | None = None  # when the current run of agreeing samples at the target began
        self._run_length = 0
        self._moved = False
        self.samples = 0  # counted samples (measured after the command)

    def _near(self, position: Position) -> bool:
        return self.tolerance is None or _distance(position, self.target) <= self.tolerance

    def add(self, measured: float, position: Sequence[float]) -> None:
        """A sample measured at ``measured`` [s]; one measured before the command is ignored."""
        if measured < self.commanded_at:
            return
        p = (float(position[0]), float(position[1]))
        self.samples += 1
        if self.origin is not None and _distance(p, self.origin) > self.agree:
            self._moved = True
        last, self._last = self._last, (measured, p)
        if last is not None and self._near(last[1]) and self._near(p) and _distance(last[1], p) <= self.agree:
            if self._run_start is None:
                self._run_start, self._run_length = last[0], 1
            self._run_length += 1
        else:
            self._run_start, self._run_length = None, 0

    @property
    def settled_since(self) -> float | None:
        """When the head was first measured where it came to rest at the target [s], or ``None`` (not settled)."""
        if self._run_start is None:
            return None
        if self.tolerance is None and not self._moved and self._run_length < self.REST_SAMPLES:
            return None
        return self._run_start

    @property
    def moved(self) -> bool:
        """Whether a counted sample has left where the head stood before the command."""
        return self._moved

    @property
    def position(self) -> Position | None:
        """The latest counted sample's position [deg]."""
        return self._last[1] if self._last is not None else None
