"""The PTU's step learned from the positions a driver reports, for a driver that does not say it.

A stepper PTU only stands at whole steps, and a driver such as flir_ptu reports ``count *
resolution``: every position one axis reports lies on a grid of the step. :class:`StepEstimator`
finds that grid as the greatest common divisor (within ``tolerance``) of the differences between
the distinct positions seen, updated with each new one (Euclid's algorithm on floats). It answers
only once the data pin the step down: ``MIN_POSITIONS`` distinct positions, the divisor unchanged by
the last ``CONFIRMATIONS`` of them, and ``MIN_RESTS`` of them positions the axis stood at (reported
twice in a row: where moves end, at targets truncated to whole steps, so unrelated to each other;
positions sampled in a steady cruise can all be multiples of the distance covered per sample). It
says so when the positions lie on no grid (a driver that interpolates or adds noise): then the step
must be given. Pure (no ROS); degrees.
"""

from __future__ import annotations

import math

from saccade_core.validation import finite_number, positive_number

__all__ = ["StepEstimator", "float_gcd"]

_MAX_STEPS_OVER_RANGE = 1e6  # a grid finer than the spread of the positions over this is no grid but round-off


def float_gcd(a: float, b: float, tolerance: float) -> float:
    """The largest ``g`` of which ``a`` and ``b`` (>= 0) are whole multiples within ``tolerance`` (Euclid on floats)."""
    a, b = abs(a), abs(b)
    if a < b:
        a, b = b, a
    while b > tolerance:
        r = math.fmod(a, b)
        if r > b - tolerance:  # a multiple of b but for round-off above it
            r = 0.0
        a, b = b, r
    return a


class StepEstimator:
    """The step of one axis from the positions it reports [deg] (see the module docstring).

    ``tolerance``: round-off a reported position may carry [deg], far below any step and far above the float
    error of ``count * resolution`` converted between radians and degrees [1e-7]. An answer needs
    ``MIN_POSITIONS`` distinct positions, the divisor unchanged by the last ``CONFIRMATIONS`` of them, and
    ``MIN_RESTS`` positions the axis stood at.
    """

    MIN_POSITIONS = 12  # the differences of 12 positions on a grid share a factor 2 by chance once in 2000
    CONFIRMATIONS = 6
    MIN_RESTS = 3  # where the axis stood: the start and the ends of two moves

    def __init__(self, tolerance: float = 1e-7) -> None:
        self.tolerance = positive_number("tolerance", tolerance, unit="deg")
        self._first: float | None = None
        self._last: float | None = None
        self._low = self._high = math.nan
        self._gcd = 0.0
        self._distinct = 0
        self._unchanged = 0
        self._rests = 0
        self._rest_counted = False  # whether the current position (the last one) is counted as a rest

    def add(self, position: float) -> None:
        """One reported position [deg]; the same as the last one adds nothing."""
        p = finite_number("position", position)
        if self._first is None:
            self._first, self._last, self._low, self._high, self._distinct = p, p, p, p, 1
            return
        assert self._last is not None
        if abs(p - self._last) <= self.tolerance:
            if not self._rest_counted:
                self._rests, self._rest_counted = self._rests + 1, True
            return
        self._last, self._rest_counted = p, False
        self._distinct += 1
        self._low, self._high = min(self._low, p), max(self._high, p)
        new = float_gcd(self._gcd, p - self._first, self.tolerance) if self._gcd > 0 else abs(p - self._first)
        self._unchanged = self._unchanged + 1 if abs(new - self._gcd) <= self.tolerance else 0
        self._gcd = new

    @property
    def positions_seen(self) -> int:
        """Distinct positions so far (a repeat of the last one is not counted)."""
        return self._distinct

    @property
    def quantised(self) -> bool:
        """False once the positions are seen to lie on no grid of steps (the divisor fell to round-off)."""
        spread = self._high - self._low
        return not (self._distinct >= 2 and spread > 0 and self._gcd * _MAX_STEPS_OVER_RANGE < spread)

    @property
    def step(self) -> float | None:
        """The step [deg] once the positions pin it down, else ``None`` (too few, or not :attr:`quantised`)."""
        if self._distinct < self.MIN_POSITIONS or self._unchanged < self.CONFIRMATIONS or self._rests < self.MIN_RESTS or not self.quantised:
            return None
        return self._gcd
