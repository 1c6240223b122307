"""Shared fixtures of the test suite."""

from __future__ import annotations

import itertools
import os
import random

import pytest

_NEXT_DOMAIN = itertools.count(random.Random(os.getpid()).randrange(1000))  # another session on the machine starts elsewhere


@pytest.fixture
def ros_domain_id() -> int:
    """A ROS_DOMAIN_ID of this test's own, so parallel runs and other sessions do not cross-talk.

    Domains 10..100 (safe with the default port mapping; 0 is everybody's default) are split between the
    pytest-xdist workers, so that two tests running at once never share one; a worker's successive tests take
    successive domains of its share, so that a slow-dying peer of the last test is on another."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw")
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    share = 91 // max(workers, 1)
    index = int(worker) if worker.isdigit() else 0
    return 10 + index * share + next(_NEXT_DOMAIN) % share
