"""Paths that arrive over the network (a goal's or a request's ``dataset``) stay inside the node's data directory.

A caller on the DDS domain must not reach the file system beyond what the operator gave the node:
:func:`request_path` resolves a requested path (relative to the data directory, or absolute inside
it; symbolic links resolved) and refuses anything outside with :class:`PathRefused`. For reading,
the path must name a regular file (no device such as ``/dev/zero``, no FIFO that would block, no
directory) of at most ``max_bytes``. A file a request writes to (:func:`writable_path`) must moreover
lie in the data directory itself or in a directory inside it that exists already (a request creates
no directory), carry the caller's file-name suffix (``.samples``: a sample set's), not be hidden, and
be none of the node's own files (``reserved``: the model file and its previous generation). Messages
name the path and the rule, never the file's contents. Pure: no ROS.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable
from pathlib import Path

__all__ = ["PathRefused", "request_path", "writable_path"]


class PathRefused(ValueError):
    """A requested path outside the data directory, or not a regular file of bounded size."""


def request_path(root: str | os.PathLike[str], requested: str, *, read: bool, max_bytes: int | None = None) -> Path:
    """The absolute path ``requested`` names inside the data directory ``root``.

    ``read=True``: it must exist as a regular file of at most ``max_bytes`` (``FileNotFoundError``
    when it does not exist). ``read=False`` (to create or append): its parent must lie inside
    ``root`` (missing directories inside it may be created by the caller); an existing path must be
    a regular file.
    """
    base = Path(root).expanduser().resolve()
    text = str(requested)
    if "\x00" in text:
        raise PathRefused(f"{text!r}: a path must not contain NUL bytes")
    path = (base / Path(text).expanduser()).resolve()  # an absolute request replaces base; links resolved
    if path != base and base not in path.parents:
        raise PathRefused(f"{text!r} lies outside the data directory {str(base)!r}; name a file inside it")
    try:
        info = path.stat()
    except FileNotFoundError:
        if read:
            raise
        return path
    if not stat.S_ISREG(info.st_mode):
        kind = "a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file (a device, FIFO or socket)"
        raise PathRefused(f"{str(path)!r} is {kind}; a sample set is a regular file")
    if read and max_bytes is not None and info.st_size > max_bytes:
        raise PathRefused(f"{str(path)!r} holds {info.st_size} bytes, more than the {max_bytes} allowed")
    return path


def writable_path(root: str | os.PathLike[str], requested: str, *, suffix: str, reserved: Iterable[str | os.PathLike[str]] = ()) -> Path:
    """The absolute path of a file a request may create or append to inside the data directory ``root``.

    :func:`request_path` (``read=False``), and: its directory exists (``root`` or one inside it), its
    name ends with ``suffix`` and does not start with a dot, and it is none of ``reserved`` (after
    resolving links). Raises :class:`PathRefused` naming the rule.
    """
    path = request_path(root, requested, read=False)
    text = str(requested)
    if not path.parent.is_dir():
        raise PathRefused(
            f"{text!r} names a directory that does not exist inside the data directory; a request creates "
            "no directories: name a file in the data directory or in a directory that exists in it"
        )
    if path in {Path(p).expanduser().resolve() for p in reserved}:
        raise PathRefused(f"{text!r} is one of the node's own files ({path.name}); name another file")
    if not path.name.endswith(suffix) or path.name.startswith(".") or path.name == suffix:
        raise PathRefused(f"{text!r}: the file name must end with {suffix!r} and not start with a dot")
    return path
