"""saccade_core.config_paths: the one lookup of config/ (environment, source tree, installed share)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import saccade_core.config_paths as config_paths
from saccade_core.config_paths import CONFIG_ENV, config_root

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
    return subprocess.run([sys.executable, "-c", code, str(module.parent)], env=env, capture_output=True, text=True, timeout=30)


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
