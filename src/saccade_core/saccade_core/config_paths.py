"""Where the workspace's ``config/`` (node parameters, rigs, scenes, cameras) is: the one lookup every package uses.

``config/`` belongs to ``saccade_bringup`` (``src/saccade_bringup/config``, installed to
``share/saccade_bringup/config``; the repository's top-level ``config`` is a link to it). In order:
``$SACCADE_CONFIG_DIR``; the source tree's ``config/`` above this file (a checkout, also with a
symlinked install); the installed ``share/saccade_bringup/config`` under each prefix of
``$AMENT_PREFIX_PATH``.

Files named in parameter files (camera calibrations) resolve with :func:`resolve_resource`, never
against the working directory: ``package://<package>/<path>`` (as ROS's camera_info_manager
writes them) in that package's installed share, found through the ament index as
``ament_index_python`` finds it, else in the source tree's ``src/<package>/<path>``;
``file:///abs/path`` and absolute paths as they are; a relative path in :func:`config_root`.
Pure: no ROS.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CONFIG_ENV", "ConfigNotFound", "config_root", "package_share", "resolve_resource"]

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


def _prefixes() -> list[Path]:
    return [Path(p) for p in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep))]


def _source_tree() -> Path | None:
    """The checkout this file lies in (the folder holding ``src/saccade_core``), if any."""
    here = Path(__file__).resolve()
    return next((parent for parent in here.parents if (parent / "src" / "saccade_core").is_dir()), None)


def package_share(package: str) -> Path:
    """``<prefix>/share/<package>`` of the first ``AMENT_PREFIX_PATH`` prefix whose ament index lists the package
    (``get_package_share_directory``'s answer), else the source tree's ``src/<package>``; :class:`ConfigNotFound`
    naming the places looked in."""
    looked = []
    for prefix in _prefixes():
        marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / package
        looked.append(marker)
        if marker.is_file():
            return prefix / "share" / package
    source = _source_tree()
    if source is not None and (source / "src" / package / "package.xml").is_file():
        return source / "src" / package
    looked.append(Path(source or "<no checkout>") / "src" / package)
    raise ConfigNotFound(f"package {package!r} is neither installed nor in this checkout; looked in {[str(p) for p in looked]}")


def resolve_resource(value: str) -> Path:
    """The file a parameter names (see the module docstring); ``ValueError`` quoting a malformed URL."""
    if value.startswith("package://"):
        package, _, rest = value[len("package://") :].partition("/")
        if not package or not rest:
            raise ValueError(f"a package URL is package://<package>/<path>, got {value!r}")
        return package_share(package) / rest
    if value.startswith("file://"):
        path = Path(value[len("file://") :])
        if not path.is_absolute():
            raise ValueError(f"a file URL names an absolute path (file:///...), got {value!r}")
        return path
    if "://" in value:
        raise ValueError(f"only package:// and file:// URLs name files here, got {value!r}")
    path = Path(value)
    return path if path.is_absolute() else config_root() / path
