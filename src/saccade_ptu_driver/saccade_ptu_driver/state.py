"""Typed values the PTU driver reports: axis calibration, limits, resolution, state, statistics.

Angles in degrees, speeds in degrees/s, as everywhere in the core (the unit's positions appear
only where a field says so).
"""

from __future__ import annotations

from dataclasses import dataclass

from saccade_core.validation import finite_number, positive_number

from .errors import PtuLimitError
from .protocol import ARCSEC_PER_DEGREE, Axis, degrees_to_positions

__all__ = ["AxisInfo", "PtuLimits", "PtuResolution", "PtuState", "PtuStats"]


@dataclass(frozen=True)
class AxisInfo:
    """What the unit reported about one axis, and how its positions map to degrees.

    ``resolution_arcsec``: arc-seconds per position (``PR``/``TR``); ``min_position`` /
    ``max_position``: ``PN``/``PX`` (``TN``/``TX``); ``min_speed`` / ``max_speed``: ``PL``/``PU``
    in positions/s. ``sign`` (+1 or -1) turns the unit's direction into ours:
    ``degrees = sign * positions * resolution / 3600``. ``axis`` names it in messages.
    The ``checked_*`` methods turn a value in degrees into what the unit accepts, or raise
    :class:`PtuLimitError` naming the value and the bound (nothing has been sent then).
    """

    resolution_arcsec: float
    min_position: int
    max_position: int
    min_speed: int
    max_speed: int
    sign: int = 1
    axis: Axis = Axis.PAN

    def __post_init__(self) -> None:
        positive_number("resolution", self.resolution_arcsec, unit="arc-seconds per position")
        if not self.min_position < self.max_position:
            raise ValueError(f"position limits must satisfy min < max, got {self.min_position}..{self.max_position}")
        if not 0 <= self.min_speed <= self.max_speed or self.max_speed <= 0:
            raise ValueError(f"speed bounds must satisfy 0 <= min <= max, max > 0, got {self.min_speed}..{self.max_speed}")
        if self.sign not in (1, -1):
            raise ValueError(f"sign must be +1 or -1, got {self.sign!r}")

    @property
    def degrees_per_position(self) -> float:
        """Size of one step, degrees."""
        return self.resolution_arcsec / ARCSEC_PER_DEGREE

    def to_degrees(self, positions: float) -> float:
        """Degrees (our sign) for a unit position."""
        return self.sign * float(positions) * self.degrees_per_position

    def to_positions(self, degrees: float) -> int:
        """The nearest unit position for ``degrees`` (our sign); ``ValueError`` if not finite."""
        return degrees_to_positions(self.sign * finite_number("angle", degrees), self.resolution_arcsec)

    def speed_to_degrees(self, positions_per_s: float) -> float:
        """Degrees/s for a speed in positions/s (speeds carry no sign)."""
        return float(positions_per_s) * self.degrees_per_position

    def speed_to_positions(self, degrees_per_s: float) -> int:
        """Positions/s (rounded) for a speed in degrees/s."""
        return round(abs(float(degrees_per_s)) / self.degrees_per_position)

    def checked_target(self, degrees: float) -> int:
        """The position for a target in degrees, within ``PN``..``PX``; else :class:`PtuLimitError`."""
        label = self.axis.label
        value = finite_number(f"{label} target", degrees)
        n = self.to_positions(value)
        if self.min_position <= n <= self.max_position:
            return n
        over = n > self.max_position
        bound = self.max_position if over else self.min_position
        word = "maximum" if over == (self.sign > 0) else "minimum"
        key = f"{self.axis.value}{'X' if over else 'N'}"
        raise PtuLimitError(
            f"{label} target {value:+.4f} deg ({n} positions) is beyond the unit's {word} "
            f"{self.to_degrees(bound):+.4f} deg ({bound} positions, {key}); nothing was sent",
            axis=label,
            value=value,
            limit=self.to_degrees(bound),
        )

    def checked_speed(self, degrees_per_s: float) -> int:
        """Positions/s for a speed in deg/s, within ``PL``..``PU`` (so never 0); else :class:`PtuLimitError`."""
        label = self.axis.label
        value = finite_number(f"{label} speed", degrees_per_s)
        n = self.speed_to_positions(value)
        if value > 0 and max(self.min_speed, 1) <= n <= self.max_speed:
            return n
        over = value > 0 and n > self.max_speed
        bound, word, key = (self.max_speed, "maximum", "U") if over else (max(self.min_speed, 1), "minimum", "L")
        raise PtuLimitError(
            f"{label} speed {value:g} deg/s ({n} positions/s) is outside the unit's bounds: its {word} is "
            f"{self.speed_to_degrees(bound):.4g} deg/s ({bound} positions/s, {self.axis.value}{key})",
            axis=label,
            value=value,
            limit=self.speed_to_degrees(bound),
        )

    def checked_accel(self, degrees_per_s2: float) -> int:
        """Positions/s^2 for an acceleration in deg/s^2 (at least 1); else :class:`PtuLimitError`."""
        label = self.axis.label
        value = finite_number(f"{label} acceleration", degrees_per_s2)
        n = self.speed_to_positions(value)
        if value > 0 and n >= 1:
            return n
        raise PtuLimitError(
            f"{label} acceleration must be at least one position/s^2 ({self.degrees_per_position:.4g} deg/s^2), got {value!r} deg/s^2",
            axis=label,
            value=value,
            limit=self.degrees_per_position,
        )

    @property
    def min_degrees(self) -> float:
        """The lower angle limit in our sign, degrees."""
        return min(self.to_degrees(self.min_position), self.to_degrees(self.max_position))

    @property
    def max_degrees(self) -> float:
        """The upper angle limit in our sign, degrees."""
        return max(self.to_degrees(self.min_position), self.to_degrees(self.max_position))


@dataclass(frozen=True)
class PtuLimits:
    """Reachable angles (degrees) and speed bounds (degrees/s), as the unit reported them."""

    pan_min: float
    pan_max: float
    tilt_min: float
    tilt_max: float
    pan_speed_min: float
    pan_speed_max: float
    tilt_speed_min: float
    tilt_speed_max: float

    def contains(self, pan: float, tilt: float) -> bool:
        """Whether ``(pan, tilt)`` (degrees) lies within the limits, inclusive."""
        return self.pan_min <= pan <= self.pan_max and self.tilt_min <= tilt <= self.tilt_max


@dataclass(frozen=True)
class PtuResolution:
    """Step sizes: degrees and arc-seconds per position of each axis."""

    pan: float
    tilt: float
    pan_arcsec: float
    tilt_arcsec: float


@dataclass(frozen=True)
class PtuState:
    """Measured state at ``stamp`` (``time.monotonic()`` s: the middle of the position query's exchange).

    Velocities (degrees/s) are differences of measured positions between this and the previous
    :meth:`~saccade_ptu_driver.driver.PtuDriver.state` call (0 on the first call or after a
    pause longer than a second); not the commanded speed. ``arrived``: when the latest move ended
    (``time.monotonic()`` s; see :class:`~saccade_ptu_driver.tracking.MoveEnd`), ``None`` while moving.
    """

    pan: float
    tilt: float
    pan_velocity: float
    tilt_velocity: float
    moving: bool
    stamp: float
    arrived: float | None = None


@dataclass(frozen=True)
class PtuStats:
    """Counters for diagnostics since the driver was made.

    ``unit_errors``: ``!`` replies; ``timeouts``; ``protocol_errors``: replies of the wrong form;
    ``connection_errors``: port failures; ``reconnects``: successful re-opens after a loss;
    ``ignored_lines``: unsolicited text or noise skipped; ``stale_lines``: replies nobody waited
    for (after a timeout); ``limit_events_pan`` / ``limit_events_tilt``: asynchronous ``!P``/``!T``.
    """

    exchanges: int = 0
    unit_errors: int = 0
    timeouts: int = 0
    protocol_errors: int = 0
    connection_errors: int = 0
    reconnects: int = 0
    ignored_lines: int = 0
    stale_lines: int = 0
    limit_events_pan: int = 0
    limit_events_tilt: int = 0

    @property
    def communication_errors(self) -> int:
        """Timeouts, malformed replies and port failures."""
        return self.timeouts + self.protocol_errors + self.connection_errors

    @property
    def error_count(self) -> int:
        """Every error the wire produced, refusals by the unit included."""
        return self.communication_errors + self.unit_errors
