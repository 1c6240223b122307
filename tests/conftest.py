"""Shared fixtures of the test suite."""

from __future__ import annotations

import os
import random

import pytest


@pytest.fixture
def ros_domain_id() -> int:
    """A ROS_DOMAIN_ID of this test's own, so parallel runs and other sessions do not cross-talk."""
    # Domains 0..101 are safe with the default port mapping; avoid 0 (the default everybody uses).
    return random.Random(os.getpid() ^ id(object())).randint(10, 100)
