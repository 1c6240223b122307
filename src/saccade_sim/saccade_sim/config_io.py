"""Reading and validating the rig and scene YAML files.

Every accessor names the offending key by its dotted path (``cameras.left.fx``) and quotes the
value it got, so a bad file gives an error a person can act on.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from saccade_core.config_paths import ConfigNotFound, config_root
from saccade_core.validation import finite_number, integer, number_in_range, positive_number, reraised_as

__all__ = [
    "ConfigError",
    "config_root",
    "get_bool",
    "get_float",
    "get_int",
    "get_mapping",
    "get_str",
    "get_vector",
    "load_yaml_mapping",
    "reject_unknown",
    "resolve_config",
]

_MISSING = object()


class ConfigError(ValueError):
    """A rig or scene description is malformed; the message names the key and the value."""


def resolve_config(name_or_path: str | Path, kind: str) -> Path:
    """A YAML path from an existing path or a bare name looked up in ``config/<kind>/<name>.yaml``."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise ConfigError(f"{kind[:-1]} file {str(path)!r} does not exist")
        return path
    try:
        root = config_root()
    except ConfigNotFound as error:
        raise ConfigError(f"{kind[:-1]} {str(name_or_path)!r} is no file, and {error}") from error
    candidate = root / kind / f"{name_or_path}.yaml"
    if not candidate.is_file():
        known = sorted(p.stem for p in (root / kind).glob("*.yaml"))
        raise ConfigError(f"unknown {kind[:-1]} {str(name_or_path)!r}; known: {known}")
    return candidate


def load_yaml_mapping(path: Path) -> dict[str, Any]:
    """Parse a YAML file whose top level must be a mapping."""
    try:
        with open(path, encoding="utf-8") as stream:
            data = yaml.safe_load(stream)
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: not valid YAML: {error}") from error
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return data


def _key(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _fetch(data: Mapping[str, Any], key: str, prefix: str, default: Any) -> Any:
    if key in data:
        return data[key]
    if default is _MISSING:
        raise ConfigError(f"missing key {_key(prefix, key)!r}")
    return default


def get_mapping(data: Mapping[str, Any], key: str, prefix: str = "", default: Any = _MISSING) -> dict[str, Any]:
    """``data[key]`` as a mapping."""
    value = _fetch(data, key, prefix, default)
    if not isinstance(value, dict):
        raise ConfigError(f"key {_key(prefix, key)!r}: expected a mapping, got {value!r}")
    return value


def _as_float(value: Any, where: str) -> float:
    with reraised_as(ConfigError):
        return finite_number(f"key {where!r}", value)


def get_float(
    data: Mapping[str, Any],
    key: str,
    prefix: str = "",
    default: Any = _MISSING,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    strict_minimum: bool = False,
) -> float:
    """``data[key]`` as a finite float within ``[minimum, maximum]`` (``(minimum, ...`` if strict)."""
    where = _key(prefix, key)
    low, high = -math.inf if minimum is None else minimum, math.inf if maximum is None else maximum
    with reraised_as(ConfigError):
        return number_in_range(f"key {where!r}", _fetch(data, key, prefix, default), low, high, low_open=strict_minimum)


def get_int(data: Mapping[str, Any], key: str, prefix: str = "", default: Any = _MISSING, *, minimum: int | None = None) -> int:
    """``data[key]`` as an int (not a bool), at least ``minimum``."""
    where = _key(prefix, key)
    value = _fetch(data, key, prefix, default)
    with reraised_as(ConfigError):
        return integer(f"key {where!r}", value, minimum, floats=False)


def get_bool(data: Mapping[str, Any], key: str, prefix: str = "", default: Any = _MISSING) -> bool:
    """``data[key]`` as a bool."""
    value = _fetch(data, key, prefix, default)
    if not isinstance(value, bool):
        raise ConfigError(f"key {_key(prefix, key)!r}: expected true or false, got {value!r}")
    return value


def get_str(data: Mapping[str, Any], key: str, prefix: str = "", default: Any = _MISSING, *, choices: tuple[str, ...] | None = None) -> str:
    """``data[key]`` as a string, one of ``choices`` when given."""
    where = _key(prefix, key)
    value = _fetch(data, key, prefix, default)
    if not isinstance(value, str):
        raise ConfigError(f"key {where!r}: expected a string, got {value!r}")
    if choices is not None and value not in choices:
        raise ConfigError(f"key {where!r}: must be one of {list(choices)}, got {value!r}")
    return value


def get_vector(data: Mapping[str, Any], key: str, length: int, prefix: str = "", default: Any = _MISSING, *, positive: bool = False) -> tuple[float, ...]:
    """``data[key]`` as a tuple of ``length`` finite floats (all > 0 if ``positive``)."""
    where = _key(prefix, key)
    value = _fetch(data, key, prefix, default)
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise ConfigError(f"key {where!r}: expected a list of {length} numbers, got {value!r}")
    check = positive_number if positive else finite_number
    with reraised_as(ConfigError):
        return tuple(check(f"key '{where}[{index}]'", item) for index, item in enumerate(value))


def reject_unknown(data: Mapping[str, Any], allowed: tuple[str, ...], prefix: str = "") -> None:
    """Raise for any key of ``data`` not in ``allowed`` (typos must not pass silently)."""
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        names = [_key(prefix, str(key)) for key in unknown]
        raise ConfigError(f"unknown key(s) {names}; allowed here: {sorted(allowed)}")
