"""Trapezoidal single-axis motion profiles, as a stepper-driven pan-tilt unit moves.

Units: any consistent length unit ``u`` and seconds. The PTU-D46 emulator
(:mod:`saccade_sim.ptu_emulator`) uses PTU *positions* (steps) for ``u``; degrees work just as
well. Speeds are in ``u/s``, accelerations in ``u/s^2``, times are absolute seconds on any
monotonic clock the caller chooses (the functions never read a clock themselves: pure).

The profile follows the PTU-D46 manual: an axis starts at its *base speed* (the speed a stepper
can start at without ramping; the velocity jumps from 0 to the base speed), accelerates at the
set acceleration up to the desired speed, cruises, decelerates back to the base speed and stops.
A new target may be given at any time while moving ("on the fly"): the axis re-plans from its
current position and velocity, decelerating and reversing first where it is moving away from the
new target or cannot stop before it. A desired-speed change is applied on the fly as well; an
acceleration change takes effect at the next command (the manual: acceleration is "not on the
fly").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from saccade_core.validation import finite_number, non_negative_number, positive_number

__all__ = ["TrapezoidalAxis", "move_duration"]

_EPS = 1e-9


@dataclass(frozen=True)
class _Segment:
    """Constant-acceleration piece of a plan: starts at ``t0`` from ``p0`` with velocity ``v0``."""

    t0: float
    duration: float
    p0: float
    v0: float
    a: float

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    def position(self, t: float) -> float:
        dt = min(max(t - self.t0, 0.0), self.duration)
        return self.p0 + self.v0 * dt + 0.5 * self.a * dt * dt

    def velocity(self, t: float) -> float:
        dt = min(max(t - self.t0, 0.0), self.duration)
        return self.v0 + self.a * dt


def _stop_distance(speed: float, accel: float, base: float) -> float:
    """Distance needed to stop from ``speed`` (>= 0): ramp down to ``base``, then stop at once."""
    if speed <= base:
        return 0.0
    return (speed * speed - base * base) / (2.0 * accel)


def _plan(p: float, v: float, target: float, vmax: float, accel: float, base: float, t: float) -> list[_Segment]:
    """Segments taking the axis from ``(p, v)`` at time ``t`` to rest at ``target``."""
    base = min(base, vmax)
    d = target - p
    if abs(d) <= _EPS and abs(v) <= base + _EPS:
        return []
    s = 1.0 if d > 0 else -1.0
    u = v * s  # speed toward the target (negative: moving away)
    dist = abs(d)
    if u < -_EPS or _stop_distance(abs(v), accel, base) > dist + _EPS:
        # Moving away, or too fast to stop in time: ramp down to a stop, then plan from rest.
        segs: list[_Segment] = []
        speed = abs(v)
        if speed > base:
            dur = (speed - base) / accel
            segs.append(_Segment(t, dur, p, v, -math.copysign(accel, v)))
            p = segs[-1].position(t + dur)
            t += dur
        return segs + _plan(p, 0.0, target, vmax, accel, base, t)
    u0 = max(u, base)  # a stepper starts at (or above) its base speed
    if u0 <= vmax:
        vp = vmax
        d1 = (vp * vp - u0 * u0) / (2.0 * accel)
        d3 = (vp * vp - base * base) / (2.0 * accel)
        if d1 + d3 > dist:  # triangular profile: never reaches the desired speed
            vp = math.sqrt(max((2.0 * accel * dist + u0 * u0 + base * base) / 2.0, u0 * u0))
            d1 = (vp * vp - u0 * u0) / (2.0 * accel)
            d3 = (vp * vp - base * base) / (2.0 * accel)
        a1 = accel
    else:  # faster than the (lowered) desired speed: slow down to it first
        vp = vmax
        d1 = (u0 * u0 - vp * vp) / (2.0 * accel)
        d3 = (vp * vp - base * base) / (2.0 * accel)
        a1 = -accel
    cruise = max(dist - d1 - d3, 0.0)
    segs = []
    pos = p
    for dur, v0, a in (
        (abs(vp - u0) / accel, s * u0, s * a1),
        (cruise / vp if vp > 0 else 0.0, s * vp, 0.0),
        ((vp - base) / accel, s * vp, -s * accel),
    ):
        if dur > 0.0:
            seg = _Segment(t, dur, pos, v0, a)
            segs.append(seg)
            pos = seg.position(seg.t1)
            t = seg.t1
    return segs


def move_duration(distance: float, speed: float, accel: float, base_speed: float = 0.0) -> float:
    """Seconds a rest-to-rest move over ``|distance|`` takes under a trapezoidal profile.

    ``speed`` (u/s) is the desired (cruise) speed, ``accel`` (u/s^2) the acceleration and
    deceleration, ``base_speed`` (u/s) the start/stop speed reached at once (0: a pure
    trapezoid). ``base_speed`` above ``speed`` is taken as ``speed``.
    """
    distance = abs(finite_number("distance", distance))
    speed = positive_number("speed", speed)
    accel = positive_number("accel", accel)
    base_speed = non_negative_number("base_speed", base_speed)
    segs = _plan(0.0, 0.0, distance, speed, accel, base_speed, 0.0)
    return segs[-1].t1 if segs else 0.0


class TrapezoidalAxis:
    """One axis moving under speed and acceleration limits; re-targetable while it moves.

    All methods that depend on time take ``now`` (seconds, monotonic, non-decreasing across
    calls); a ``now`` earlier than the last command is read as the time of that command.
    """

    def __init__(
        self,
        *,
        speed: float,
        accel: float,
        base_speed: float = 0.0,
        position: float = 0.0,
        now: float = 0.0,
    ) -> None:
        """``speed`` (u/s) desired speed, ``accel`` (u/s^2), ``base_speed`` (u/s) start/stop speed."""
        self._speed = positive_number("speed", speed)
        self._accel = positive_number("accel", accel)
        self._pending_accel = self._accel
        self._base = non_negative_number("base_speed", base_speed)
        self._target = float(position)
        self._rest = float(position)
        self._t0 = float(now)
        self._segments: list[_Segment] = []

    # -- settings ---------------------------------------------------------------------------
    @property
    def speed(self) -> float:
        """Desired (cruise) speed, u/s."""
        return self._speed

    @property
    def accel(self) -> float:
        """Acceleration the next command will use, u/s^2."""
        return self._pending_accel

    @property
    def base_speed(self) -> float:
        """Start/stop speed, u/s."""
        return self._base

    def set_speed(self, speed: float, now: float) -> None:
        """Change the desired speed on the fly (a moving axis re-plans from ``now``)."""
        self._speed = positive_number("speed", speed)
        if self.is_moving(now):
            self._replan(self._target, now)

    def set_accel(self, accel: float) -> None:
        """Change the acceleration; it takes effect at the next :meth:`command` or :meth:`halt`."""
        self._pending_accel = positive_number("accel", accel)

    def set_base_speed(self, base_speed: float) -> None:
        """Change the base (start/stop) speed; takes effect at the next plan."""
        self._base = non_negative_number("base_speed", base_speed)

    # -- motion -----------------------------------------------------------------------------
    @property
    def target(self) -> float:
        """Where the axis is heading (or rests), u."""
        return self._target

    def arrival_time(self) -> float:
        """Time at which the current plan ends (the axis is at rest from then on), s."""
        return self._segments[-1].t1 if self._segments else self._t0

    def command(self, target: float, now: float) -> float:
        """Head for ``target`` (u) from the state at ``now``; returns the seconds until arrival."""
        target = finite_number("target", target)
        self._accel = self._pending_accel
        self._replan(target, now)
        return max(self.arrival_time() - max(now, self._t0), 0.0)

    def halt(self, now: float) -> float:
        """Decelerate to a stop as quickly as the acceleration allows; returns the stop position."""
        self._accel = self._pending_accel
        p, v = self.position(now), self.velocity(now)
        base = min(self._base, self._speed)
        stop = p + math.copysign(_stop_distance(abs(v), self._accel, base), v) if v else p
        self._replan(stop, now)
        return stop

    def place(self, position: float, now: float) -> None:
        """Put the axis at rest at ``position`` at once (a hard stop, or a re-homing)."""
        self._t0 = max(float(now), self._t0)
        self._target = self._rest = float(position)
        self._segments = []

    def position(self, now: float) -> float:
        """Position at ``now``, u."""
        seg = self._segment_at(now)
        return self._rest if seg is None else seg.position(now)

    def velocity(self, now: float) -> float:
        """Signed velocity at ``now``, u/s (0 at rest)."""
        seg = self._segment_at(now)
        return 0.0 if seg is None else seg.velocity(now)

    def is_moving(self, now: float) -> bool:
        """Whether the plan is still running at ``now``."""
        return bool(self._segments) and now < self.arrival_time()

    # -- internals --------------------------------------------------------------------------
    def _segment_at(self, now: float) -> _Segment | None:
        if not self._segments:
            return None
        now = max(now, self._t0)
        if now >= self._segments[-1].t1:
            return None
        for seg in self._segments:
            if now < seg.t1:
                return seg
        return None  # pragma: no cover - guarded above

    def _replan(self, target: float, now: float) -> None:
        now = max(float(now), self._t0)
        p, v = self.position(now), self.velocity(now)
        self._segments = _plan(p, v, target, self._speed, self._accel, self._base, now)
        self._t0 = now
        self._target = self._rest = target
