"""The rendered images give SIFT real work: many features, and many mutual matches across a saccade
that agree with the ground truth (so renderer and ground truth are consistent on real content).

Features and matches are the learner's own (:mod:`saccade_model.matching`); the ground truth
also measures the outlier rate of the motion vectors, with the paper's mutual checks alone and
with Lowe's ratio test in addition.
"""

from __future__ import annotations

import numpy as np
import pytest

from saccade_bringup.offline_demo import outlier_rate
from saccade_core.head import HeadState, StereoPair
from saccade_model.matching import FeatureExtractor, MatchOptions, match_saccade
from saccade_sim.ground_truth import GroundTruth
from saccade_sim.render import Renderer


def _renderer(request: pytest.FixtureRequest, scene_name: str) -> Renderer:
    renderer: Renderer = request.getfixturevalue("lab_renderer" if scene_name == "lab" else "near_renderer")
    return renderer


@pytest.mark.parametrize("scene_name", ["lab", "lab_near"])
def test_sift_finds_at_least_300_features_per_image(request: pytest.FixtureRequest, scene_name: str) -> None:
    renderer = _renderer(request, scene_name)
    rng = np.random.default_rng(11)
    extractor = FeatureExtractor()
    states = [(0.0, 0.0), (90.0, -47.0), (-90.0, 31.0)] + [tuple(rng.uniform([-90.0, -47.0], [90.0, 31.0])) for _ in range(3)]
    for frame, (pan, tilt) in enumerate(states):
        for image in renderer.render_pair(pan, tilt, frame=frame):
            count = len(extractor(image))
            assert count >= 300, (scene_name, pan, tilt, count)


@pytest.mark.parametrize("scene_name", ["lab", "lab_near"])
def test_a_20_degree_saccade_gives_at_least_50_consistent_mutual_matches(request: pytest.FixtureRequest, scene_name: str) -> None:
    renderer = _renderer(request, scene_name)
    truth = GroundTruth(renderer.rig, renderer.scene)
    extractor = FeatureExtractor()
    rng = np.random.default_rng(5)
    for start, step in (((-10.0, 0.0), (20.0, 0.0)), (tuple(rng.uniform([-60.0, -30.0], [40.0, 10.0])), (14.1, 14.1))):
        end = (start[0] + step[0], start[1] + step[1])
        before = extractor.stereo(StereoPair(*renderer.render_pair(*start, frame=0), stamp=0.0, state=HeadState(*start)))
        after = extractor.stereo(StereoPair(*renderer.render_pair(*end, frame=1), stamp=1.0, state=HeadState(*end)))
        vectors = match_saccade(before, after, options=MatchOptions())
        assert len(vectors) >= 50, (scene_name, start, end, len(vectors))
        # the motion vectors are real: where the ground truth says the matched points went
        points = truth.backproject(0, vectors.left_before, start, centred=True)
        left_after, right_after = truth.project(points, end, centred=True)
        right_before = truth.project_camera(1, points, start, centred=True)
        errors = np.stack(
            [
                np.linalg.norm(left_after - vectors.left_after, axis=1),
                np.linalg.norm(right_after - vectors.right_after, axis=1),
                np.linalg.norm(right_before - vectors.right_before, axis=1),
            ]
        )
        good = np.all(errors < 2.0, axis=0)
        assert good.mean() > 0.85, (scene_name, start, good.mean())
        assert np.median(errors[:, good]) < 0.5
        # Lowe's ratio test on top of the mutual checks removes most of the remaining outliers
        ratio_vectors = match_saccade(before, after, options=MatchOptions(ratio=0.8))
        assert len(ratio_vectors) >= 50, (scene_name, start, end, len(ratio_vectors))
        mutual_rate, ratio_rate = outlier_rate(truth, vectors), outlier_rate(truth, ratio_vectors)
        assert ratio_rate < mutual_rate, (scene_name, start, ratio_rate, mutual_rate)
        assert ratio_rate < 0.02, (scene_name, start, ratio_rate)
