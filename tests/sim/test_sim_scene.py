"""Scene model and textures: YAML loading and validation, boxes, determinism of the textures."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from saccade_sim.config_io import ConfigError
from saccade_sim.scene import BOX_FACES, Scene, load_scene
from saccade_sim.textures import PHOTOS, TextureSpec, make_texture, photo


def _scene(surfaces: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    return {"name": "test", "surfaces": surfaces, **extra}


WALL = {"name": "wall", "type": "rectangle", "position_m": [3.0, 0.0, 0.0], "size_m": [4.0, 3.0], "texture": {"type": "noise"}}


def test_both_scenes_load(lab: Scene, lab_near: Scene) -> None:
    assert lab.name == "lab" and lab_near.name == "lab_near"
    np.testing.assert_allclose(lab.head_pose.translation, [0.0, 0.0, 0.0])
    assert np.linalg.norm(lab_near.head_pose.translation - lab.head_pose.translation) > 1.0  # the head moved
    lab_names = {r.name for r in lab.rectangles}
    assert lab_names < {r.name for r in lab_near.rectangles}  # includes the room, adds near objects
    assert load_scene("lab") is lab  # cached per file version


def test_rectangle_frame_conventions() -> None:
    scene = Scene.from_dict(
        _scene(
            [
                WALL,
                {
                    "name": "left",
                    "type": "rectangle",
                    "position_m": [0.0, 3.0, 0.0],
                    "rotation_deg": {"yaw": 90},
                    "size_m": [1, 1],
                    "texture": {"type": "noise"},
                },
                {
                    "name": "floor",
                    "type": "rectangle",
                    "position_m": [0.0, 0.0, -1.0],
                    "rotation_deg": {"pitch": 90},
                    "size_m": [1, 1],
                    "texture": {"type": "noise"},
                },
            ]
        )
    )
    wall, left, floor = scene.rectangles
    np.testing.assert_allclose(wall.normal, [-1.0, 0.0, 0.0], atol=1e-12)  # faces a viewer at the origin
    np.testing.assert_allclose(wall.u_axis, [0.0, -1.0, 0.0], atol=1e-12)  # texture columns to the viewer's right
    np.testing.assert_allclose(wall.v_axis, [0.0, 0.0, -1.0], atol=1e-12)  # texture rows downwards
    np.testing.assert_allclose(wall.corners()[0], [3.0, 2.0, 1.5])  # top-left as seen from the origin
    np.testing.assert_allclose(left.normal, [0.0, -1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(floor.normal, [0.0, 0.0, 1.0], atol=1e-12)


def test_box_is_six_outward_one_sided_faces() -> None:
    size = [0.4, 0.6, 0.8]
    scene = Scene.from_dict(
        _scene(
            [
                {
                    "name": "b",
                    "type": "box",
                    "position_m": [1.0, 2.0, 3.0],
                    "rotation_deg": {"yaw": 30, "pitch": 10},
                    "size_m": size,
                    "texture": {"type": "clutter", "seed": 5},
                    "faces": {"top": {"type": "photo", "image": "coins"}},
                }
            ]
        )
    )
    faces = scene.rectangles
    assert [f.name for f in faces] == [f"b.{name}" for name in BOX_FACES]
    centre = np.array([1.0, 2.0, 3.0])
    areas = sorted(f.width_m * f.height_m for f in faces)
    assert areas == pytest.approx(sorted([0.6 * 0.8, 0.6 * 0.8, 0.4 * 0.8, 0.4 * 0.8, 0.4 * 0.6, 0.4 * 0.6]))
    for face in faces:
        assert not face.two_sided
        assert float(face.normal @ (face.pose.translation - centre)) > 0.0  # outward
        assert np.all(np.abs((face.corners() - centre) @ face.pose.rotation) <= np.array(size).max() / 2 + 1e-9)
    assert scene.rectangle("b.top").texture.image == "coins"
    seeds = {f.texture.seed for f in faces if f.texture.kind == "clutter"}
    assert len(seeds) == 5  # an explicit seed still gives every face its own texture


@pytest.mark.parametrize(
    ("surface", "message"),
    [
        ({**WALL, "texture": {"type": "photo", "image": "lena"}}, r"surfaces\[0\] \(wall\)\.texture\.image.*'lena'"),
        ({**WALL, "texture": {"type": "marble"}}, r"texture\.type.*'marble'"),
        ({**WALL, "texture": {"type": "noise", "std": -1}}, r"texture\.std.*-1"),
        ({**WALL, "texture": {"type": "noise", "min_scale_m": 0.5, "max_scale_m": 0.1}}, "min_scale_m"),
        ({**WALL, "size_m": [4.0, 0.0]}, r"size_m.*> 0"),
        ({**WALL, "size_m": [4.0]}, r"size_m.*list of 2"),
        ({**WALL, "position_m": [1, 2, "x"]}, r"position_m\[2\]"),
        ({**WALL, "rotation_deg": {"yaw": 10, "tilt": 3}}, r"rotation_deg\.tilt"),
        ({**WALL, "colour": "red"}, r"colour"),
        ({**WALL, "type": "sphere"}, r"type.*'sphere'"),
        ({**WALL, "texture": {"type": "noise", "texels_per_m": 5000}}, r"exceeds 8192"),
    ],
)
def test_bad_scene_names_the_key(surface: dict[str, Any], message: str) -> None:
    with pytest.raises((ConfigError, ValueError), match=message):
        Scene.from_dict(_scene([surface]))


def test_bad_scene_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="duplicate surface names"):
        Scene.from_dict(_scene([WALL, WALL]))
    with pytest.raises(ConfigError, match="no surfaces"):
        Scene.from_dict(_scene([]))
    (tmp_path / "a.yaml").write_text(yaml.safe_dump(_scene([WALL], include=["b.yaml"])))
    (tmp_path / "b.yaml").write_text(yaml.safe_dump(_scene([], include=["a.yaml"])))
    with pytest.raises(ConfigError, match="include cycle"):
        Scene.from_yaml(tmp_path / "a.yaml")
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(_scene([{**WALL, "size_m": "big"}])))
    with pytest.raises(ConfigError, match=r"c\.yaml.*size_m"):
        Scene.from_yaml(tmp_path / "c.yaml")
    with pytest.raises(ConfigError, match="unknown scene 'atrium'.*lab"):
        load_scene("atrium")


def test_textures_are_deterministic_and_seeded() -> None:
    for kind in ("noise", "clutter", "collage", "checker"):
        spec = TextureSpec(kind, seed=3, texels_per_m=200.0)
        first, again = make_texture(spec, (1.0, 0.5)), make_texture(spec, (1.0, 0.5))
        assert first.shape == (100, 200) and first.dtype == np.uint8
        assert np.array_equal(first, again)
        other = make_texture(TextureSpec(kind, seed=4, texels_per_m=200.0), (1.0, 0.5))
        assert np.mean(first != other) > 0.5
        assert first.std() > 20.0  # real contrast for SIFT


def test_all_offline_photos_load_as_grey() -> None:
    for name in PHOTOS:
        image = photo(name)
        assert image.dtype == np.uint8 and image.ndim == 2 and min(image.shape) >= 100 and image.max() > image.min()
    with pytest.raises(ValueError, match="unknown photo 'lena'"):
        photo("lena")
