"""SIFT motion vectors on real photographs warped by known homographies (paper sec. 3)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from warped_views import apply_homography, mosaic, view, view_homography

import saccade_model.matching as matching
from saccade_core.head import HeadState, StereoPair
from saccade_core.pixels import to_image
from saccade_model.matching import (
    FeatureExtractor,
    Features,
    MatchOptions,
    SiftParameters,
    StereoFeatures,
    match_saccade,
    match_stereo,
    mutual_matches,
)
from saccade_model.samples import SampleSet, SampleSetWriter

SIZE = (640, 480)
# Left/right views differ by a shift and a small roll (disparity, unaligned cameras); the saccade moves,
# rotates, zooms and slightly foreshortens both views.
HOMOGRAPHIES = {
    "L0": view_homography(300, 350),
    "R0": view_homography(330, 352, angle_deg=1.5),
    "L1": view_homography(420, 430, angle_deg=2.0, scale=0.97, tilt=1e-5),
    "R1": view_homography(450, 433, angle_deg=3.5, scale=0.97, tilt=1e-5),
}


@pytest.fixture(scope="module")
def features() -> dict[str, Features]:
    rng = np.random.default_rng(0)
    scene = mosaic()
    extractor = FeatureExtractor()
    return {name: extractor(view(scene, h, 2.0, rng), name) for name, h in HOMOGRAPHIES.items()}


def _pair(features: dict[str, Features], t: int, state: tuple[float, float]) -> StereoFeatures:
    return StereoFeatures(features[f"L{t}"], features[f"R{t}"], HeadState(*state), stamp=float(t))


def _transfer_error(src: str, dst: str, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distance [px] of ``q`` from where the known warp takes ``p`` (both centred)."""
    predicted = apply_homography(HOMOGRAPHIES[dst] @ np.linalg.inv(HOMOGRAPHIES[src]), to_image(p, SIZE))
    return np.linalg.norm(predicted - to_image(q, SIZE), axis=1)


def test_motion_vectors_follow_the_known_warp(features: dict[str, Features]) -> None:
    mv = match_saccade(_pair(features, 0, (0.0, 0.0)), _pair(features, 1, (12.0, -8.0)))
    assert len(mv) > 300
    errors = {
        "left motion": _transfer_error("L0", "L1", mv.left_before, mv.left_after),
        "right motion": _transfer_error("R0", "R1", mv.right_before, mv.right_after),
        "stereo before": _transfer_error("L0", "R0", mv.left_before, mv.right_before),
        "stereo after": _transfer_error("L1", "R1", mv.left_after, mv.right_after),
    }
    for name, e in errors.items():
        assert np.median(e) < 0.3, name
        assert np.mean(e > 2.0) < 0.05, (name, np.mean(e > 2.0))  # no thresholds: a few features not re-detected
    # the optional ratio test removes nearly all of the rest
    strict = match_saccade(_pair(features, 0, (0.0, 0.0)), _pair(features, 1, (12.0, -8.0)), options=MatchOptions(ratio=0.8))
    assert len(strict) > 0.8 * len(mv)
    assert np.mean(_transfer_error("L0", "L1", strict.left_before, strict.left_after) > 2.0) < 0.01
    # samples: degrees and centred pixels, rows aligned
    np.testing.assert_array_equal(mv.inputs[:, :4], np.tile([0.0, 0.0, 12.0, -8.0], (len(mv), 1)))
    np.testing.assert_array_equal(mv.inputs[:, 4:], np.hstack([mv.left_before, mv.right_before]))
    np.testing.assert_array_equal(mv.outputs, np.hstack([mv.left_after, mv.right_after]))
    np.testing.assert_allclose(to_image(mv.left_before, SIZE), features["L0"].xy[mv.indices[:, 0]])
    assert np.all(np.abs(mv.left_before) <= [319.5, 239.5])


def test_quadruples_equal_four_independent_cross_checked_matchings(features: dict[str, Features]) -> None:
    """Brute force with OpenCV's own cross-checked matcher as the independent reference."""
    matcher = cv2.BFMatcher(cv2.NORM_L2, crossCheck=True)

    def cross(a: str, b: str) -> dict[int, int]:
        return {m.queryIdx: m.trainIdx for m in matcher.match(features[a].descriptors, features[b].descriptors)}

    st0, st1, left, right = cross("L0", "R0"), cross("L1", "R1"), cross("L0", "L1"), cross("R0", "R1")
    expected = {(i, j, left[i], right[j]) for i, j in st0.items() if i in left and j in right and st1.get(left[i]) == right[j]}
    mv = match_saccade(_pair(features, 0, (0, 0)), _pair(features, 1, (1, 1)))
    got = set(map(tuple, mv.indices.tolist()))
    assert len(got ^ expected) <= 0.005 * len(expected)  # float32 near-ties may resolve differently
    assert len(expected) > 300


def test_mutual_matches_blocks_and_matches_opencv(features: dict[str, Features], monkeypatch: pytest.MonkeyPatch) -> None:
    a, b = features["L0"].descriptors, features["L1"].descriptors
    pairs, distances = mutual_matches(a, b)
    reference = {(m.queryIdx, m.trainIdx): m.distance for m in cv2.BFMatcher(cv2.NORM_L2, crossCheck=True).match(a, b)}
    assert len(set(map(tuple, pairs.tolist())) ^ set(reference)) <= 0.005 * len(reference)
    common = [k for k, p in enumerate(map(tuple, pairs.tolist())) if p in reference]
    np.testing.assert_allclose(distances[common], [reference[tuple(pairs[k])] for k in common], rtol=1e-3, atol=0.05)
    monkeypatch.setattr(matching, "_BLOCK", 97)
    blocked, blocked_d = mutual_matches(a, b)
    np.testing.assert_array_equal(blocked, pairs)
    np.testing.assert_allclose(blocked_d, distances, rtol=1e-5)
    bounded, bounded_d = mutual_matches(a, b, MatchOptions(max_distance=100.0))
    assert np.all(bounded_d <= 100.0) and 0 < len(bounded) < len(pairs)
    assert mutual_matches(a[:0], b)[0].shape == (0, 2)


def test_mutual_check_removes_a_planted_one_way_match(features: dict[str, Features]) -> None:
    """Plant after-features each nearest to a before-feature that itself prefers its true match."""
    rng = np.random.default_rng(1)
    before, after = _pair(features, 0, (0, 0)), _pair(features, 1, (1, 1))
    true_mv = match_saccade(before, after)
    chosen = true_mv.indices[rng.choice(len(true_mv), 20, replace=False)]
    l0, l1 = features["L0"].descriptors, features["L1"].descriptors
    gap = np.linalg.norm(l0[chosen[:, 0]] - l1[chosen[:, 2]], axis=1)
    direction = rng.normal(size=(20, 128))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    fake = (l0[chosen[:, 0]] + 1.1 * gap[:, None] * direction).astype(np.float32)  # a bit farther than the true match
    n = len(features["L1"])
    planted = Features(
        xy=np.vstack([features["L1"].xy, rng.uniform([0, 0], [639, 479], (20, 2))]),
        descriptors=np.vstack([l1, fake]),
        sizes=np.r_[features["L1"].sizes, np.full(20, 3.0)],
        angles=np.r_[features["L1"].angles, np.zeros(20)],
        image_size=SIZE,
    )
    # A one-way matcher (each after-feature to its nearest before-feature) would accept every plant ...
    one_way = np.argmin(((fake[:, None, :] - l0[None]) ** 2).sum(-1), axis=1)
    np.testing.assert_array_equal(one_way, chosen[:, 0])
    # ... the mutual check rejects them all, and keeps (nearly all) the true matches of the same before-features
    # (a plant can also steal a right-after feature's stereo match, which then rightly drops that quadruple).
    mv = match_saccade(before, StereoFeatures(planted, features["R1"], HeadState(1, 1)))
    assert not np.any(mv.indices[:, 2] >= n)
    kept = {tuple(q) for q in chosen.tolist()} & set(map(tuple, mv.indices.tolist()))
    assert len(kept) >= 17


def test_stereo_matches_for_the_controller_and_cache(features: dict[str, Features]) -> None:
    pair = _pair(features, 0, (0, 0))
    stereo = match_stereo(features["L0"], features["R0"])
    assert len(stereo) > 500
    e = _transfer_error("L0", "R0", stereo.left, stereo.right)
    assert np.median(e) < 0.3 and np.mean(e > 2.0) < 0.06  # one pair alone: 30 px of each view have no partner
    assert pair.stereo_matches() is pair.stereo_matches()  # computed once, reused as the next saccade's "before"
    np.testing.assert_array_equal(pair.stereo_matches().indices, stereo.indices)


def test_extractor_and_matcher_validation(features: dict[str, Features]) -> None:
    extractor = FeatureExtractor(SiftParameters(n_features=200))
    image = np.zeros((480, 640), np.uint8)
    cv2.circle(image, (320, 240), 40, 255, -1)
    assert len(extractor(image)) >= 1 and extractor(image).image_size == SIZE
    assert len(extractor(np.zeros((480, 640), np.uint8))) == 0
    with pytest.raises(ValueError, match=r"uint8.*float64"):
        extractor(np.zeros((480, 640)))
    with pytest.raises(ValueError, match=r"\(480, 640, 4\)"):
        extractor(np.zeros((480, 640, 4), np.uint8))
    small = Features(np.zeros((0, 2)), np.zeros((0, 128), np.float32), np.zeros(0), np.zeros(0), (320, 240))
    with pytest.raises(ValueError, match="image sizes differ"):
        match_saccade(_pair(features, 0, (0, 0)), StereoFeatures(small, small, HeadState(0, 0)))
    with pytest.raises(ValueError, match=r"\(3, 128\) and \(2, 64\)"):
        mutual_matches(np.zeros((3, 128)), np.zeros((2, 64)))
    with pytest.raises(ValueError, match="ratio"):
        MatchOptions(ratio=1.5)


def test_stereo_pair_to_sample_set(features: dict[str, Features], tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    scene = mosaic()
    extractor = FeatureExtractor()
    pairs = [
        StereoPair(view(scene, HOMOGRAPHIES[f"L{t}"], 2.0, rng), view(scene, HOMOGRAPHIES[f"R{t}"], 2.0, rng), float(t), HeadState(3.0 * t, -t)) for t in (0, 1)
    ]
    before, after = extractor.stereo(pairs[0]), extractor.stereo(pairs[1])
    mv = match_saccade(before, after)
    assert mv.state_before == HeadState(0.0, 0.0) and mv.state_after == HeadState(3.0, -1.0)
    with SampleSetWriter(tmp_path / "s.samples") as writer:
        writer.append(mv.to_record(target=(3.0, -1.0), stamp=after.stamp))
    loaded = SampleSet.load(tmp_path / "s.samples")
    np.testing.assert_array_equal(loaded.inputs, mv.inputs)
    np.testing.assert_array_equal(loaded.outputs, mv.outputs)


def test_motion_vectors_on_rendered_images_agree_with_ground_truth() -> None:
    sim_head = pytest.importorskip("saccade_sim.head")
    head = sim_head.SimulatedHead("bumblebee_ptu_d46", "lab", seed=0)
    extractor = FeatureExtractor()
    before = extractor.stereo(head.capture())
    head.move_to(12.0, -6.0)
    after = extractor.stereo(head.capture())
    for options, max_outliers in ((None, 0.05), (MatchOptions(ratio=0.9), 0.02)):
        mv = match_saccade(before, after, options=options)
        assert len(mv) > 200
        assert mv.state_before == HeadState(0.0, 0.0) and mv.state_after == head.state()
        truth = head.ground_truth
        for camera, p_before, p_after in ((0, mv.left_before, mv.left_after), (1, mv.right_before, mv.right_after)):
            world = truth.backproject(camera, p_before, (mv.state_before.pan, mv.state_before.tilt), centred=True)
            expected = truth.project_camera(camera, world, (mv.state_after.pan, mv.state_after.tilt), centred=True)
            error = np.linalg.norm(expected - p_after, axis=1)
            assert np.nanmedian(error) < 0.5
            assert np.mean(~(error <= 2.0)) < max_outliers, (camera, options, np.mean(~(error <= 2.0)))


@pytest.mark.parametrize("options", [None, MatchOptions(ratio=0.8), MatchOptions(ratio=0.6, max_distance=200.0)], ids=str)
def test_one_pair_checked_alone_agrees_with_the_whole_matching(features: dict[str, Features], options: MatchOptions | None) -> None:
    left, right = features["L0"], features["R0"]
    pairs, _ = matching.mutual_matches(left.descriptors, right.descriptors, options)
    mutual = {(int(i), int(j)) for i, j in pairs}
    best = matching._nearest(left.descriptors, right.descriptors, False)[0]
    rng = np.random.default_rng(1)
    candidates = [(i, int(best[i])) for i in range(len(left))] + [(int(i), int(j)) for i, j in rng.integers(0, 300, (200, 2))]
    assert len(mutual) > 100
    assert [c for c in candidates if matching.is_mutual_match(left.descriptors, right.descriptors, *c, options) != (c in mutual)] == []
    pair = _pair(features, 0, (0.0, 0.0))
    some = sorted(mutual)[:5]
    alone = [pair.is_stereo_match(i, j, options) for i, j in some] + [pair.is_stereo_match(some[0][0], some[1][1], options)]
    pair.stereo_matches(options)  # now from the cache
    assert alone == [pair.is_stereo_match(i, j, options) for i, j in some] + [False] == [True] * 5 + [False]
    with pytest.raises(IndexError, match="outside descriptors"):
        matching.is_mutual_match(left.descriptors, right.descriptors, len(left), 0)


def test_nearest_and_second_nearest_equal_a_full_sort_also_with_ties(features: dict[str, Features]) -> None:
    queries, reference = features["L0"].descriptors[:300], features["R0"].descriptors.copy()
    reference[7] = reference[3]  # a tie of the nearest: the second nearest is then as near
    queries = np.vstack([queries, reference[3:4]])
    best, first, second = matching._nearest(queries, reference, True)
    d2 = ((queries[:, None, :].astype(np.float64) - reference[None, :, :]) ** 2).sum(axis=2)
    ordered = np.sort(d2, axis=1)
    assert np.array_equal(best, np.argmin(d2, axis=1))
    assert np.allclose(first, ordered[:, 0], atol=1e-2) and np.allclose(second, ordered[:, 1], atol=1e-2)
    assert best[-1] == 3 and second[-1] == pytest.approx(0.0, abs=1e-2)


def _whole_matching_quadruples(before: StereoFeatures, after: StereoFeatures, options: MatchOptions | None) -> np.ndarray:
    """The quadruples from the four whole mutual matchings (how match_saccade computed them before it queried less)."""

    def table(a: Features, b: Features) -> np.ndarray:
        pairs = mutual_matches(a.descriptors, b.descriptors, options)[0]
        out = np.full(len(a), -1)
        out[pairs[:, 0]] = pairs[:, 1]
        return out

    stereo_before = mutual_matches(before.left.descriptors, before.right.descriptors, options)[0]
    stereo_after, left, right = table(after.left, after.right), table(before.left, after.left), table(before.right, after.right)
    i, j = stereo_before[:, 0], stereo_before[:, 1]
    k, m = left[i], right[j]
    ok = (k >= 0) & (m >= 0)
    ok[ok] = stereo_after[k[ok]] == m[ok]
    return np.column_stack([i, j, k, m])[ok]


@pytest.mark.parametrize("options", [None, MatchOptions(ratio=0.8), MatchOptions(ratio=0.6, max_distance=200.0)], ids=str)
def test_saccade_matching_equals_the_four_whole_matchings(features: dict[str, Features], options: MatchOptions | None) -> None:
    """Real SIFT on a warped photograph and on rendered views: querying only the rows that can close a quadruple
    gives exactly the quadruples of the four whole matchings (the descriptors are integer-valued: exact scores)."""
    sim_head = pytest.importorskip("saccade_sim.head")
    head = sim_head.SimulatedHead("bumblebee_ptu_d46", "lab", seed=3)
    extractor = FeatureExtractor()
    rendered = [extractor.stereo(head.capture())]
    head.move_to(-9.0, 4.0)
    rendered.append(extractor.stereo(head.capture()))
    for before, after in ((_pair(features, 0, (0, 0)), _pair(features, 1, (1, 1))), tuple(rendered)):
        assert np.array_equal(before.left.descriptors, np.rint(before.left.descriptors))  # what makes the scores exact
        expected = _whole_matching_quadruples(before, after, options)
        got = match_saccade(before, after, options=options).indices
        assert len(expected) > 100
        np.testing.assert_array_equal(got, expected)
