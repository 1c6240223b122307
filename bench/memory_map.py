"""Where a process's resident memory goes: ``/proc/PID/smaps`` summed by what each mapping holds.

``breakdown(pid)`` returns MB per category (the sum is the process's RSS), and ``totals(pid)`` the
RSS, PSS (pages shared with other processes counted by their share), and the private, anonymous and
file-backed parts. Categories, by the mapping's path:

* ``llvm``: llvmlite's LLVM library (numba's compiler); ``opencv``, ``numpy``, ``scipy``, ``sklearn``: those
  packages' modules and their bundled libraries; ``ros``: rclpy, rcl, Fast DDS, message packages
  (``ros_*`` wheels, the colcon install space); ``python``: the interpreter and its standard extension
  modules; ``other libraries``: every other file mapping;
* ``heap``: the main malloc arena (``[heap]``); ``anonymous``: the rest of the unnamed memory: glibc's
  thread arenas (64 MB reservations), numpy arrays above malloc's mmap threshold, Python's object
  arenas, thread stacks, numba's compiled code; ``stack``: the main thread's stack.

A measurement tool for the benchmarks (Linux only).
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

__all__ = ["CATEGORIES", "breakdown", "category", "totals"]

CATEGORIES = ("llvm", "opencv", "numpy", "scipy", "sklearn", "ros", "python", "other libraries", "heap", "anonymous", "stack")
_HEADER = re.compile(r"^[0-9a-f]+-[0-9a-f]+ ")
_PACKAGES = (
    ("llvmlite", "llvm"),
    ("numba", "llvm"),
    ("cv2", "opencv"),
    ("opencv_python", "opencv"),
    ("numpy", "numpy"),
    ("scipy", "scipy"),
    ("sklearn", "sklearn"),
    ("scikit_learn", "sklearn"),
    ("rclpy", "ros"),
    ("ros_", "ros"),
    ("rosidl", "ros"),
    ("rmw", "ros"),
    ("rcl", "ros"),
    ("fastrtps", "ros"),
    ("fastcdr", "ros"),
    ("_msgs", "ros"),
    ("saccade_interfaces", "ros"),
)


def category(path: str) -> str:
    """The category of a mapping named ``path`` (``""`` for an unnamed one)."""
    if not path.startswith("/"):
        return {"[heap]": "heap", "[stack]": "stack"}.get(path, "anonymous")
    tail = path.split("site-packages/", 1)[-1] if "site-packages/" in path else path
    for key, name in _PACKAGES:
        if key in tail:
            return name
    if "/install/" in path:  # the colcon install space: our interface packages' type support
        return "ros"
    if "libpython" in path or "lib-dynload" in path or "/python3" in path:
        return "python"
    return "other libraries"


def _mappings(pid: int | str) -> list[tuple[str, dict[str, int]]]:
    out: list[tuple[str, dict[str, int]]] = []
    for line in Path(f"/proc/{pid}/smaps").read_text().splitlines():
        if _HEADER.match(line):
            parts = line.split(None, 5)
            out.append((parts[5].strip() if len(parts) > 5 else "", {}))
        elif out and line.endswith(" kB"):
            key, value = line.split(":", 1)
            out[-1][1][key] = int(value.split()[0])
    return out


def breakdown(pid: int | str) -> dict[str, float]:
    """Resident MB of process ``pid`` per category (``CATEGORIES`` order; zero ones left out)."""
    sums: Counter[str] = Counter()
    for path, fields in _mappings(pid):
        sums[category(path)] += fields.get("Rss", 0)
    return {name: sums[name] / 1024.0 for name in CATEGORIES if sums[name]}


def totals(pid: int | str) -> dict[str, float]:
    """``rss``, ``pss``, ``private`` (clean + dirty), ``anonymous`` and ``file`` (RSS minus anonymous) MB."""
    fields: Counter[str] = Counter()
    for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines()[1:]:
        key, value = line.split(":", 1)
        fields[key] = int(value.split()[0])
    mb = {k: v / 1024.0 for k, v in fields.items()}
    return {
        "rss": mb["Rss"],
        "pss": mb["Pss"],
        "private": mb["Private_Clean"] + mb["Private_Dirty"],
        "anonymous": mb["Anonymous"],
        "file": mb["Rss"] - mb["Anonymous"],
    }
