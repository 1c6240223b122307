"""A node process caps glibc's malloc arenas (the soak's one-off +55 MB steps), unless the user set MALLOC_ARENA_MAX."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

_THREADS = """
import threading, numpy as np
from saccade_ros.node import limit_malloc_arenas, malloc_thread_heaps
limited = {limit}
if limited:
    assert limit_malloc_arenas() is True
before = malloc_thread_heaps()
barrier = threading.Barrier(8)
def churn():
    barrier.wait()
    for _ in range(300):
        blocks = [np.ones(64) for _ in range(500)]
threads = [threading.Thread(target=churn) for _ in range(8)]
[t.start() for t in threads]; [t.join() for t in threads]
print(before, malloc_thread_heaps())
"""


def _heaps(limit: bool, env: dict[str, str]) -> tuple[int, int]:
    out = subprocess.run([sys.executable, "-c", _THREADS.format(limit=limit)], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    before, after = (int(x) for x in out.stdout.split())
    return before, after


def test_the_cap_keeps_eight_busy_threads_off_new_arenas() -> None:
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_ARENA_MAX"}
    free_before, free_after = _heaps(False, env)
    capped_before, capped_after = _heaps(True, env)
    assert free_after > free_before, "the check itself must see new arenas when nothing caps them"
    assert capped_after <= max(capped_before, 2), (capped_before, capped_after)


def test_the_users_malloc_arena_max_is_left_alone() -> None:
    from saccade_ros.node import limit_malloc_arenas

    os.environ["MALLOC_ARENA_MAX"] = "8"
    try:
        assert limit_malloc_arenas() is False
    finally:
        del os.environ["MALLOC_ARENA_MAX"]
    with pytest.raises(ValueError, match="got 0"):
        limit_malloc_arenas(0)
