"""Ground-truth geometry: parallax from the off-axis cameras, lens distortion, stereo misalignment,
projection/back-projection consistency, sign conventions, visibility."""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from saccade_sim.camera import Intrinsics
from saccade_sim.ground_truth import GroundTruth
from saccade_sim.rig import Rig
from saccade_sim.scene import Scene

STATES = [(0.0, 0.0), (20.0, 0.0), (-63.3, 17.1), (88.0, -45.0), (-12.5, 30.0)]


def _ideal_lenses(rig: Rig) -> Rig:
    cameras = tuple(dataclasses.replace(c, intrinsics=c.intrinsics.without_distortion()) for c in rig.cameras)
    return dataclasses.replace(rig, cameras=cameras)  # type: ignore[arg-type]


def _on_axes(rig: Rig) -> Rig:
    """The same rig with both optical centres on the pan and tilt axes (no parallax possible)."""
    cameras = tuple(dataclasses.replace(c, position_m=(0.0, 0.0, 0.0)) for c in rig.cameras)
    return dataclasses.replace(rig, cameras=cameras, tilt_axis_m=(0.0, 0.0, 0.0))  # type: ignore[arg-type]


def test_parallax_near_and_far_points_separate_after_a_pan(rig: Rig, lab: Scene) -> None:
    for candidate, expect_parallax in ((rig, True), (_on_axes(rig), False)):
        truth = GroundTruth(candidate, lab)
        origin, direction = truth.rays(0, [[410.0, 190.0]], (0.0, 0.0))
        forward = truth.camera_pose(0, (0.0, 0.0)).rotation[:, 2]
        near, far = (origin + direction * depth / float(direction[0] @ forward) for depth in (0.5, 5.0))
        before = truth.project_camera(0, np.vstack([near, far]), (0.0, 0.0))
        np.testing.assert_allclose(before, [[410.0, 190.0], [410.0, 190.0]], atol=1e-6)  # one ray, one pixel
        after = truth.project_camera(0, np.vstack([near, far]), (20.0, 0.0))
        separation = float(np.linalg.norm(after[0] - after[1]))
        if expect_parallax:
            assert separation > 1.0, separation  # about 3.5 px with this rig
        else:
            assert separation < 1e-6, separation


def _line_residual(pixels: np.ndarray) -> float:
    """Largest distance (px) of the points from their total-least-squares line."""
    centred = pixels - pixels.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return float(np.max(np.abs(centred @ vt[1])))


@pytest.mark.parametrize("row", [25.0, 240.0])
def test_straight_world_lines_bend_with_the_lens(rig: Rig, lab: Scene, row: float) -> None:
    state = (10.0, -5.0)
    residuals = {}
    for name, candidate in (("real", rig), ("ideal", _ideal_lenses(rig))):
        truth = GroundTruth(candidate, lab)
        origin, direction = truth.rays(0, [[320.0, row]], state)
        start = origin + 3.0 * direction[0]
        across = truth.camera_pose(0, state).rotation[:, 0]  # the camera's x axis: a line across the image
        points = start + np.linspace(-4.0, 4.0, 401)[:, None] * across
        pixels = truth.project_camera(0, points, state)
        inside = (pixels[:, 0] >= 0.0) & (pixels[:, 0] <= 639.0)
        assert inside.sum() > 50
        residuals[name] = _line_residual(pixels[inside])
    assert residuals["ideal"] < 1e-6
    if row < 100.0:
        assert residuals["real"] > 5.0, residuals  # barrel distortion bows lines near the border
    else:
        assert residuals["real"] < 2.0, residuals  # and barely bends one through the centre


def test_vertical_axes_of_the_stereo_pair_are_not_aligned(rig: Rig, lab: Scene) -> None:
    ideal = _ideal_lenses(rig)
    truth = GroundTruth(ideal, lab)
    state = (0.0, 0.0)
    left_pose = truth.camera_pose(0, state)
    right = ideal.cameras[1]
    # A far point straight ahead of the left camera: the right camera sees it displaced by its own rotation.
    far = left_pose.translation + 1000.0 * left_pose.rotation[:, 2]
    left_px, right_px = (p[0] for p in truth.project(far[None], state))
    pitch, yaw = math.radians(right.pitch_deg), math.radians(right.yaw_deg)
    expected_y = right.intrinsics.cy + right.intrinsics.fy * math.tan(pitch) / math.cos(yaw)  # looking up -> lower in the image
    assert right_px[1] == pytest.approx(expected_y, abs=0.1)
    assert left_px[1] == pytest.approx(ideal.cameras[0].intrinsics.cy, abs=1e-6)
    # Far points along the left camera's centre row: the right camera's roll tilts their row.
    xs = np.linspace(20.0, 620.0, 31)
    origin, directions = truth.rays(0, np.stack([xs, np.full_like(xs, ideal.cameras[0].intrinsics.cy)], axis=-1), state)
    _, right_row = truth.project(origin + 1000.0 * directions, state)
    slope = np.polyfit(right_row[:, 0], right_row[:, 1], 1)[0]
    assert slope == pytest.approx(-math.tan(math.radians(right.roll_deg)), rel=0.1)  # right-handed roll about the optical axis
    assert np.ptp(right_row[:, 1]) > 5.0  # several pixels of vertical misalignment across the image
    # With the real lenses the misalignment is there as well
    left_real, right_real = GroundTruth(rig, lab).project(far[None], state)
    assert abs(right_real[0, 1] - left_real[0, 1]) > 1.0


@pytest.mark.parametrize("scene_name", ["lab", "lab_near"])
def test_projection_and_backprojection_round_trip(rig: Rig, lab: Scene, lab_near: Scene, scene_name: str) -> None:
    scene = lab if scene_name == "lab" else lab_near
    truth = GroundTruth(rig, scene)
    rng = np.random.default_rng(7)
    corners = np.array([[0.0, 0.0], [639.0, 0.0], [0.0, 479.0], [639.0, 479.0], [-0.5, -0.5], [639.5, 479.5]])
    pixels = np.vstack([rng.uniform([0.0, 0.0], [639.0, 479.0], (500, 2)), corners])
    for state in STATES:
        for camera in (0, 1):
            points = truth.backproject(camera, pixels, state)
            assert not np.isnan(points).any()  # the scene encloses the head: every pixel sees a surface
            back = truth.project_camera(camera, points, state)
            assert float(np.max(np.abs(back - pixels))) < 0.05
            depth = truth.depth(camera, pixels, state)
            assert np.all(depth > 0.02) and np.all(depth < 12.0)
            centred = truth.project_camera(camera, points, state, centred=True)
            np.testing.assert_allclose(centred + [319.5, 239.5], back)
            np.testing.assert_allclose(truth.backproject(camera, centred, state, centred=True), points, atol=1e-9)


def test_projection_matches_opencv(rig: Rig, lab: Scene) -> None:
    truth = GroundTruth(rig, lab)
    points = np.random.default_rng(3).uniform([2.0, -2.0, -1.0], [4.0, 2.0, 1.0], (200, 3))
    for state in STATES[:3]:
        for camera in (0, 1):
            world_to_camera = truth.camera_pose(camera, state).inverse()
            rvec, _ = cv2.Rodrigues(world_to_camera.rotation)
            intrinsics: Intrinsics = rig.cameras[camera].intrinsics
            expected, _ = cv2.projectPoints(points, rvec, world_to_camera.translation, intrinsics.camera_matrix(), np.array(intrinsics.distortion))
            ours = truth.project_camera(camera, points, state)
            in_front = world_to_camera.apply(points)[:, 2] > 0.1
            np.testing.assert_allclose(ours[in_front], expected[in_front, 0], atol=1e-6)


def test_sign_conventions(rig: Rig, lab: Scene) -> None:
    truth = GroundTruth(rig, lab)
    point = truth.backproject(0, [[320.0, 240.0]], (0.0, 0.0))
    base = truth.project_camera(0, point, (0.0, 0.0))[0]
    panned = truth.project_camera(0, point, (5.0, 0.0))[0]
    tilted = truth.project_camera(0, point, (0.0, 5.0))[0]
    assert panned[0] - base[0] > 30.0 and abs(panned[1] - base[1]) < 3.0  # positive pan: features move right
    assert tilted[1] - base[1] > 30.0 and abs(tilted[0] - base[0]) < 3.0  # positive tilt: features move down


def test_visibility_and_occlusion(rig: Rig, lab: Scene) -> None:
    truth = GroundTruth(rig, lab)
    state = (0.0, -10.0)
    # The desk stands in front of the front wall: a point on it is visible, one behind it is not.
    desk = lab.rectangle("desk.front")
    on_desk = desk.pose.translation
    left = truth.project_camera(0, on_desk[None], state)
    assert truth.surface_at(0, left, state) == ["desk.front"]
    behind = on_desk + 0.3 * (on_desk - truth.camera_pose(0, state).translation)
    visible = truth.visible(np.vstack([on_desk, behind]), state)
    assert visible[0].all() and not visible[1].any()
    assert not truth.visible(on_desk[None], (-90.0, 0.0)).any()  # out of view when looking right
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        truth.project(np.zeros((4, 2)), state)
