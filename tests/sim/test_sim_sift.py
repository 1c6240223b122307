"""The rendered images give SIFT real work: many features, and many mutual matches across a saccade
that agree with the ground truth (so renderer and ground truth are consistent on real content)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from saccade_sim.ground_truth import GroundTruth
from saccade_sim.render import Renderer
from saccade_sim.sift_check import match_saccade, sift_features


def _renderer(request: pytest.FixtureRequest, scene_name: str) -> Renderer:
    renderer: Renderer = request.getfixturevalue("lab_renderer" if scene_name == "lab" else "near_renderer")
    return renderer


@pytest.mark.parametrize("scene_name", ["lab", "lab_near"])
def test_sift_finds_at_least_300_features_per_image(request: pytest.FixtureRequest, scene_name: str) -> None:
    renderer = _renderer(request, scene_name)
    rng = np.random.default_rng(11)
    detector = cv2.SIFT.create()
    states = [(0.0, 0.0), (90.0, -47.0), (-90.0, 31.0)] + [tuple(rng.uniform([-90.0, -47.0], [90.0, 31.0])) for _ in range(3)]
    for frame, (pan, tilt) in enumerate(states):
        for image in renderer.render_pair(pan, tilt, frame=frame):
            count = len(detector.detect(image, None))
            assert count >= 300, (scene_name, pan, tilt, count)


@pytest.mark.parametrize("scene_name", ["lab", "lab_near"])
def test_a_20_degree_saccade_gives_at_least_50_consistent_mutual_matches(request: pytest.FixtureRequest, scene_name: str) -> None:
    renderer = _renderer(request, scene_name)
    truth = GroundTruth(renderer.rig, renderer.scene)
    detector = cv2.SIFT.create()
    rng = np.random.default_rng(5)
    for start, step in (((-10.0, 0.0), (20.0, 0.0)), (tuple(rng.uniform([-60.0, -30.0], [40.0, 10.0])), (14.1, 14.1))):
        end = (start[0] + step[0], start[1] + step[1])
        before, after = renderer.render_pair(*start, frame=0), renderer.render_pair(*end, frame=1)
        features = [sift_features(image, detector) for image in (*before, *after)]
        matches = match_saccade(*features)
        assert len(matches) >= 50, (scene_name, start, end, len(matches))
        # the motion vectors are real: where the ground truth says the matched points went
        points = truth.backproject(0, matches.left_before, start)
        left_after, right_after = truth.project(points, end)
        right_before = truth.project_camera(1, points, start)
        errors = np.stack([
            np.linalg.norm(left_after - matches.left_after, axis=1),
            np.linalg.norm(right_after - matches.right_after, axis=1),
            np.linalg.norm(right_before - matches.right_before, axis=1),
        ])  # fmt: skip
        good = np.all(errors < 2.0, axis=0)
        assert good.mean() > 0.85, (scene_name, start, good.mean())
        assert np.median(errors[:, good]) < 0.5
