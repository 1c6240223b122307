"""Paths that arrive over the network (a goal's or a request's ``dataset``) stay inside the node's data directory.

A caller on the DDS domain must not reach the file system beyond what the operator gave the node:
:func:`request_path` resolves a requested path (relative to the data directory, or absolute inside
it; symbolic links resolved) and refuses anything outside with :class:`PathRefused`. For reading,
the path must name a regular file (no device such as ``/dev/zero``, no FIFO that would block, no
directory) of at most ``max_bytes``. Messages name the path and the rule, never the file's contents.
Pure: no ROS.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["PathRefused", "request_path"]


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
