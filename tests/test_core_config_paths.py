"""saccade_core.config_paths: the one lookup of config/ (environment, source tree, installed share)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import saccade_core.config_paths as config_paths
from saccade_core.config_paths import CONFIG_ENV, ConfigNotFound, config_root, package_share, resolve_resource

REPO = Path(__file__).resolve().parents[1]


def test_the_source_tree_config_is_found(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(CONFIG_ENV, raising=False)
    assert config_root() == REPO / "config"


def test_the_environment_wins(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv(CONFIG_ENV, str(tmp_path))
    assert config_root() == tmp_path


def _run_copy(tmp_path: Path, prefixes: list[Path]) -> subprocess.CompletedProcess[str]:
    """The module copied where no config/ lies above it: only the installed share can be found."""
    module = tmp_path / "lonely" / "config_paths.py"
    module.parent.mkdir(exist_ok=True)
    shutil.copy(config_paths.__file__, module)
    env = {k: v for k, v in os.environ.items() if k != CONFIG_ENV} | {"AMENT_PREFIX_PATH": os.pathsep.join(map(str, prefixes))}
    code = "import sys; sys.path.insert(0, sys.argv[1]); import config_paths; print(config_paths.config_root())"
    return subprocess.run([sys.executable, "-c", code, str(module.parent)], env=env, capture_output=True, text=True, timeout=120)


def test_the_installed_share_is_found_and_a_miss_names_the_places(tmp_path: Path) -> None:
    share = tmp_path / "install" / "share" / "saccade_bringup" / "config"
    (share / "rigs").mkdir(parents=True)
    found = _run_copy(tmp_path, [tmp_path / "elsewhere", tmp_path / "install"])
    assert found.returncode == 0, found.stderr
    assert Path(found.stdout.strip()) == share
    shutil.rmtree(share)
    missed = _run_copy(tmp_path, [tmp_path / "install"])
    assert missed.returncode != 0
    assert "ConfigNotFound" in missed.stderr and CONFIG_ENV in missed.stderr and str(tmp_path / "install") in missed.stderr


def test_package_urls_resolve_in_the_installed_share_else_the_source_tree(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    prefix = tmp_path / "install"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "saccade_bringup").touch()
    monkeypatch.setenv("AMENT_PREFIX_PATH", os.pathsep.join([str(tmp_path / "empty"), str(prefix)]))
    url = "package://saccade_bringup/config/camera_info/bumblebee_ptu_d46_left.yaml"
    assert resolve_resource(url) == prefix / "share" / "saccade_bringup" / "config" / "camera_info" / "bumblebee_ptu_d46_left.yaml"
    monkeypatch.setenv("AMENT_PREFIX_PATH", "")  # nothing installed: this checkout's package
    assert package_share("saccade_bringup") == REPO / "src" / "saccade_bringup"
    assert resolve_resource(url).is_file()
    with pytest.raises(ConfigNotFound, match="no_such_package"):
        package_share("no_such_package")


def test_paths_in_parameter_files_never_depend_on_the_working_directory(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv(CONFIG_ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    assert resolve_resource("camera_info/bumblebee_ptu_d46_right.yaml") == REPO / "config" / "camera_info" / "bumblebee_ptu_d46_right.yaml"
    assert resolve_resource("file:///etc/hosts") == Path("/etc/hosts") and resolve_resource("/etc/hosts") == Path("/etc/hosts")
    for bad in ("file://relative/x.yaml", "package://saccade_bringup", "http://example.org/left.yaml"):
        with pytest.raises(ValueError, match="got"):
            resolve_resource(bad)


def test_the_config_directory_belongs_to_saccade_bringup() -> None:
    """Each package installs only its own files (setup.py names nothing outside its folder); config/ at the top links there."""
    assert (REPO / "config").is_symlink() and (REPO / "config").resolve() == REPO / "src" / "saccade_bringup" / "config"
    for setup in (REPO / "src").glob("*/setup.py"):
        assert "../" not in setup.read_text(), setup
