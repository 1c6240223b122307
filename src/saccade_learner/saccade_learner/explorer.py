"""The exploration procedure (paper sec. 3-4), written once against the :class:`~saccade_learner.head.Head` seam.

One exploratory saccade: take the stereo pair at ``s(t)`` (its SIFT features are reused from the
previous saccade), let the :class:`~saccade_learner.exploration.ExplorationPlanner` choose
``s(t+1)``, move there and wait until settled, take the pair at ``s(t+1)``, match SIFT features across
the move (:func:`~saccade_learner.matching.match_saccade`) and append the motion vectors durably to a
sample set. The offline experiments drive it with the direct simulated head; the learner node drives
it with the live ROS head. There is no second copy of this loop.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.head import Head, HeadState, StereoPair
from saccade_learner.matching import FeatureExtractor, MatchOptions, MotionVectors, StereoFeatures, match_saccade
from saccade_learner.samples import KIND_EXPLORE, SaccadeRecord, SampleSetWriter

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


@dataclass(frozen=True, eq=False)
class ExplorationResult:
    """Outcome of :func:`explore`."""

    n_saccades: int  # saccades completed in this call
    n_samples: int  # motion vectors collected in this call
    states: npt.NDArray[np.float64]  # (n_saccades + 1, 2) measured states visited in this call [deg]
    success: bool  # all requested saccades done
    message: str
    seconds: float  # wall-clock duration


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
) -> ExplorationResult:
    """Make ``n_saccades`` exploratory saccades with ``head``.

    Parameters
    ----------
    head:
        Any :class:`~saccade_learner.head.Head` (simulated or live).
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
    """
    if int(n_saccades) != n_saccades or n_saccades < 0:
        raise ValueError(f"n_saccades must be a non-negative integer, got {n_saccades!r}")
    extractor = extractor if extractor is not None else FeatureExtractor()
    history = [] if visited is None else [tuple(map(float, s)) for s in np.asarray(visited, dtype=np.float64).reshape(-1, 2)]
    start_time = time.monotonic()
    before = extractor.stereo(head.capture())
    history.append((before.state.pan, before.state.tilt))
    states = [history[-1]]
    n_samples = 0
    message = f"completed {n_saccades} saccades"
    done = 0
    for _ in range(int(n_saccades)):
        if should_stop is not None and should_stop():
            message = f"stopped on request after {done} of {n_saccades} saccades"
            break
        t0 = time.monotonic()
        current = np.array(history[-1])
        pan, tilt = planner.next_state(current, np.array(history))
        head.move_to(pan, tilt)
        pair = head.capture()
        after = extractor.stereo(pair)
        motion = match_saccade(before, after, options=match_options)
        record = motion.to_record(target=(pan, tilt), stamp=after.stamp, kind=KIND_EXPLORE)
        index = writer.append(record) if writer is not None else done
        history.append((after.state.pan, after.state.tilt))
        states.append(history[-1])
        n_samples += len(motion)
        done += 1
        if on_saccade is not None:
            on_saccade(
                ExplorationStep(
                    index=index, target=HeadState(pan, tilt), motion=motion, record=record,
                    before=before, after=after, after_pair=pair, seconds=time.monotonic() - t0,
                )
            )  # fmt: skip
        before = after
    return ExplorationResult(
        n_saccades=done,
        n_samples=n_samples,
        states=np.array(states, dtype=np.float64),
        success=done == n_saccades,
        message=message,
        seconds=time.monotonic() - start_time,
    )
