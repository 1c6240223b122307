"""World profiles: names, groups, combinations, YAML files and overrides; defaults held together; errors naming the value."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from saccade_sim.config_io import ConfigError
from saccade_sim.rig import Rig
from saccade_sim.scene import Scene
from saccade_sim.world import GROUPS, PHENOMENA, WORLD_NAMES, WorldProfile, load_world, override_world
from saccade_sim.world_specs import AutoExposureSpec, CompressionSpec, FrameDropSpec, RollingShutterSpec

REPO = Path(__file__).resolve().parents[2]


def test_clean_is_the_default_and_adds_nothing() -> None:
    assert load_world() == load_world("clean") == WorldProfile()
    assert load_world("clean").is_clean and not load_world("clean").time_dependent
    assert load_world(REPO / "config" / "worlds" / "clean.yaml").is_clean


def test_messy_yaml_holds_the_specs_defaults() -> None:
    """config/worlds/messy.yaml and the dataclass defaults are the same values (the file is the documentation)."""
    from_file = load_world(REPO / "config" / "worlds" / "messy.yaml")
    builtin = WorldProfile(name="messy", **{name: kind() for name, kind in PHENOMENA.items()})
    assert from_file == builtin
    assert load_world("messy") == builtin and builtin.active == tuple(PHENOMENA)
    data = yaml.safe_load((REPO / "config" / "worlds" / "messy.yaml").read_text())
    for name, kind in PHENOMENA.items():  # every setting is written out in the file
        assert sorted(data[name]) == sorted(f.name for f in dataclasses.fields(kind) if "range" in f.metadata), name


@pytest.mark.parametrize("name", list(PHENOMENA))
def test_a_phenomenon_alone_has_the_messy_settings(name: str) -> None:
    world = load_world(name)
    assert world.active == (name,)
    assert getattr(world, name) == getattr(load_world("messy"), name)


def test_groups_and_combinations() -> None:
    assert load_world("photometric").active == ("auto_exposure", "illumination", "flicker", "vignetting", "compression")
    assert set(GROUPS["photometric"]) == set(load_world("photometric").active)
    combined = load_world(" compression, movers ")
    assert combined.active == ("compression", "movers") and combined.name == "compression, movers"
    assert load_world("photometric,head_fixed").active == (*load_world("photometric").active[:4], "compression", "head_fixed")
    assert set(WORLD_NAMES) == {"clean", "messy", "photometric", *PHENOMENA}
    assert load_world("frame_drops,stamp_jitter").time_dependent and not load_world("frame_drops,stamp_jitter").changes_images
    assert not load_world("vignetting,compression").time_dependent and load_world("vignetting").changes_images


def test_a_world_file_starts_from_a_base_and_overrides_it(tmp_path: Path) -> None:
    path = tmp_path / "office.yaml"
    path.write_text("base: messy\nseed: 4\ncompression: {quality: 55}\nmovers: null\nflicker: {frequency_hz: 120.0}\n")
    world = load_world(path)
    assert world.name == "office" and world.seed == 4
    assert world.compression == CompressionSpec(quality=55, quality_spread=5)
    assert world.movers is None and world.flicker is not None and world.flicker.frequency_hz == 120.0
    assert world.auto_exposure == AutoExposureSpec()
    minimal = tmp_path / "only.yaml"
    minimal.write_text("name: just drops\nframe_drops: {probability: 0.5}\nrolling_shutter: true\n")
    assert load_world(str(minimal)).active == ("rolling_shutter", "frame_drops")
    assert load_world({"base": "compression", "compression": {"quality": 30}}).compression == CompressionSpec(quality=30)


def test_overrides_switch_on_change_and_switch_off() -> None:
    world = override_world(load_world("clean"), {"compression": {"quality": 50}, "frame_drops": True})
    assert world.active == ("frame_drops", "compression") and world.compression == CompressionSpec(quality=50)
    assert override_world(load_world("messy"), {"movers": None}).active == tuple(n for n in PHENOMENA if n != "movers")


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("sparkles", "unknown world 'sparkles'"),
        ("compression,sparkles", "unknown world 'sparkles' in 'compression,sparkles'"),
        ("", "world name is empty"),
    ],
)
def test_bad_names_are_named(text: str, words: str) -> None:
    with pytest.raises(ConfigError, match=words):
        load_world(text)


@pytest.mark.parametrize(
    ("content", "words"),
    [
        ("compression: {quality: 500}", r"key 'compression.quality' must lie in \[1, 100\] \(JPEG quality\), got 500"),
        ("compression: {quality: 80.5}", "key 'compression.quality' must be an integer, got 80.5"),
        ("compression: {qualty: 80}", r"unknown key\(s\) \['compression.qualty'\]"),
        ("auto_exposure: {drift_period_s: [40, 4]}", "key 'auto_exposure.drift_period_s' must be a \\[low, high\\] pair with low <= high"),
        ("auto_exposure: {min_exposure_s: 0.05, max_exposure_s: 0.01}", "min_exposure_s 0.05 exceeds max_exposure_s 0.01"),
        ("frame_drops: {probability: 1.5}", r"key 'frame_drops.probability' must lie in \[0.0, 0.9\]"),
        ("flicker: 3", "key 'flicker': expected a mapping of settings, true or null, got 3"),
        ("sparkle: true", r"unknown key\(s\) \['sparkle'\]"),
        ("exposure_s: 0", "key 'exposure_s': must be >= 1e-06, got 0.0"),
        ("base: clean.yaml", "key 'base': must name a world"),
    ],
)
def test_bad_world_files_are_named_with_their_value(tmp_path: Path, content: str, words: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(content + "\n")
    with pytest.raises(ConfigError, match=words) as caught:
        load_world(path)
    assert str(path) in str(caught.value)


def test_specs_built_in_code_are_checked() -> None:
    with pytest.raises(ValueError, match=r"FrameDropSpec.probability must lie in \[0.0, 0.9\] .*got 2.0"):
        FrameDropSpec(probability=2.0)
    with pytest.raises(ValueError, match="WorldProfile.seed must be a non-negative int, got -1"):
        WorldProfile(seed=-1)
    with pytest.raises(TypeError, match="WorldProfile.compression must be a CompressionSpec or None"):
        WorldProfile(compression=FrameDropSpec())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown phenomena"):
        load_world("messy").only("sparkles")
    assert load_world("messy").only("compression", "movers").active == ("compression", "movers")


def test_timing_longer_than_the_frame_period_is_refused(rig: Rig, lab: Scene) -> None:
    slow = dataclasses.replace(load_world("rolling_shutter"), rolling_shutter=RollingShutterSpec(readout_s=0.05))
    with pytest.raises(ConfigError, match=r"rolling_shutter.readout_s 0.05 s must be shorter than the frame period 0.03333 s"):
        load_world(slow, rig, lab)
    resolved = load_world("movers,head_fixed", rig, lab)
    assert resolved.resolved and resolved.movers is not None and resolved.movers.movers
    assert resolved.head_fixed is not None and resolved.head_fixed.parts
    assert not load_world("movers").resolved
