"""A spinning node hands its free heap pages back (the soak's one-off +55 MB steps of the controller)."""

from __future__ import annotations

import subprocess
import sys

_BURST = """
import threading
import numpy as np
from saccade_ros.node import malloc_thread_heaps, release_free_memory

def rss_mb():
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmRSS:")) / 1024

def burst():  # many mid-sized temporaries in other threads' arenas, as SIFT and matching make
    for _ in range(20):
        blocks = [np.ones(2000) for _ in range(2000)]
        keep.append(np.ones(8))  # a small survivor after each burst pins the heap's top
        del blocks

keep = []
threads = [threading.Thread(target=burst) for _ in range(6)]
[t.start() for t in threads]; [t.join() for t in threads]
before = rss_mb()
assert release_free_memory() is True
print(malloc_thread_heaps(), before, rss_mb())
"""


def test_release_free_memory_returns_the_freed_pages_of_thread_arenas() -> None:
    out = subprocess.run([sys.executable, "-c", _BURST], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    heaps, before, after = out.stdout.split()
    assert int(heaps) >= 1, "the burst must have used thread arenas, or the check below proves nothing"
    assert float(before) - float(after) > 20.0, f"resident {before} MB before the trim, {after} MB after"


_SOON = """
import os, signal, threading, time
import numpy as np
from rclpy.node import Node
from saccade_ros.node import TRIM_PERIOD_S, release_memory_soon, spin_node

def rss_mb():
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmRSS:")) / 1024

keep = []

def burst():
    for _ in range(20):
        blocks = [np.ones(2000) for _ in range(2000)]
        keep.append(np.ones(8))
        del blocks

class Bursty(Node):
    def __init__(self):
        super().__init__("bursty")
        self.asked = None
        self.create_timer(0.2, self.tick)

    def tick(self):
        if self.asked is None:  # a request's temporaries, then the node says it is done with them
            threads = [threading.Thread(target=burst) for _ in range(6)]
            [t.start() for t in threads]; [t.join() for t in threads]
            self.before = rss_mb()
            release_memory_soon(0.1)
            self.asked = time.monotonic()
        elif time.monotonic() - self.asked > 1.0:
            assert TRIM_PERIOD_S > 10  # only the request for it can have trimmed by now
            print(self.before, rss_mb(), flush=True)
            self.asked = float("inf")
            os.kill(os.getpid(), signal.SIGINT)

raise SystemExit(spin_node(Bursty, "bursty", threads=2))
"""


def test_a_node_that_asks_gets_its_free_memory_released_soon(ros_domain_id: int) -> None:
    import os

    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    out = subprocess.run([sys.executable, "-c", _SOON], capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    before, after = out.stdout.strip().splitlines()[-1].split()  # the node's own log lines come first
    assert float(before) - float(after) > 20.0, f"resident {before} MB after the burst, {after} MB a second after asking"


_COMPILER = """
import re
from numba import njit
from saccade_ros.node import release_library_pages

def llvm_rss_mb():
    total, inside = 0, False
    for line in open("/proc/self/smaps"):
        if re.match(r"^[0-9a-f]+-[0-9a-f]+ ", line):
            inside = "libllvmlite" in line
        elif inside and line.startswith("Rss:"):
            total += int(line.split()[1])
    return total / 1024

@njit
def twice(x):
    return 2.0 * x + 1.0

assert twice(3.0) == 7.0
before = llvm_rss_mb()
released = release_library_pages()
after = llvm_rss_mb()

@njit
def thrice(x):  # LLVM compiles again: its pages come back from the page cache
    return 3.0 * x

assert thrice(2.0) == 6.0 and twice(1.0) == 3.0
print(before, released / 1024, after, llvm_rss_mb())
"""


def test_the_compilers_pages_leave_the_resident_set_and_come_back_when_it_compiles_again() -> None:
    out = subprocess.run([sys.executable, "-c", _COMPILER], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    before, released, after, again = (float(v) for v in out.stdout.split())
    assert before > 20.0 and released > 0.5 * before and after < 0.5 * before, (before, released, after)
    assert again > after  # compiling used LLVM's code again
