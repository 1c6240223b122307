"""Incremental saccade segmentation: the same saccades as the batch rules, with pairs arriving late."""

from __future__ import annotations

import bisect
import math

import numpy as np
import pytest

from saccade_core.pairing import StampPairer
from saccade_learner.segmentation import SaccadeSegmenter, SettleCriteria, stationary_runs

CRITERIA = SettleCriteria(tolerance_deg=1e-3, settle_s=0.1, end_margin_s=0.5)


def _trajectory(rng: np.random.Generator, n_rests: int, joint_hz: float = 20.0, camera_hz: float = 15.0):  # type: ignore[no-untyped-def]
    """Rests and trapezoid-free linear moves in whole 0.0129 deg steps; joint states, pairs, commands with arrival times."""
    step = 0.0129
    t, state = 1000.0, np.zeros(2)
    pieces = []  # (t0, t1, q0, q1)
    commands = []  # (stamp, pan, tilt)
    for k in range(n_rests):
        rest = rng.uniform(0.05, 0.6) if k % 4 == 3 else rng.uniform(0.3, 0.6)  # every 4th rest too short for a view, sometimes
        pieces.append((t, t + rest, state.copy(), state.copy()))
        t += rest
        target = np.round(rng.uniform(-30, 30, 2) / step) * step
        commands.append((t, float(target[0]), float(target[1])))
        move = rng.uniform(0.2, 0.4)
        pieces.append((t, t + move, state.copy(), target.copy()))
        t, state = t + move, target
    pieces.append((t, t + 0.8, state.copy(), state.copy()))
    end = t + 0.8

    def at(time: float) -> np.ndarray:
        for t0, t1, q0, q1 in pieces:
            if t0 <= time < t1 or time == end:
                f = 0.0 if t1 == t0 else (time - t0) / (t1 - t0)
                return np.round((q0 + f * (q1 - q0)) / step) * step
        return pieces[-1][3]

    joints = [(s, at(s)) for s in np.arange(pieces[0][0], end, 1 / joint_hz)]
    pairs = list(np.arange(pieces[0][0] + 0.013, end, 1 / camera_hz))
    events = [(s + 0.004, "joint", s, q) for s, q in joints]
    events += [(s + rng.uniform(0.02, 0.09), "pair", s, None) for s in pairs]
    events += [(s + 0.001, "command", s, (p, q)) for s, p, q in commands]
    events.sort(key=lambda e: e[0])
    return joints, pairs, commands, events


def _batch(joints, pairs, commands):  # type: ignore[no-untyped-def]
    """The rules as a whole-stream computation (what the module documentation says, written plainly)."""
    stamps = np.array([s for s, _ in joints])
    runs = stationary_runs(stamps, np.array([q for _, q in joints]), CRITERIA.tolerance_deg)
    runs = [r for k, r in enumerate(runs) if r.end - r.start + (CRITERIA.end_margin_s if k == len(runs) - 1 else 0) >= CRITERIA.settle_s]
    views = []
    for k, r in enumerate(runs):
        end = r.end + (CRITERIA.end_margin_s if k == len(runs) - 1 else 0.0)
        inside = [p for p in pairs if r.start + CRITERIA.settle_s <= p <= end + 1e-9]
        if inside:
            views.append((inside[0], r.state, k))
    keys = [c[0] for c in commands]
    out = []
    for (s0, _, k0), (s1, q1, k1) in zip(views, views[1:]):
        lo, hi = bisect.bisect_right(keys, s0), bisect.bisect_right(keys, s1)
        target = (commands[hi - 1][1], commands[hi - 1][2]) if hi > lo else (q1.pan, q1.tilt)
        out.append((s0, s1, (q1.pan, q1.tilt), target, k1 - k0 - 1))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_streamed_segmentation_equals_the_batch_rules(seed: int) -> None:
    joints, pairs, commands, events = _trajectory(np.random.default_rng(seed), 12)
    segmenter: SaccadeSegmenter[float] = SaccadeSegmenter(CRITERIA)
    found = []
    for _, kind, stamp, value in events:
        if kind == "joint":
            found += segmenter.joint_state(stamp, *value)
        elif kind == "pair":
            found += segmenter.pair(stamp, stamp)
        else:
            segmenter.command(stamp, *value)
    found += segmenter.finish()
    streamed = [(s.before.stamp, s.after.stamp, (s.after.state.pan, s.after.state.tilt), s.target, s.skipped_runs) for s in found]
    expected = _batch(joints, pairs, commands)
    assert len(expected) >= 6
    assert streamed == expected
    assert all(s.after.payload == s.after.stamp for s in found)  # the payload travels with its pair


def test_views_wait_for_the_end_of_their_run_and_the_last_one_for_finish() -> None:
    seg: SaccadeSegmenter[str] = SaccadeSegmenter(CRITERIA)
    assert seg.pair(0.5, "before any joint state") == []
    for t in np.arange(1.0, 1.5, 0.05):
        seg.joint_state(t, 0.0, 0.0)
    assert seg.pair(1.2, "A") == [] and seg.pair(1.3, "A2") == []
    seg.command(1.45, 10.0, math.nan)  # pan only
    for t in np.arange(1.5, 1.8, 0.05):
        assert seg.joint_state(t, 10.0 * (t - 1.45) / 0.3, 0.0) == []  # moving
    for t in np.arange(1.8, 2.2, 0.05):
        seg.joint_state(t, 10.0, 0.0)
    assert seg.pair(2.0, "B") == []  # B's run is still open
    assert seg.n_views == 1  # A: its run ended and a later pair came
    out = seg.finish()
    assert len(out) == 1 and out[0].before.payload == "A" and out[0].after.payload == "B"
    assert out[0].target == (10.0, 0.0)  # the tilt the command left out is the reached one
    assert out[0].skipped_runs == 0
    with pytest.raises(ValueError, match="settle_s must be finite, got nan"):
        SettleCriteria(settle_s=math.nan)


def test_stamp_pairer_pairs_equal_stamps_and_drops_orphans() -> None:
    pairer: StampPairer[str] = StampPairer(tolerance=1e-3, keep=2)
    assert pairer.add(0, 1.0, "L1") is None
    assert pairer.add(0, 2.0, "L2") is None
    assert pairer.add(1, 2.0005, "R2") == (2.0005, "L2", "R2")  # the later of the two stamps
    assert pairer.add(1, 1.0, "R1") is None  # L1 was older than the completed pair: dropped
    assert pairer.add(0, 3.0, "L3") is None and pairer.add(0, 4.0, "L4") is None and pairer.add(0, 5.0, "L5") is None
    assert pairer.add(1, 3.0, "R3") is None  # only the latest 2 unpaired per side are kept
    assert pairer.add(1, 5.0, "R5") == (5.0, "L5", "R5")


def test_stamp_pairer_takes_the_nearest_stamp_when_two_exposures_lie_within_the_tolerance() -> None:
    """A stream frame and a pair exposed on request 10 ms apart, their halves interleaved on the way: each right
    image pairs with its own left, never with the other exposure's (the tolerance allows 30 ms)."""
    pairer: StampPairer[str] = StampPairer(tolerance=0.03)
    assert pairer.add(0, 1.000, "L stream") is None
    assert pairer.add(0, 1.010, "L asked") is None
    assert pairer.add(1, 1.010, "R asked") == (1.010, "L asked", "R asked")
    assert pairer.add(1, 1.000, "R stream") is None  # its left went with the older images: no mixed pair
    assert pairer.add(1, 2.000, "R next") is None
    assert pairer.add(0, 2.012, "L other") == (2.012, "L other", "R next")  # separately stamped cameras still pair
    assert pairer.add(1, 3.02, "R late") is None
    assert pairer.add(0, 3.0, "L early") == (3.02, "L early", "R late")  # the pair's stamp: the later one, whoever completes
