#!/usr/bin/env python3
"""What each node's imports cost in resident memory: the interpreter, then each library in turn, then the node module.

    python bench/bench_memory.py [--json PATH]

For each node a fresh interpreter imports the libraries the node uses (``LIBRARIES``), one at a time in the
order the node's own imports bring them, then the node's module, and reads its resident memory (``VmRSS``)
after each: the deltas say what numpy, OpenCV, rclpy, scipy's parts and numba (with llvmlite's LLVM) cost
before the node has done anything. Where the rest goes once the node works (the model, images, SIFT's
buffers, malloc arenas) ``bench/bench_graph.py`` reads from ``/proc/PID/smaps`` of the running graph
(``memory_map.py``); ``docs/performance.md`` puts the two together.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

NODES = {
    "sim": "saccade_sim.sim_node",
    "ptu_driver": "saccade_ptu_driver.ptu_driver_node",
    "learner": "saccade_learner.learner_node",
    "controller": "saccade_controller.controller_node",
}
LIBRARIES = ("numpy", "rclpy", "rclpy.node", "cv2", "scipy.special", "scipy.spatial", "scipy.optimize", "numba")
_PROBE = """
import sys
def rss():
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmRSS:")) / 1024
node, wanted = sys.argv[1], sys.argv[2:]
rows = [("interpreter", rss())]
import importlib
for name in wanted:
    importlib.import_module(name)
    rows.append((name, rss()))
importlib.import_module(node)
rows.append((node, rss()))
print(repr([r for r in rows] + [("imported", [m for m in wanted if m in sys.modules])]))
"""


def imports_of(module: str) -> list[str]:
    """The ``LIBRARIES`` that importing ``module`` brings, in a fresh interpreter."""
    code = f"import sys, {module}; print(repr([m for m in {LIBRARIES!r} if m in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return list(eval(out.stdout.strip().splitlines()[-1]))  # noqa: S307


def probe(module: str) -> list[tuple[str, float]]:
    """``(step, RSS MB after it)`` for the interpreter, each library the node imports, and the node's module."""
    libraries = imports_of(module)
    out = subprocess.run([sys.executable, "-c", _PROBE, module, *libraries], capture_output=True, text=True, check=True)
    rows = eval(out.stdout.strip().splitlines()[-1])  # noqa: S307
    return [(str(name), float(mb)) for name, mb in rows[:-1]]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", type=Path, help="write the figures here")
    a = p.parse_args(argv)
    figures: dict[str, dict[str, float]] = {}
    for node, module in NODES.items():
        rows = probe(module)
        deltas = {rows[0][0]: rows[0][1]} | {name: mb - rows[k][1] for k, (name, mb) in enumerate(rows[1:])}
        figures[node] = {"total_mb": rows[-1][1], **{f"{k}_mb": v for k, v in deltas.items()}}
        print(f"{node}: {rows[-1][1]:.0f} MB after its imports: " + ", ".join(f"{k} +{v:.0f}" for k, v in deltas.items()))
    if a.json is not None:
        a.json.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"figures written to {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
