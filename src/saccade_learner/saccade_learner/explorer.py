"""The exploration procedure (paper sec. 3-4), written once against the :class:`~saccade_core.head.Head` seam.

One exploratory saccade: take the stereo pair at ``s(t)`` (its SIFT features are reused from the
previous saccade), let the :class:`~saccade_learner.exploration.ExplorationPlanner` choose
``s(t+1)``, move there and wait until settled, take the pair at ``s(t+1)``, match SIFT features across
the move (:func:`~saccade_model.matching.match_saccade`) and append the motion vectors durably to a
sample set. The planner needs only the measured states, so the features of a saccade are extracted
and matched on a worker thread while the head already makes the next move (``pipeline=True``): the ordered, pipelined
matching is :class:`~saccade_learner.collector.SaccadeCollector`'s,
the same that learns from bags and observed streams. The offline experiments drive it with the direct
simulated head; the learner node drives it with the live ROS head. There is no second copy of this loop.

A saccade whose views share no feature (a covered or blind camera, frames of a surface without
texture) yields no motion vector: it is not recorded, it is reported (:attr:`ExplorationStep.recorded`
false, with the reason) and counted (:attr:`ExplorationResult.n_empty`), and ``max_empty`` of them in a
row stop the exploration, saying why.
"""

from __future__ import annotations

import functools
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_core.head import Head, HeadState, StereoPair
from saccade_core.saccade_record import KIND_EXPLORE, SaccadeRecord
from saccade_core.validation import integer
from saccade_learner.collector import SaccadeCollector, ViewFeatures
from saccade_learner.exploration import ExplorationPlanner
from saccade_model.guided import DEFAULT_GUIDED, GuidedOptions
from saccade_model.matching import FeatureExtractor, MatchOptions, MotionVectors, StereoFeatures, why_no_motion
from saccade_model.samples import SampleSetWriter

__all__ = ["ExplorationResult", "ExplorationStep", "explore"]


@dataclass(frozen=True, eq=False)
class ExplorationStep:
    """What one exploratory saccade produced (given to the ``on_saccade`` callback)."""

    index: int  # saccade index in the sample set; -1: it yielded no motion vector and was not recorded
    target: HeadState  # commanded state s(t+1) [deg]
    motion: MotionVectors  # matched motion vectors (start/end states are the measured ones)
    record: SaccadeRecord  # what was appended to the sample set
    before: StereoFeatures
    after: StereoFeatures
    after_pair: StereoPair  # the images after the saccade (for debug pictures)
    seconds: float  # wall-clock time of this saccade (move + capture + SIFT + matching + write)
    command_stamp: float = float("nan")  # when the move was commanded, in the head's clock (NaN: the head does not say)
    empty_reason: str = ""  # why it yielded no motion vector (not recorded)

    @property
    def recorded(self) -> bool:
        """Whether the saccade was recorded (it yielded motion vectors)."""
        return self.index >= 0


@dataclass(frozen=True, eq=False)
class ExplorationResult:
    """Outcome of :func:`explore`."""

    n_saccades: int  # saccades recorded in this call
    n_samples: int  # motion vectors collected in this call
    states: npt.NDArray[np.float64]  # (n_saccades + 1, 2) measured states visited in this call [deg]
    success: bool  # all requested saccades made (those without motion vectors counted in n_empty), not stopped
    message: str
    seconds: float  # wall-clock duration
    move_seconds: float = 0.0  # of it: planning and head.move_to (the move and its settling)
    plan_seconds: float = 0.0  # of move_seconds: choosing the next states
    capture_seconds: float = 0.0  # in head.capture (waiting for a fresh stereo pair)
    wait_seconds: float = 0.0  # waiting for SIFT and matching not hidden behind a move (all of it without pipeline)
    n_empty: int = 0  # saccades made that yielded no motion vector (not recorded)


def explore(
    head: Head,
    n_saccades: int,
    planner: ExplorationPlanner,
    *,
    writer: SampleSetWriter | None = None,
    extractor: FeatureExtractor | None = None,
    match_options: MatchOptions | None = None,
    guided: GuidedOptions | None = DEFAULT_GUIDED,
    visited: npt.ArrayLike | None = None,
    on_saccade: Callable[[ExplorationStep], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    pipeline: bool = True,
    depth: int = 1,
    max_empty: int = 5,
) -> ExplorationResult:
    """Make ``n_saccades`` exploratory saccades with ``head``.

    Parameters
    ----------
    head:
        Any :class:`~saccade_core.head.Head` (simulated or live).
    n_saccades:
        Number of saccades to make (>= 0).
    planner:
        Chooses each next state from the states visited so far (eqs. 4-5).
    writer:
        When given, every saccade is appended (and fsynced) as soon as it is matched, so a run killed
        mid-way keeps every completed saccade.
    extractor, match_options:
        SIFT parameters and matching options (defaults: OpenCV SIFT defaults, no thresholds).
    guided:
        The guided second look of each saccade's matching (:class:`~saccade_learner.collector.SaccadeCollector`);
        ``None``: the unique matches alone.
    visited:
        ``(K, 2)`` states visited before this call [deg] (e.g. from a resumed sample set), so the
        planner keeps covering the state space where an earlier run stopped.
    on_saccade:
        Called after each saccade with an :class:`ExplorationStep` (progress bars, ROS feedback).
    should_stop:
        Polled before each saccade; returning true ends the run early (``success=False``).
    pipeline:
        Extract and match the features of a saccade on a worker thread while the head makes the next
        move (default). The records are the same as without; each is appended once its match is done,
        at the latest after the next capture, and every matched saccade is appended before an error
        of the head (e.g. a move timeout) propagates.
    depth:
        How many saccades may still be matched while the head makes the next move (>= 1). The
        planner sees the motion vectors of saccade ``k`` when it plans saccade ``k + depth + 1``, with
        or without ``pipeline``: the trajectory depends on ``depth``, not on ``pipeline``. A deeper
        pipeline hides SIFT behind more moves where one move is shorter than SIFT of a pair.
    """
    n_saccades = integer("n_saccades", n_saccades, minimum=0)
    run = _ExplorationRun(
        head,
        planner,
        SaccadeCollector(
            extractor if extractor is not None else FeatureExtractor(), match_options, writer=writer, workers=1, keep_records=False, guided=guided
        ),
        match_options,
        on_saccade,
        integer("depth", depth, minimum=1),
        integer("max_empty", max_empty, minimum=1),
        visited,
    )
    message = f"completed {n_saccades} saccades"
    try:
        before = run.first_view()
        for started in range(n_saccades):
            if should_stop is not None and should_stop():
                message = f"stopped on request after {started} of {n_saccades} saccades"
                break
            if run.stop_reason:
                message = f"stopped after {started} of {n_saccades} saccades: {run.stop_reason}"
                break
            before = run.saccade(started, before, keep=run.depth if pipeline else 0)
    finally:
        try:
            run.collector.finish()  # saccades already matched (or being matched) are kept, also when a move failed
        finally:
            run.collector.close()
    return run.result(n_saccades, message)


class _ExplorationRun:
    """The state of one :func:`explore` call: the states visited, the motion vectors not yet shown to the planner,
    the count of empty saccades in a row and the time spent in each part.

    The collector's one worker thread runs every SIFT extraction and match in submission order (OpenCV and
    numpy release the GIL): with ``pipeline`` the features of the pair at s(t+1) are computed and matched
    while the head already moves on to s(t+2); without, each saccade is appended before the next move.
    Same calls, same order, same records either way. The planner learns the field of view from the motion
    vectors; it sees those of saccade k when planning saccade k + depth + 1, the latest that is always matched
    by then, pipelined or not: the same trajectory either way.
    """

    def __init__(
        self,
        head: Head,
        planner: ExplorationPlanner,
        collector: SaccadeCollector,
        match_options: MatchOptions | None,
        on_saccade: Callable[[ExplorationStep], None] | None,
        depth: int,
        max_empty: int,
        visited: npt.ArrayLike | None,
    ) -> None:
        self.head, self.planner, self.collector, self.match_options = head, planner, collector, match_options
        self.on_saccade, self.depth, self.max_empty = on_saccade, depth, max_empty
        self.history: list[tuple[float, float]] = (
            [] if visited is None else [(float(s[0]), float(s[1])) for s in np.asarray(visited, dtype=np.float64).reshape(-1, 2)]
        )
        self.states: list[tuple[float, float]] = []  # visited in this call
        self.matched: deque[MotionVectors] = deque()  # matched, not yet shown to the planner (then dropped: memory stays flat)
        self.fed = 0  # saccades shown to the planner
        self.n_samples = 0
        self.empty_in_a_row = 0
        self.stop_reason = ""  # set when max_empty saccades in a row yielded nothing
        self.start_time = time.monotonic()
        self.move_seconds = self.plan_seconds = self.capture_seconds = 0.0  # see ExplorationResult

    def _visit(self, state: HeadState) -> None:
        self.history.append((state.pan, state.tilt))
        self.states.append(self.history[-1])

    def first_view(self) -> ViewFeatures:
        """The view at the start state."""
        first = self.head.capture()
        self._visit(first.state)
        return self.collector.view(first)

    def _feed_planner(self, upto: int) -> None:
        while self.fed < upto and self.matched:
            motion = self.matched.popleft()
            if len(motion):
                self.planner.observe(motion.inputs, motion.outputs, motion.image_size)
            self.fed += 1

    def saccade(self, started: int, before: ViewFeatures, *, keep: int) -> ViewFeatures:
        """Plan, move, capture and submit saccade ``started`` from the view ``before``; returns the view after it."""
        t0 = time.monotonic()
        self._feed_planner(started - self.depth)
        pan, tilt = self.planner.next_state(np.array(self.history[-1]), np.array(self.history))
        self.plan_seconds += time.monotonic() - t0
        self.head.move_to(pan, tilt)
        t1 = time.monotonic()
        pair = self.head.capture()
        self.move_seconds += t1 - t0
        self.capture_seconds += time.monotonic() - t1
        after = self.collector.view(pair)
        stamp = float(getattr(self.head, "last_command_stamp", float("nan")))
        then = functools.partial(self._matched, HeadState(pan, tilt), pair, before, after, t0, stamp)
        self.collector.saccade(before, after, (pan, tilt), pair.stamp, KIND_EXPLORE, then=then, keep=keep)
        self._visit(pair.state)
        return after

    def _matched(
        self,
        target: HeadState,
        pair: StereoPair,
        before: ViewFeatures,
        after: ViewFeatures,
        started: float,
        command_stamp: float,
        index: int,
        record: SaccadeRecord,
        motion: MotionVectors,
    ) -> None:
        """The collector's callback once a saccade is matched (and appended when it yielded motion vectors)."""
        self.matched.append(motion)
        self.n_samples += len(motion)
        why = (
            ""
            if index >= 0
            else (
                f"{record.n_rejected} matches, none of them moving as the saccade moves the view (a moving scene?)"
                if record.n_rejected
                else why_no_motion(before.result(), after.result(), self.match_options)
            )
        )
        self.empty_in_a_row = 0 if index >= 0 else self.empty_in_a_row + 1
        if self.empty_in_a_row >= self.max_empty and not self.stop_reason:
            self.stop_reason = (
                f"the last {self.empty_in_a_row} saccades yielded no motion vectors ({why}): is the "
                "camera covered or blind, or facing a surface without texture?"
            )
        if self.on_saccade is not None:
            self.on_saccade(
                ExplorationStep(
                    index=index,
                    target=target,
                    motion=motion,
                    record=record,
                    before=before.result(),
                    after=after.result(),
                    after_pair=pair,
                    seconds=time.monotonic() - started,
                    command_stamp=command_stamp,
                    empty_reason=why,
                )
            )

    def result(self, n_saccades: int, message: str) -> ExplorationResult:
        """The outcome, ``message`` completed with the empty saccades, why the run stopped and the time per saccade."""
        done, empty = self.collector.n_records, self.collector.n_empty
        if empty:
            message += f" ({empty} of them yielded no motion vectors and {'were' if empty > 1 else 'was'} not recorded)"
        if self.stop_reason and not message.startswith("stopped"):  # the last saccades of the run were the empty ones
            message += f"; {self.stop_reason}"
        wait = self.collector.wait_seconds
        if done:
            message += (
                f" in {time.monotonic() - self.start_time:.1f} s; per saccade: plan, move and settle {self.move_seconds / done:.3f} s "
                f"(plan {self.plan_seconds / done:.4f} s), "
                f"capture {self.capture_seconds / done:.3f} s, waiting for matching {wait / done:.3f} s"
            )
        return ExplorationResult(
            n_saccades=done,
            n_samples=self.n_samples,
            states=np.array(self.states, dtype=np.float64),
            success=done + empty == n_saccades and not self.stop_reason,
            message=message,
            seconds=time.monotonic() - self.start_time,
            move_seconds=self.move_seconds,
            plan_seconds=self.plan_seconds,
            capture_seconds=self.capture_seconds,
            wait_seconds=wait,
            n_empty=empty,
        )
