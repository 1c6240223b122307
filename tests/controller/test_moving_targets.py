"""A random target is one that keeps still: two looks from the same state tell what moves on its own (real renders, SIFT)."""

from __future__ import annotations

import numpy as np
import pytest

from saccade_controller.targets import random_target
from saccade_controller.windows import kept_still
from saccade_model.matching import FeatureExtractor, MatchOptions
from saccade_sim.ground_truth import Seen
from saccade_sim.head import SimulatedHead

MATCH = MatchOptions(ratio=0.6)


def _scene_with_walker(tmp_path) -> str:  # type: ignore[no-untyped-def]
    """A wall with a textured person walking across it at 1.2 m/s, 2.5 m from the head."""
    path = tmp_path / "walker.yaml"
    path.write_text(
        "name: walker\nseed: 3\ntexels_per_m: 300\n"
        "surfaces:\n"
        "  - {name: wall, type: rectangle, position_m: [4.0, 0.0, 0.3], size_m: [8.0, 3.0], texture: {type: collage, patches_per_m2: 20}}\n"
        "  - {name: floor, type: rectangle, position_m: [2.0, 0.0, -1.1], rotation_deg: {pitch: 90}, size_m: [6.0, 8.0],\n"
        "     texture: {type: clutter, shapes_per_m2: 60}}\n"
        "movers:\n"
        "  - {name: person, kind: person, type: box, size_m: [0.3, 0.5, 1.7], texture: {type: collage, patches_per_m2: 200},\n"
        "     path: {waypoints_m: [[2.5, 1.2, -0.25], [2.5, -1.2, -0.25]], speed_m_s: 1.2, pause_s: 0.0}}\n"
    )
    return str(path)


def test_what_moved_between_two_looks_is_left_out_and_most_of_what_kept_still_is_kept(tmp_path) -> None:  # type: ignore[no-untyped-def]
    head = SimulatedHead("bumblebee_ptu_d46", _scene_with_walker(tmp_path), seed=1, world="movers")
    extractor = FeatureExtractor()
    first = head.capture()
    time = head.last_exposure.start_s
    again = head.capture()  # a frame later, same state
    view = extractor.stereo(first)
    matches = view.stereo_matches(MATCH)
    kind = head.ground_truth.classify(0, matches.left, first.state, time=time, centred=True, margin_px=2.0)
    on_person = np.flatnonzero(kind == Seen.MOVER)
    static = np.flatnonzero(kind == Seen.STATIC)
    assert on_person.size >= 10 and static.size >= 100  # the walker is in view and textured
    every = set(range(len(matches)))

    def still(row: int) -> bool:
        return kept_still(extractor, random_target(view, 0, match_options=MATCH, exclude=every - {int(row)}), again)

    caught = np.mean([not still(r) for r in on_person])
    sample = np.random.default_rng(0).choice(static, size=min(static.size, 100), replace=False)  # 100 of the static ones
    false_alarms = np.mean([not still(r) for r in sample])
    # every feature of the walker is left out; of the static ones, those whose keypoint sensor noise alone makes come and
    # go (they would be hard to find again after a saccade too), most are kept
    assert caught >= 0.9 and false_alarms <= 0.3, (caught, false_alarms)
    with pytest.raises(ValueError, match="same state|from the target's state"):
        head.move_to(5.0, 0.0)
        kept_still(extractor, random_target(view, 0, match_options=MATCH), head.capture())
