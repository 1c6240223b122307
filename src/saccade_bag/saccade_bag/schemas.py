"""ROS 2 message definitions (``ros2msg`` schemas) for MCAP, built from the installed ``.msg`` files.

An MCAP file of profile ``ros2`` carries, per message type, a schema of encoding ``ros2msg``: the
type's ``.msg`` text followed by the text of every message type it uses (recursively), each after a
separator line of 80 ``=`` and a ``MSG: <package>/<Type>`` line, exactly as rosbag2 writes it::

    std_msgs/Header header
    uint32 height
    ...
    ================================================================================
    MSG: std_msgs/Header
    builtin_interfaces/Time stamp
    string frame_id
    ================================================================================
    MSG: builtin_interfaces/Time
    int32 sec
    uint32 nanosec

The ``.msg`` files are looked up as ``<prefix>/share/<package>/msg/<Type>.msg`` for every prefix of
``AMENT_PREFIX_PATH`` (the venv holds the ROS wheels' packages, the colcon install space ours), in
order. Each type's RIHS01 type description hash (what ``ros2 bag record`` stores as
``topic_type_hash``) comes from the type description file rosidl installs beside it,
``share/<package>/msg/<Type>.json`` (:func:`installed_type_hash`), and from the graph as two
numbers (:func:`stringify_type_hash`). Pure: reads files only, imports no ROS.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

__all__ = [
    "PRIMITIVE_TYPES",
    "SEPARATOR",
    "SchemaError",
    "find_msg_file",
    "installed_type_hash",
    "message_definition",
    "normalise_type",
    "search_prefixes",
    "split_type",
    "stringify_type_hash",
]

SEPARATOR = "=" * 80
PRIMITIVE_TYPES = frozenset("bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split())
_TYPE_RE = re.compile(r"^(?P<pkg>[A-Za-z_][A-Za-z0-9_]*)/(?:(?P<kind>msg)/)?(?P<name>[A-Za-z_][A-Za-z0-9_]*)$")


class SchemaError(LookupError):
    """A message type's definition cannot be found or parsed (the message names the type and where it looked)."""


def split_type(type_name: str) -> tuple[str, str]:
    """``(package, Type)`` of ``"pkg/msg/Type"`` or ``"pkg/Type"``; ``SchemaError`` for anything else."""
    match = _TYPE_RE.match(type_name.strip())
    if match is None:
        raise SchemaError(f"not a ROS 2 message type name: {type_name!r} (expected 'package/msg/Type' or 'package/Type')")
    return match.group("pkg"), match.group("name")


def normalise_type(type_name: str) -> str:
    """``"pkg/msg/Type"`` for ``"pkg/msg/Type"`` or ``"pkg/Type"`` (the form ROS 2 graphs and rosbag2 use)."""
    package, name = split_type(type_name)
    return f"{package}/msg/{name}"


def search_prefixes(prefixes: Sequence[str | os.PathLike[str]] | None = None) -> tuple[Path, ...]:
    """The install prefixes to search: ``prefixes`` or, by default, ``AMENT_PREFIX_PATH`` (``os.pathsep``-separated)."""
    if prefixes is None:
        prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return tuple(Path(p) for p in prefixes)


def find_msg_file(type_name: str, prefixes: Sequence[str | os.PathLike[str]] | None = None) -> Path:
    """Path of the installed ``.msg`` file of ``type_name``; ``SchemaError`` naming the places searched."""
    package, name = split_type(type_name)
    roots = search_prefixes(prefixes)
    for root in roots:
        candidate = root / "share" / package / "msg" / f"{name}.msg"
        if candidate.is_file():
            return candidate
    where = ", ".join(str(r / "share" / package / "msg") for r in roots) or "nowhere (AMENT_PREFIX_PATH is empty)"
    raise SchemaError(f"no message definition for {normalise_type(type_name)!r}: {name}.msg not found in {where}")


def _field_types(text: str, package: str) -> list[str]:
    """Non-primitive field types (``pkg/Type``) used by a ``.msg`` text, in order of appearance."""
    used: list[str] = []
    for raw_line in text.splitlines():
        line = raw_line.strip()
        if not line or line.startswith("#"):
            continue
        token = line.split()[0]
        base = re.sub(r"\[[^\]]*\]$", "", token)  # arrays: T[], T[N], T[<=N]
        base = re.sub(r"<=\d+$", "", base)  # bounded strings: string<=N
        if base in PRIMITIVE_TYPES:
            continue  # also every constant: constants are primitive-typed
        if base == "Header":
            base = "std_msgs/Header"  # ROS 1 shorthand some .msg files still use
        elif "/" not in base:
            base = f"{package}/{base}"  # a type of the same package
        pkg, name = split_type(base)
        used.append(f"{pkg}/{name}")
    return used


@lru_cache(maxsize=256)
def _definition(type_name: str, prefixes: tuple[Path, ...]) -> str:
    package, name = split_type(type_name)
    main_text = find_msg_file(type_name, prefixes).read_text(encoding="utf-8")
    order: list[str] = []
    texts: dict[str, str] = {}
    stack = list(reversed(_field_types(main_text, package)))
    while stack:  # depth first, each dependency once, in order of first use
        dep = stack.pop()
        if dep in texts or dep == f"{package}/{name}":
            continue
        dep_pkg, _ = split_type(dep)
        try:
            texts[dep] = find_msg_file(dep, prefixes).read_text(encoding="utf-8")
        except SchemaError as err:
            raise SchemaError(f"definition of {normalise_type(type_name)!r} is incomplete: {err}") from err
        order.append(dep)
        stack.extend(reversed(_field_types(texts[dep], dep_pkg)))
    parts = [main_text.rstrip("\n")]
    for dep in order:
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{texts[dep].rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


def message_definition(type_name: str, prefixes: Sequence[str | os.PathLike[str]] | None = None) -> str:
    """The ``ros2msg`` schema text of ``type_name`` (``"pkg/msg/Type"`` or ``"pkg/Type"``) with its dependencies.

    Raises :class:`SchemaError` when the type or one of its dependencies has no installed ``.msg``
    file (for example an action's internal ``*_FeedbackMessage`` types, which exist only as IDL).
    """
    return _definition(f"{split_type(type_name)[0]}/{split_type(type_name)[1]}", search_prefixes(prefixes))


def stringify_type_hash(version: int, value: bytes) -> str:
    """``RIHS01_<64 hex digits>`` for a version-1 hash of 32 bytes (as ``rosidl_stringify_type_hash``); ``""`` for version 0
    (unset) and for versions this code does not know (as rosbag2's recorder writes them)."""
    if version != 1 or len(value) != 32:
        return ""
    return f"RIHS01_{bytes(value).hex()}"


def installed_type_hash(type_name: str, prefixes: Sequence[str | os.PathLike[str]] | None = None) -> str:
    """The RIHS01 hash of ``type_name`` from its installed type description (``share/<pkg>/msg/<Type>.json``, the
    first prefix that has one); ``""`` when no prefix has that file (rosidl before Iron wrote none)."""
    package, name = split_type(type_name)
    full = normalise_type(type_name)
    for root in search_prefixes(prefixes):
        path = root / "share" / package / "msg" / f"{name}.json"
        if not path.is_file():
            continue
        try:
            hashes = json.loads(path.read_text(encoding="utf-8")).get("type_hashes", [])
        except (OSError, ValueError, AttributeError) as err:
            raise SchemaError(f"type description {path} of {full!r} cannot be read: {err}") from err
        found = [h.get("hash_string", "") for h in hashes if isinstance(h, dict) and h.get("type_name") == full]
        if not found or not str(found[0]).startswith("RIHS01_"):
            raise SchemaError(f"type description {path} holds no RIHS01 hash for {full!r}")
        return str(found[0])
    return ""
