"""Motion-done detection from sampled positions (pure; the driver feeds it).

The PTU-D46 reports whole positions (steps). An axis is *done* when

* it reports exactly the commanded target (integer steps: an exact, meaningful comparison), or
* it has reported the same position for at least ``settle`` seconds (it stopped short: a halt,
  a limit hit, a stall, a command from elsewhere). ``settle`` is never shorter than 2.5 steps
  at the axis' speed, so a slow axis is not taken for a stopped one.

Otherwise it is moving (also when only one sample was taken: unknown counts as moving).

When a move *ended* (:class:`MoveEnd`) is known more closely than the sample that finds it done: the
driver predicts the end from the unit's trapezoidal profile, and a sample after that prediction that
finds every axis exactly at its target confirms it (the end then lies between the last sample that saw
motion and this one, and the profile says where). Settling is counted from there, not from the sample,
which comes up to a query's exchange (some 20 ms at 9600 baud) later.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from saccade_core.validation import positive_number

__all__ = ["AxisTracker", "MoveEnd"]


@dataclass
class _Seen:
    position: int
    first: float  # when this position was first seen, s
    last: float  # when it was last seen, s


class AxisTracker:
    """Tracks one axis: its commanded target and when its reported position last changed."""

    def __init__(self, settle: float = 0.1) -> None:
        self._settle = positive_number("settle", settle, unit="s")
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


class MoveEnd:
    """When the latest commanded move ended (``time.monotonic()`` s), from its predicted end and the samples.

    The end is the *predicted* one when the first sample that finds the motion done finds every axis at
    its target and no sample taken after the prediction still saw motion (the profile held), clipped to
    lie after the command was sent and the last sample that saw motion, and not after the confirming
    sample. Otherwise (no prediction, an axis stopped short, the unit slower than its profile) it is the
    confirming sample's stamp: what a sampled position alone can tell.
    """

    def __init__(self) -> None:
        self._sent = -math.inf  # when the latest move's command went out
        self._predicted: float | None = None
        self._last_motion = -math.inf  # stamp of the latest sample that saw motion since that command
        self._late = False  # a sample taken after the predicted end still saw motion
        self.ended: float | None = None  # the latest move's end, None while it moves or before any sample

    def commanded(self, sent: float, predicted: float | None) -> None:
        """A move was commanded at ``sent`` (before its command went out), predicted to end at ``predicted``
        (``None``: no prediction, e.g. a halt or a reset)."""
        self._sent, self._predicted = float(sent), predicted
        self._last_motion, self._late, self.ended = -math.inf, False, None

    def observe(self, asked: float, stamp: float, moving: bool, at_target: bool) -> float | None:
        """A sample asked for at ``asked`` and stamped ``stamp`` found the head ``moving`` (or not) and every axis
        exactly at its target (``at_target``); returns the move's end once it is done, else ``None``."""
        if moving:
            self._last_motion = stamp
            self._late = self._late or (self._predicted is not None and asked >= self._predicted)
            self.ended = None
        elif self.ended is None:
            end = stamp
            if self._predicted is not None and at_target and not self._late:
                end = min(max(self._predicted, self._sent, self._last_motion), stamp)
            self.ended = end
        return self.ended
