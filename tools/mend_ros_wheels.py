"""Mend the CMake files exported by the ``ros-jazzy-*`` wheels.

The wheels were built on a machine whose interpreter lived under ``/opt/python/cpXY-cpXY``; their
exported ``*.cmake`` files still name that machine's Python include directory and NumPy include
directory, so ``colcon build`` of an interface package fails with::

    Imported target "std_msgs::std_msgs__rosidl_generator_py" includes non-existent path
    "/opt/python/cp311-cp311/include/python3.11"

This script rewrites those two paths, in every ``$VIRTUAL_ENV/share/**/*.cmake``, to this
interpreter's include directory and to ``numpy.get_include()``. It is idempotent: a second run
finds nothing to change. Usage: ``python tools/mend_ros_wheels.py [PREFIX]`` (default: sys.prefix).
"""

from __future__ import annotations

import pathlib
import re
import sys
import sysconfig

import numpy

__all__ = ["mend"]

_NUMPY_RE = re.compile(r"/opt/python/cp\d+-cp\d+t?/lib/python[\d.]+t?/site-packages/numpy/_core/include")
_PYINC_RE = re.compile(r"/opt/python/cp\d+-cp\d+t?/include/python[\d.]+t?")


def mend(prefix: pathlib.Path) -> int:
    """Rewrite the foreign paths below ``prefix/share``; return the number of files changed."""
    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed = 0
    for path in (prefix / "share").rglob("*.cmake"):
        text = path.read_text(encoding="utf-8")
        if "/opt/python/cp" not in text:
            continue
        new = _NUMPY_RE.sub(np_include, text)
        new = _PYINC_RE.sub(py_include, new)
        if new != text:
            path.write_text(new, encoding="utf-8")
            changed += 1
    return changed


if __name__ == "__main__":
    root = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(sys.prefix)
    n = mend(root)
    print(f"mend_ros_wheels: {n} CMake file(s) rewritten under {root / 'share'}")
