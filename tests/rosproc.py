"""Start and stop ROS 2 node processes for tests: own process group, own ROS_DOMAIN_ID, clean SIGINT."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

__all__ = ["ros_env", "node_process"]


def ros_env(domain_id: int) -> dict[str, str]:
    """The full environment of this process with a private DDS domain on the loopback only."""
    env = dict(os.environ)  # the whole environment: the ROS wheels need LD_LIBRARY_PATH intact
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


@contextmanager
def node_process(args: Sequence[str], domain_id: int, *, timeout: float = 10.0, cwd: str | os.PathLike[str] | None = None) -> Iterator[subprocess.Popen[str]]:
    """Run ``python args...`` (in ``cwd``) as a node process; on exit send SIGINT to its group and reap it."""
    proc = subprocess.Popen(
        [sys.executable, *args],
        cwd=cwd,
        env=ros_env(domain_id),
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
