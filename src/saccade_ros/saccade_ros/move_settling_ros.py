"""When a move of :class:`~saccade_ros.head_ros.RosHead` has settled, and sending its command again when nothing moves.

:class:`MoveSettler` waits, the head's condition variable held, until the head is at its target a
settle time long: from the driver's motion reports (``ptu/moving``, ``ptu/arrived``) where it
publishes them (:meth:`MoveSettler.by_reports`), else from the positions alone
(:meth:`MoveSettler.by_positions`, :class:`saccade_ros.position_settling.PositionSettling`). A move
that shows no motion ``RESEND_AFTER_S`` after its command (a driver restarted, its command lost)
is sent again, at most ``MAX_RESENDS`` times.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState

from saccade_core.head import HeadState, HeadTimeout
from saccade_core.units import degrees
from saccade_ros.joint_tracker_ros import JointStateTracker
from saccade_ros.position_settling import PositionSettling

__all__ = ["MAX_RESENDS", "RESEND_AFTER_S", "MoveSettler"]

RESEND_AFTER_S = 1.0  # a move that shows no motion this long after its command is sent again (same target)
MAX_RESENDS = 3


class MoveSettler:
    """The settling of one head's moves: ``settle`` [s] at the target within ``move_timeout`` [s]."""

    def __init__(
        self,
        cond: threading.Condition,
        tracker: JointStateTracker,
        publisher: Publisher,
        logger: RcutilsLogger,
        check_open: Callable[[], None],
        settle: float,
        move_timeout: float,
    ) -> None:
        self._cond, self._tracker, self._publisher, self._logger = cond, tracker, publisher, logger
        self._check_open, self.settle, self.move_timeout = check_open, float(settle), float(move_timeout)

    def _resend(self, command: JointState, sent_at: float, resent: int, moved: bool, near: bool) -> tuple[float, int]:
        """Send ``command`` again when the move is not happening: no motion ``RESEND_AFTER_S`` after the latest send;
        the latest send and the count of resends."""
        now = time.monotonic()
        if near or moved or self._tracker.moving or now - sent_at < RESEND_AFTER_S or resent >= MAX_RESENDS:
            return sent_at, resent
        resent += 1
        pan, tilt = (degrees(v) for v in command.position)
        self._logger.warning(
            f"no motion {now - sent_at:.1f} s after the command to (pan {pan:.4f}, tilt {tilt:.4f}) deg: sending it again ({resent}/{MAX_RESENDS})"
        )
        self._publisher.publish(command)
        return now, resent

    def by_reports(
        self,
        target: tuple[float, float],
        tolerance: float,
        command: JointState,
        origin: HeadState | None,
        origin_stamp: float,
        commanded_at: float,
    ) -> HeadState:
        """Wait (the cond held) until the head is within ``tolerance`` [deg] of ``target`` and the driver reports no
        motion, a settle time long; counted from when the driver measured it there (or says the move ended)."""
        pan, tilt = target
        deadline = commanded_at + self.move_timeout
        sent_at, resent = commanded_at, 0  # the latest send (again after a resend)
        since: float | None = None
        tracker = self._tracker
        while True:
            self._check_open()
            now = time.monotonic()
            s = tracker.state
            near = s is not None and abs(s.pan - pan) <= tolerance and abs(s.tilt - tilt) <= tolerance
            moved = s is not None and origin is not None and max(abs(s.pan - origin.pan), abs(s.tilt - origin.tilt)) > tolerance
            sent_at, resent = self._resend(command, sent_at, resent, moved, near)
            if near and not tracker.moving:
                at = tracker.at_target_since(origin_stamp, commanded_at)
                since = at if since is None else min(since, at)
            else:
                since = None
            if since is not None and now - since >= self.settle:
                assert s is not None
                return s
            if now >= deadline:
                raise HeadTimeout(
                    f"PTU did not settle at (pan {pan:.4f}, tilt {tilt:.4f}) deg within {self.move_timeout} s; last state {s}, moving={tracker.moving}"
                )
            wake = since + self.settle if since is not None else now + 0.02  # to the end of the settling, exactly
            self._cond.wait(timeout=max(min(wake, deadline) - now, 0.0))

    def by_positions(self, settling: PositionSettling, command: JointState, commanded_at: float) -> HeadState:
        """Wait (the cond held) until ``settling`` finds the head at rest at its target a settle time long, counted from the
        first sample that found it there; waking when that time is up or at the next sample the period makes expected."""
        deadline = commanded_at + self.move_timeout
        sent_at, resent = commanded_at, 0
        tracker = self._tracker
        while True:
            self._check_open()
            now = time.monotonic()
            since = settling.settled_since
            if since is not None and now - since >= self.settle:
                assert tracker.state is not None
                return tracker.state
            sent_at, resent = self._resend(command, sent_at, resent, settling.moved, since is not None)
            if now >= deadline:
                raise HeadTimeout(
                    f"PTU did not settle at (pan {settling.target[0]:.4f}, tilt {settling.target[1]:.4f}) deg "
                    f"within {self.move_timeout} s; last state {tracker.state}, judged from joint_states alone "
                    "(the driver publishes no ptu/moving)"
                )
            period = tracker.period
            # the next sample wakes the wait at once; without it, wake a quarter period after it was due
            wake = since + self.settle if since is not None else max(tracker.state_time + 1.25 * period, now + 0.25 * period)
            resend_at = sent_at + RESEND_AFTER_S if resent < MAX_RESENDS and not settling.moved else math.inf
            self._cond.wait(timeout=max(min(wake, deadline, resend_at) - now, 0.001))
