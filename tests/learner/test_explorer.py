"""The exploration procedure on the simulated head: real rendering, real SIFT, durable samples."""

from __future__ import annotations

import numpy as np
import pytest

from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import ExplorationStep, explore
from saccade_model.matching import MatchOptions
from saccade_model.samples import SampleSet, SampleSetMetadata, SampleSetWriter
from saccade_sim.head import SimulatedHead


@pytest.fixture(scope="module")
def head() -> SimulatedHead:
    return SimulatedHead("bumblebee_ptu_d46", "lab", seed=3)


def test_explore_writes_every_saccade_and_states_follow_the_planner(head: SimulatedHead, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "run.samples"
    steps: list[ExplorationStep] = []
    planner = ExplorationPlanner(head.limits, random_state=5)
    with SampleSetWriter(path, SampleSetMetadata(rig="bumblebee_ptu_d46", scene="lab", seed=3)) as writer:
        result = explore(head, 4, planner, writer=writer, on_saccade=steps.append, match_options=MatchOptions(ratio=0.8))
    assert result.success and result.n_saccades == 4 and len(steps) == 4
    loaded = SampleSet.load(path)
    assert loaded.n_saccades == 4
    assert loaded.n_samples == result.n_samples == sum(len(s.motion) for s in steps)
    assert all(len(s.motion) >= 50 for s in steps), [len(s.motion) for s in steps]
    # consecutive saccades chain: the end of one is the start of the next; the reached state is the target (quantised)
    np.testing.assert_allclose(loaded.start_states[1:], loaded.end_states[:-1])
    for s in steps:
        assert abs(s.motion.state_after.pan - s.target.pan) <= head.limits.resolution
        assert abs(s.motion.state_after.tilt - s.target.tilt) <= head.limits.resolution
    # the motion vectors agree with the simulator's ground truth (evaluation only)
    rec = loaded.records[0]
    world = head.ground_truth.backproject(0, rec.points[:, 0:2], rec.start, centred=True)
    left_after, _ = head.ground_truth.project(world, rec.end, centred=True)
    error = np.hypot(*(left_after - rec.points[:, 4:6]).T)
    assert np.nanmedian(error) < 1.0
    assert np.mean(error > 10) < 0.05


def test_explore_resumes_with_the_visited_states_and_can_stop(head: SimulatedHead) -> None:
    planner = ExplorationPlanner(head.limits, random_state=1)
    visited = np.array([[0.0, 0.0], [10.0, 5.0]])
    calls = iter([False, True])
    result = explore(head, 5, planner, visited=visited, should_stop=lambda: next(calls))
    assert not result.success and result.n_saccades == 1 and "stopped" in result.message


def test_explore_rejects_a_bad_count(head: SimulatedHead) -> None:
    with pytest.raises(ValueError, match="-1"):
        explore(head, -1, ExplorationPlanner(head.limits))
    with pytest.raises(ValueError, match="depth must be a positive integer, got 0"):
        explore(head, 1, ExplorationPlanner(head.limits), depth=0)


class _FailingHead:
    """The simulated head whose ``fail_at``-th move raises, like a PTU that never settles."""

    def __init__(self, head: SimulatedHead, fail_at: int) -> None:
        self._head, self._fail_at, self.moves = head, fail_at, 0
        self.limits, self.image_size = head.limits, head.image_size

    def state(self):  # type: ignore[no-untyped-def]
        return self._head.state()

    def capture(self):  # type: ignore[no-untyped-def]
        return self._head.capture()

    def move_to(self, pan: float, tilt: float):  # type: ignore[no-untyped-def]
        self.moves += 1
        if self.moves == self._fail_at:
            raise TimeoutError(f"PTU did not settle at ({pan:.2f}, {tilt:.2f})")
        return self._head.move_to(pan, tilt)


@pytest.mark.parametrize("depth", [1, 2])
def test_pipelined_exploration_gives_the_serial_records_and_keeps_them_when_a_move_fails(tmp_path, depth: int) -> None:  # type: ignore[no-untyped-def]
    runs = {}
    for pipeline in (False, True):
        head = SimulatedHead("bumblebee_ptu_d46", "lab", seed=4)
        path = tmp_path / f"pipeline_{pipeline}.samples"
        with SampleSetWriter(path, SampleSetMetadata(seed=4)) as writer:
            result = explore(head, 3, ExplorationPlanner(head.limits, random_state=2), writer=writer, pipeline=pipeline, depth=depth)
        assert result.success and result.states.shape == (4, 2)
        runs[pipeline] = SampleSet.load(path)
    assert runs[True].n_saccades == runs[False].n_saccades == 3
    for a, b in zip(runs[True].records, runs[False].records, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_array_equal(a.start, b.start)
        np.testing.assert_array_equal(a.target, b.target)
    # the third move times out: the two saccades made before it are appended before the error propagates
    failing = _FailingHead(SimulatedHead("bumblebee_ptu_d46", "lab", seed=4), fail_at=3)
    path = tmp_path / "failing.samples"
    with SampleSetWriter(path, SampleSetMetadata(seed=4)) as writer, pytest.raises(TimeoutError, match="did not settle"):
        explore(failing, 5, ExplorationPlanner(failing.limits, random_state=2), writer=writer, depth=depth)
    kept = SampleSet.load(path)
    assert kept.n_saccades == 2
    np.testing.assert_array_equal(kept.records[1].points, runs[True].records[1].points)
