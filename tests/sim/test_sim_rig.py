"""Rig model: YAML loading and validation, PTU quantisation and timing, forward kinematics."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from saccade_sim.config_io import ConfigError, config_root
from saccade_sim.rig import Rig, load_rig

RIG_FILE = config_root() / "rigs" / "bumblebee_ptu_d46.yaml"


def _raw() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load(RIG_FILE.read_text())
    return data


def _write(tmp_path: Path, data: dict[str, Any]) -> Path:
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_default_rig_is_the_papers_robot(rig: Rig) -> None:
    assert rig.image_size == (640, 480)
    assert rig.baseline_m == pytest.approx(0.12, abs=0.005)
    limits = rig.ptu.limits
    assert (limits.pan_min, limits.pan_max, limits.tilt_min, limits.tilt_max) == (-90.0, 90.0, -47.0, 31.0)
    assert limits.resolution == 0.0129
    left, right = (camera.intrinsics for camera in rig.cameras)
    for intrinsics in (left, right):
        assert 440.0 < intrinsics.fx < 480.0 and 440.0 < intrinsics.fy < 480.0
        assert intrinsics.distortion[0] < -0.2  # barrel
        assert abs(intrinsics.cx - 319.5) > 1.0 or abs(intrinsics.cy - 239.5) > 1.0  # principal point off-centre
    assert (left.cx, left.cy) != (right.cx, right.cy)
    assert abs(rig.cameras[1].roll_deg) >= 0.5 and abs(rig.cameras[1].pitch_deg) >= 0.5
    assert load_rig(RIG_FILE) == rig  # by path as well as by name


def test_cameras_sit_off_both_rotation_axes(rig: Rig) -> None:
    for camera in (0, 1):
        centre = rig.camera_pose(camera, 0.0, 0.0).translation
        assert math.hypot(centre[0], centre[1]) > 0.03  # off the pan axis (base z axis)
        tilt_origin = np.array(rig.tilt_axis_m)
        offset = centre - tilt_origin
        assert math.hypot(offset[0], offset[2]) > 0.05  # off the tilt axis (y axis through tilt_origin)


def test_kinematics_signs_and_rigidity(rig: Rig) -> None:
    forward = rig.camera_pose(0, 0.0, 0.0).rotation[:, 2]
    np.testing.assert_allclose(forward, [1.0, 0.0, 0.0], atol=1e-12)
    assert rig.camera_pose(0, 30.0, 0.0).rotation[1, 2] == pytest.approx(math.sin(math.radians(30.0)))  # pan + looks left (+y)
    assert rig.camera_pose(0, 0.0, 20.0).rotation[2, 2] == pytest.approx(math.sin(math.radians(20.0)))  # tilt + looks up (+z)
    for pan, tilt in ((0.0, 0.0), (37.0, -21.0), (-90.0, 31.0)):
        left, right = rig.camera_poses(pan, tilt)
        for pose in (left, right):
            np.testing.assert_allclose(pose.rotation @ pose.rotation.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(pose.rotation) == pytest.approx(1.0)
        assert np.linalg.norm(left.translation - right.translation) == pytest.approx(rig.baseline_m)
    with pytest.raises(ValueError, match="camera must be 0"):
        rig.camera_pose(2, 0.0, 0.0)


def test_ptu_quantisation_and_limits_in_steps(rig: Rig) -> None:
    ptu = rig.ptu
    assert ptu.to_steps(10.0, -5.0) == (round(10.0 / 0.0129), round(-5.0 / 0.0129))
    pan, tilt = ptu.quantise(10.0, -5.0)
    assert abs(pan - 10.0) <= 0.0129 / 2 and abs(tilt + 5.0) <= 0.0129 / 2
    assert pan / 0.0129 == pytest.approx(round(pan / 0.0129), abs=1e-9)
    low, high = ptu.pan_limit_steps
    assert low * 0.0129 >= -90.0 and high * 0.0129 <= 90.0 and (high + 1) * 0.0129 > 90.0
    assert ptu.to_steps(90.0, 31.0) == (high, ptu.tilt_limit_steps[1])  # rounding never leaves the limits


def test_ptu_move_duration_is_trapezoidal(rig: Rig) -> None:
    ptu = rig.ptu  # 60 deg/s, 300 deg/s^2: the ramp takes 0.2 s and 6 deg
    settle = ptu.settle_time_s
    assert ptu.move_duration((0.0, 0.0), (0.0, 0.0)) == 0.0
    assert ptu.move_duration((0.0, 0.0), (30.0, 0.0)) == pytest.approx(30.0 / 60.0 + 60.0 / 300.0 + settle)
    assert ptu.move_duration((0.0, 0.0), (0.0, -3.0)) == pytest.approx(2.0 * math.sqrt(3.0 / 300.0) + settle)
    assert ptu.move_duration((0.0, 0.0), (30.0, 3.0)) == ptu.move_duration((0.0, 0.0), (30.0, 0.0))  # axes move at once


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["cameras"]["left"].pop("focal_px"), "cameras.left.focal_px"),
        (lambda d: d["cameras"]["right"].update(focal_px=[-460.0, 460.0]), "cameras.right.focal_px"),
        (lambda d: d["cameras"]["left"].update(principal_point_px=[700.0, 240.0]), "cameras.left.principal_point_px"),
        (lambda d: d["cameras"]["left"].update(distortion=[-0.28, 0.08]), "cameras.left.distortion"),
        (lambda d: d["cameras"]["left"].update(distortion=[2.0, -5.0, 0.0, 0.0, 0.0]), "cameras.left.distortion"),
        (lambda d: d["cameras"]["left"].update(fx=460.0), "cameras.left.fx"),
        (lambda d: d["ptu"].update(tilt_limits_deg=[31.0, -47.0]), "ptu.tilt_limits_deg"),
        (lambda d: d["ptu"].update(resolution_deg="fine"), "ptu.resolution_deg"),
        (lambda d: d["ptu"].update(max_speed_deg_s=0.0), "ptu.max_speed_deg_s"),
        (lambda d: d["imaging"].update(read_noise_dn=float("nan")), "imaging.read_noise_dn"),
        (lambda d: d["cameras"]["right"]["rotation_deg"].update(rol=1.0), "cameras.right.rotation_deg.rol"),
        (lambda d: d.pop("ptu"), "'ptu'"),
        (lambda d: d.update(image_size=[640.5, 480]), "image_size"),
    ],
)
def test_bad_rig_yaml_names_the_key(tmp_path: Path, edit: Any, message: str) -> None:
    data = _raw()
    edit(data)
    with pytest.raises(ConfigError, match=message.replace(".", r"\.").replace("[", r"\[")) as caught:
        Rig.from_yaml(_write(tmp_path, data))
    assert "rig.yaml" in str(caught.value)  # the file is named too


def test_bad_rig_files(tmp_path: Path) -> None:
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        Rig.from_yaml(tmp_path / "list.yaml")
    (tmp_path / "broken.yaml").write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        Rig.from_yaml(tmp_path / "broken.yaml")
    with pytest.raises(ConfigError, match="unknown rig 'no_such_rig'.*bumblebee_ptu_d46"):
        load_rig("no_such_rig")
    with pytest.raises(ConfigError, match="does not exist"):
        load_rig(tmp_path / "missing.yaml")
