"""Every way ``bringup`` and ``demo`` end stops the node processes they started (real processes, real DDS).

SIGINT, SIGTERM (what ``kill``, systemd's stop and ``timeout`` send) and SIGHUP (a closed terminal) to
the bringup process alone, not to its process group: the nodes, each in its own session, get no
signal but from bringup. An error inside bringup half-way through its start, and bringup SIGKILLed
(no clean-up at all: the kernel's parent-death signal stops each node). The same for ``demo``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosproc import ros_env

from saccade_bringup.graph import simulated_graph

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _node_pids(workdir: Path, exclude: int) -> list[int]:
    """Processes whose command line names ``workdir`` (every node of the graph does), but ``exclude``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == exclude:
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue  # gone meanwhile
        if str(workdir) in cmdline and " -m saccade_" in cmdline:
            found.append(int(entry.name))
    return found


def _gone(workdir: Path, exclude: int) -> None:
    """Every node gone within 20 s (those still there afterwards are killed, so a failure leaves no orphans)."""
    try:
        _wait_for(lambda: not _node_pids(workdir, exclude), 20.0, "every node gone")
    finally:
        for pid in _node_pids(workdir, exclude):
            os.kill(pid, signal.SIGKILL)


def _wait_for(done, timeout: float, what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, f"{what} not within {timeout} s"
        time.sleep(0.1)


def _all_ready(workdir: Path) -> bool:
    logs = {name: workdir / "logs" / f"{name}.log" for name in ("learner", "controller")}
    return all(log.is_file() and "ready" in log.read_text(errors="replace") for log in logs.values())


def _start(args: list[str], domain_id: int) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", *args], env=ros_env(domain_id), start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM", "SIGHUP", "SIGKILL", "error"])
def test_bringup_stops_its_nodes_however_it_ends(tmp_path: Path, ros_domain_id: int, how: str) -> None:
    workdir = tmp_path / "data"
    if how == "error":  # bringup cannot open the learner's log file: an error of its own after sim and ptu_driver started
        (workdir / "logs" / "learner.log").mkdir(parents=True)
    proc = _start(["saccade_bringup.bringup", "--workdir", str(workdir)], ros_domain_id)
    try:
        if how != "error":
            _wait_for(lambda: _all_ready(workdir), 90.0, "the learner and the controller ready")
            assert len(_node_pids(workdir, proc.pid)) == len(simulated_graph(workdir))  # every node of the graph
            os.kill(proc.pid, getattr(signal, how))  # bringup alone, as kill, systemd or timeout do
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            _gone(workdir, proc.pid)
    expected = {"SIGKILL": -signal.SIGKILL, "error": 1}.get(how, 0)
    assert proc.returncode == expected, out
    if how == "error":  # sim and ptu_driver had started, the learner not
        assert (workdir / "logs" / "sim.log").is_file() and (workdir / "logs" / "ptu_driver.log").is_file(), out
        assert "IsADirectoryError" in out, out
    elif how != "SIGKILL":
        assert f"{how} received; stopping the nodes" in out and "stopped ({" in out, out
    _gone(workdir, proc.pid)


def test_demo_stopped_by_sigterm_stops_its_graph(tmp_path: Path, ros_domain_id: int) -> None:
    workdir = tmp_path / "data"
    proc = _start(["saccade_bringup.demo", "--workdir", str(workdir), "--saccades", "500", "--centre", "0"], ros_domain_id)
    try:
        _wait_for(lambda: _all_ready(workdir), 90.0, "the learner and the controller ready")
        _wait_for(
            lambda: "appending" in (workdir / "logs" / "learner.log").read_text(errors="replace") or (workdir / "explore.samples").exists(),
            60.0,
            "the exploration under way",
        )
        os.kill(proc.pid, signal.SIGTERM)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 128 + signal.SIGTERM and "SIGTERM received; the graph is stopped" in out, out
    _gone(workdir, proc.pid)
