"""The exploration procedure (paper sec. 3-4), written once against the :class:`~saccade_core.head.Head` seam.

One exploratory saccade: take the stereo pair at ``s(t)`` (its SIFT features are reused from the
previous saccade), let the :class:`~saccade_learner.exploration.ExplorationPlanner` choose
``s(t+1)``, move there and wait until settled, take the pair at ``s(t+1)``, match SIFT features across
the move (:func:`~saccade_model.matching.match_saccade`) and append the motion vectors durably to a
sample set. The planner needs only the measured states, so the features of a saccade are extracted
and matched on a worker thread while the head already makes the next move (``pipeline=True``): the ordered, pipelined matching is :class:`~saccade_learner.collector.SaccadeCollector`'s,
the same that learns from bags and observed streams. The offline experiments drive it with the direct
simulated head; the learner node drives it with the live ROS head. There is no second copy of this loop.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_core.head import Head, HeadState, StereoPair
from saccade_core.saccade_record import KIND_EXPLORE, SaccadeRecord
from saccade_learner.collector import Matched, SaccadeCollector, ViewFeatures
from saccade_learner.exploration import ExplorationPlanner
from saccade_model.matching import FeatureExtractor, MatchOptions, MotionVectors, StereoFeatures
from saccade_model.samples import SampleSetWriter

__all__ = ["ExplorationResult", "ExplorationStep", "explore"]

@dataclass(frozen=True, eq=False)
class ExplorationStep:
    """What one exploratory saccade produced (given to the ``on_saccade`` callback)."""

    index: int  # saccade index in the sample set
    target: HeadState  # commanded state s(t+1) [deg]
    motion: MotionVectors  # matched motion vectors (start/end states are the measured ones)
    record: SaccadeRecord  # what was appended to the sample set
    before: StereoFeatures
    after: StereoFeatures
    after_pair: StereoPair  # the images after the saccade (for debug pictures)
    seconds: float  # wall-clock time of this saccade (move + capture + SIFT + matching + write)
    command_stamp: float = float("nan")  # when the move was commanded, in the head's clock (NaN: the head does not say)


@dataclass(frozen=True, eq=False)
class ExplorationResult:
    """Outcome of :func:`explore`."""

    n_saccades: int  # saccades completed in this call
    n_samples: int  # motion vectors collected in this call
    states: npt.NDArray[np.float64]  # (n_saccades + 1, 2) measured states visited in this call [deg]
    success: bool  # all requested saccades done
    message: str
    seconds: float  # wall-clock duration
    move_seconds: float = 0.0  # of it: planning and head.move_to (the move and its settling)
    plan_seconds: float = 0.0  # of move_seconds: choosing the next states
    capture_seconds: float = 0.0  # in head.capture (waiting for a fresh stereo pair)
    wait_seconds: float = 0.0  # waiting for SIFT and matching not hidden behind a move (all of it without pipeline)


def explore(
    head: Head,
    n_saccades: int,
    planner: ExplorationPlanner,
    *,
    writer: SampleSetWriter | None = None,
    extractor: FeatureExtractor | None = None,
    match_options: MatchOptions | None = None,
    visited: npt.ArrayLike | None = None,
    on_saccade: Callable[[ExplorationStep], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    pipeline: bool = True,
    depth: int = 1,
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
    if int(n_saccades) != n_saccades or n_saccades < 0:
        raise ValueError(f"n_saccades must be a non-negative integer, got {n_saccades!r}")
    if isinstance(depth, bool) or int(depth) != depth or depth < 1:
        raise ValueError(f"depth must be a positive integer, got {depth!r}")
    extractor = extractor if extractor is not None else FeatureExtractor()
    history: list[tuple[float, float]] = [] if visited is None else [(float(s[0]), float(s[1])) for s in np.asarray(visited, dtype=np.float64).reshape(-1, 2)]
    start_time = time.monotonic()
    # The collector's one worker thread runs every SIFT extraction and match in submission order (OpenCV and
    # numpy release the GIL): with ``pipeline`` the features of the pair at s(t+1) are computed and matched
    # while the head already moves on to s(t+2); without, each saccade is appended before the next move.
    # Same calls, same order, same records either way.
    collector = SaccadeCollector(extractor, match_options, writer=writer, workers=1, keep_records=False)
    keep = int(depth) if pipeline else 0
    spent = {"move": 0.0, "plan": 0.0, "capture": 0.0}  # seconds, see ExplorationResult
    counts = {"samples": 0}
    # The planner learns the field of view from the motion vectors; it sees those of saccade k when planning
    # saccade k + depth + 1, the latest that is always matched by then, pipelined or not: the same trajectory either way.
    matched: deque[MotionVectors] = deque()  # matched, not yet shown to the planner (then dropped: memory stays flat)
    fed = [0]  # saccades shown to the planner

    def feed_planner(upto: int) -> None:
        while fed[0] < upto and matched:
            motion = matched.popleft()
            if len(motion):
                planner.observe(motion.inputs, motion.outputs, motion.image_size)
            fed[0] += 1

    def appended(target: HeadState, pair: StereoPair, before: ViewFeatures, after: ViewFeatures, started: float,
                 command_stamp: float) -> Matched:  # fmt: skip
        def then(index: int, record: SaccadeRecord, motion: MotionVectors) -> None:
            matched.append(motion)
            counts["samples"] += len(motion)
            if on_saccade is not None:
                on_saccade(ExplorationStep(index=index, target=target, motion=motion, record=record, before=before.result(),
                                           after=after.result(), after_pair=pair, seconds=time.monotonic() - started,
                                           command_stamp=command_stamp))  # fmt: skip

        return then

    states: list[tuple[float, float]] = []
    message = f"completed {n_saccades} saccades"
    try:
        first = head.capture()
        before = collector.view(first)
        history.append((first.state.pan, first.state.tilt))
        states.append(history[-1])
        for started in range(int(n_saccades)):
            if should_stop is not None and should_stop():
                message = f"stopped on request after {started} of {n_saccades} saccades"
                break
            t0 = time.monotonic()
            feed_planner(started - int(depth))
            pan, tilt = planner.next_state(np.array(history[-1]), np.array(history))
            spent["plan"] += time.monotonic() - t0
            head.move_to(pan, tilt)
            t1 = time.monotonic()
            pair = head.capture()
            spent["move"], spent["capture"] = spent["move"] + t1 - t0, spent["capture"] + time.monotonic() - t1
            after = collector.view(pair)
            stamp = float(getattr(head, "last_command_stamp", float("nan")))
            then = appended(HeadState(pan, tilt), pair, before, after, t0, stamp)
            collector.saccade(before, after, (pan, tilt), pair.stamp, KIND_EXPLORE, then=then, keep=keep)
            history.append((pair.state.pan, pair.state.tilt))
            states.append(history[-1])
            before = after
    finally:
        try:
            collector.finish()  # saccades already matched (or being matched) are kept, also when a move failed
        finally:
            collector.close()
    done = collector.n_records
    if done:
        message += (f" in {time.monotonic() - start_time:.1f} s; per saccade: plan, move and settle {spent['move'] / done:.3f} s "
                    f"(plan {spent['plan'] / done:.4f} s), "
                    f"capture {spent['capture'] / done:.3f} s, waiting for matching {collector.wait_seconds / done:.3f} s")  # fmt: skip
    return ExplorationResult(
        n_saccades=done,
        n_samples=counts["samples"],
        states=np.array(states, dtype=np.float64),
        success=done == n_saccades,
        message=message,
        seconds=time.monotonic() - start_time,
        move_seconds=spent["move"],
        plan_seconds=spent["plan"],
        capture_seconds=spent["capture"],
        wait_seconds=collector.wait_seconds,
    )
