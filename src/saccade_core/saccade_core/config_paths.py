"""Where the workspace's ``config/`` (node parameters, rigs, scenes, cameras) is: the one lookup every package uses.

In order: ``$SACCADE_CONFIG_DIR``; the source tree's ``config/`` above this file (a checkout, also
with a symlinked install); the installed ``share/saccade_bringup/config`` under each prefix of
``$AMENT_PREFIX_PATH`` (``saccade_bringup`` installs the workspace's ``config/``). Pure: no ROS.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CONFIG_ENV", "ConfigNotFound", "config_root"]

CONFIG_ENV = "SACCADE_CONFIG_DIR"
_SHARE = Path("share") / "saccade_bringup" / "config"


class ConfigNotFound(FileNotFoundError):
    """No ``config/`` directory was found; the message lists the places looked in."""


def _is_config(path: Path) -> bool:
    return (path / "rigs").is_dir() or (path / "scenes").is_dir()


def config_root() -> Path:
    """The ``config/`` directory (see the module docstring); :class:`ConfigNotFound` listing where it looked."""
    override = os.environ.get(CONFIG_ENV)
    if override:
        return Path(override)
    here = Path(__file__).resolve()
    looked = []
    for parent in here.parents:
        looked.append(parent / "config")
        if _is_config(parent / "config"):
            return parent / "config"
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        looked.append(Path(prefix) / _SHARE)
        if _is_config(Path(prefix) / _SHARE):
            return Path(prefix) / _SHARE
    raise ConfigNotFound(f"no config/ directory (with rigs/ or scenes/) found; set {CONFIG_ENV}; looked in {[str(p) for p in looked]}")
