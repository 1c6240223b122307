"""Saccades found in a stream of joint states, commands and stereo pairs (what a bag, or a graph one listens to, holds).

Learning from an exploration that someone else drove (a recorded bag, a bag being played, a head
moved by another node) needs, for every saccade, the settled stereo pair before it, the one after
it, the measured states and the commanded target. :class:`SaccadeSegmenter` finds them
incrementally, message by message, so offline learning from a bag
(:func:`saccade_learner.bag_learning.learn_from_bag`) and the learner node observing a live graph
(its ``observe`` mode) cut the same stream into the same saccades.

The rules (degrees and seconds; times are header stamps, i.e. acquisition times):

* the joint states are cut into *stationary runs*: maximal runs of consecutive states within
  ``tolerance_deg`` of the run's first state; a run's state is its last sample;
* a stereo pair is *settled* when its stamp lies in a run at least ``settle_s`` after the run began
  and no later than the run's last joint state (the stream's last run may end ``end_margin_s``
  after its last joint state, see :meth:`SaccadeSegmenter.finish`);
* the first settled pair of each run (in stream order) is the *view* at that state; consecutive
  views make a saccade; its target is the last command stamped after the first view and no later
  than the second (the reached state when there is none).

A view is final once its run has ended (a joint state left the tolerance) and a pair stamped after
the run's end has arrived (so no earlier pair can still come): the saccade ending at a view is
reported then, typically one move later. Left and right images pair up by their stamps
(:class:`saccade_core.pairing.StampPairer`). Pure: no ROS.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np
import numpy.typing as npt

from saccade_core.head import HeadState

__all__ = [
    "ObservedSaccade",
    "SaccadeSegmenter",
    "SettleCriteria",
    "SettledView",
    "StationaryRun",
    "stationary_runs",
]

_MAX_ENDED = 1000  # ended runs waiting for a later pair (a minute of moving joint states at 20 Hz)

P = TypeVar("P")  # what the caller attaches to a stereo pair (messages, bytes, images)


@dataclass(frozen=True)
class SettleCriteria:
    """When the head counts as settled (see the module documentation); degrees and seconds."""

    tolerance_deg: float = 1e-3
    settle_s: float = 0.1
    end_margin_s: float = 0.5
    pair_tolerance_s: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("tolerance_deg", "settle_s", "end_margin_s", "pair_tolerance_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class StationaryRun:
    """Joint states constant (within tolerance) from ``start`` to ``end`` [s] at ``state`` [deg]."""

    start: float
    end: float
    state: HeadState


def stationary_runs(stamps: npt.ArrayLike, states: npt.ArrayLike, tolerance_deg: float) -> list[StationaryRun]:
    """Maximal runs of consecutive joint states within ``tolerance_deg`` of the run's first state.

    ``stamps (n,)`` seconds ascending, ``states (n, 2)`` degrees. A run's state is its last sample.
    """
    t = np.asarray(stamps, dtype=np.float64).reshape(-1)
    q = np.asarray(states, dtype=np.float64).reshape(-1, 2)
    if t.shape[0] != q.shape[0]:
        raise ValueError(f"stamps {t.shape} and states {q.shape} differ in length")
    runs: list[StationaryRun] = []
    first = 0
    for k in range(1, t.shape[0] + 1):
        if k == t.shape[0] or np.max(np.abs(q[k] - q[first])) > tolerance_deg:
            runs.append(StationaryRun(float(t[first]), float(t[k - 1]), HeadState(float(q[k - 1, 0]), float(q[k - 1, 1]))))
            first = k
    return runs


@dataclass(frozen=True)
class SettledView(Generic[P]):
    """The first settled stereo pair of a stationary run: its stamp [s], the run's state [deg], the caller's payload."""

    stamp: float
    state: HeadState
    payload: P
    run: int  # index of the run among the runs long enough to hold a view


@dataclass(frozen=True)
class ObservedSaccade(Generic[P]):
    """Two consecutive views and the commanded target [deg] between them."""

    before: SettledView[P]
    after: SettledView[P]
    target: tuple[float, float]
    skipped_runs: int  # runs long enough for a view but without a settled pair in between (the saccade joins them)


@dataclass
class _Candidate(Generic[P]):
    stamp: float
    payload: P


@dataclass
class _Run(Generic[P]):
    start: float
    first: HeadState
    end: float
    state: HeadState
    view: _Candidate[P] | None = None  # its first settled pair


class SaccadeSegmenter(Generic[P]):
    """Incremental segmentation (module documentation): feed the stream, collect the saccades.

    Every feeding method returns the saccades completed by that message (usually none). Joint
    states must come in stamp order (one publisher does that), pairs too: a pair stamped no later
    than an earlier one is ignored.
    """

    def __init__(self, criteria: SettleCriteria | None = None) -> None:
        self.criteria = criteria if criteria is not None else SettleCriteria()
        self._open: _Run[P] | None = None
        self._closed: deque[_Run[P]] = deque()  # ended runs whose view may still come
        self._pending: deque[_Candidate[P]] = deque()  # pairs stamped after the open run's last joint state
        self._previous: SettledView[P] | None = None  # the last view
        self._commands: list[tuple[float, float, float]] = []  # (stamp, pan, tilt) after the last view, sorted
        self._n_runs = 0  # ended runs long enough for a view
        self._last_pair = -math.inf
        self.n_joint_states = 0
        self.n_pairs = 0
        self.n_views = 0

    def joint_state(self, stamp: float, pan: float, tilt: float) -> list[ObservedSaccade[P]]:
        """A measured state ``(pan, tilt)`` [deg] stamped ``stamp`` [s]."""
        self.n_joint_states += 1
        state, run = HeadState(float(pan), float(tilt)), self._open
        if run is not None and max(abs(state.pan - run.first.pan), abs(state.tilt - run.first.tilt)) <= self.criteria.tolerance_deg:
            run.end, run.state = float(stamp), state
        else:
            if run is not None:
                self._closed.append(run)
            self._open = _Run(float(stamp), state, float(stamp), state)
        return self._update(final=False)

    def command(self, stamp: float, pan: float, tilt: float) -> None:
        """A target [deg] (NaN: that axis not commanded) commanded at ``stamp`` [s]."""
        if self._previous is None or stamp > self._previous.stamp:
            bisect.insort(self._commands, (float(stamp), float(pan), float(tilt)))

    def pair(self, stamp: float, payload: P) -> list[ObservedSaccade[P]]:
        """A stereo pair stamped ``stamp`` [s] with the caller's ``payload`` (decoded only if it becomes a view)."""
        self.n_pairs += 1
        if not stamp > self._last_pair:
            return []
        self._last_pair = float(stamp)
        self._pending.append(_Candidate(float(stamp), payload))
        return self._update(final=False)

    def finish(self) -> list[ObservedSaccade[P]]:
        """End of the stream: the last run ends ``end_margin_s`` after its last joint state; every view is final."""
        out = self._update(final=True)
        self._pending.clear()
        return out

    def _update(self, final: bool) -> list[ObservedSaccade[P]]:
        settle, run = self.criteria.settle_s, self._open
        end = -math.inf if run is None else run.end + (self.criteria.end_margin_s if final else 0.0)
        while self._pending:  # place the pairs the joint states seen so far can place, in stream order
            pair = self._pending[0]
            if run is not None and pair.stamp > end + 1e-9 and not final:
                break  # after the open run's last joint state: the next one tells
            self._pending.popleft()
            for r in (*self._closed, run):
                if r is not None and r.view is None and r.start + settle <= pair.stamp <= (end if r is run else r.end) + 1e-9:
                    r.view = pair
        out: list[ObservedSaccade[P]] = []
        # an ended run is final once a pair stamped after it came (pairs come in stamp order); a
        # stream without images (or long without) keeps no more than _MAX_ENDED of them waiting
        while self._closed and (final or self._last_pair > self._closed[0].end or len(self._closed) > _MAX_ENDED):
            out += self._finalise(self._closed.popleft(), None)
        if final and run is not None:
            out += self._finalise(run, end)
            self._open = None
        return out

    def _finalise(self, run: _Run[P], end: float | None) -> list[ObservedSaccade[P]]:
        if (run.end if end is None else end) - run.start < self.criteria.settle_s:
            return []  # the samples of a move: no state the head rested at
        index, self._n_runs = self._n_runs, self._n_runs + 1
        if run.view is None:
            return []
        view = SettledView(run.view.stamp, run.state, run.view.payload, index)
        self.n_views += 1
        previous, self._previous = self._previous, view
        upto = bisect.bisect_right(self._commands, (view.stamp, math.inf, math.inf))
        between, self._commands = self._commands[:upto], self._commands[upto:]
        if previous is None:
            return []
        pan, tilt = view.state.pan, view.state.tilt
        if between:
            _, p, t = between[-1]
            pan, tilt = (p if math.isfinite(p) else pan), (t if math.isfinite(t) else tilt)
        return [ObservedSaccade(previous, view, (pan, tilt), index - previous.run - 1)]
