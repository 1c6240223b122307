"""Shared fixtures of the test suite."""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest


@pytest.fixture
def ros_domain_id() -> int:
    """A ROS_DOMAIN_ID of this test's own, so parallel runs and other sessions do not cross-talk."""
    # Domains 0..101 are safe with the default port mapping; avoid 0 (the default everybody uses).
    return random.Random(os.getpid() ^ id(object())).randint(10, 100)


@pytest.fixture(scope="session")
def experiment_data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The quick reports' ``--data`` folder, shared: ``experiments/forward_model.py --quick`` and ``experiments/centring.py
    --quick`` make the same DS1 and train the same model on it (cached there by their contents), as a user running
    both reports with one ``--data`` gets; only the first report to run makes them."""
    return tmp_path_factory.mktemp("experiment_data")
