"""The graph across two hosts: sim + ptu_driver on a "robot", learner + controller on a "workstation".

Two network namespaces joined by a veth pair shaped to 100 Mbit/s (``tests/netns.py``), DDS over UDP only:
the workstation explores, trains and centres over the link, driven by the demo client on the workstation.
"""

from __future__ import annotations

import json
import subprocess
import sys
from contextlib import ExitStack
from pathlib import Path

import pytest
from netns import Unavailable, dds_env, two_hosts
from rosproc import ros_env

from saccade_bringup.graph import Graph, NodeSpec, simulated_graph

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ON_ROBOT = ("sim", "ptu_driver")


def test_explore_train_centre_across_a_100_mbit_link(tmp_path: Path, ros_domain_id: int) -> None:
    with ExitStack() as stack:
        try:
            hosts = stack.enter_context(two_hosts("100mbit"))  # removed again when the test ends, also on failure
        except Unavailable as why:
            pytest.skip(f"two hosts cannot be made here: {why}")
        nodes = [
            NodeSpec(s.name, s.module, s.params_file, s.overrides, s.remaps, hosts.prefix("robot" if s.name in ON_ROBOT else "workstation"))
            for s in simulated_graph(tmp_path)
        ]
        env = dds_env(ros_env(ros_domain_id))
        with Graph(nodes, env=env, log_dir=tmp_path / "logs") as graph:
            out = tmp_path / "demo.json"
            demo = subprocess.run(
                [
                    *hosts.prefix("workstation"),
                    sys.executable,
                    "-m",
                    "saccade_bringup.demo",
                    "--no-graph",
                    "--saccades",
                    "25",
                    "--centre",
                    "3",
                    "--workdir",
                    str(tmp_path),
                    "--timeout",
                    "60",
                    "--json",
                    str(out),
                ],
                env=env,
                capture_output=True,
                text=True,
                timeout=400,
            )
            assert demo.returncode == 0, f"{demo.stdout[-2000:]}\n{demo.stderr[-2000:]}\nexited: {graph.failed()}"
            assert not graph.failed(), graph.failed()
    result = json.loads(out.read_text())
    assert "completed 25 saccades" in result["explore_message"], result["explore_message"]
    assert result["saccades_per_second"] > 0.5  # the one-host rate is about 1.2 /s
    statuses = [r["status"] for r in result["requests"]]
    assert len(statuses) == 3 and statuses.count("CENTRED") >= 2, result["requests"]
    assert not any(hosts.robot in line or hosts.workstation in line for line in _namespaces())  # nothing left behind


def _namespaces() -> list[str]:
    return subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=False).stdout.splitlines()
