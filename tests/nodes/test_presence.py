"""A node offers its request servers at once unless a predecessor of its name died without a goodbye
(``saccade_ros.request_servers_ros``): a first start and a start after a clean stop wait for no lease, a start after
SIGKILL waits for the dead one's lease, over real DDS with the learner node."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from rosclient import client_node, spin_until
from rosproc import ros_env

from saccade_bringup.graph import Graph, NodeSpec, config_dir
from saccade_interfaces.srv import Train
from saccade_ros.request_servers_ros import presence_path

pytestmark = pytest.mark.ros


def test_servers_wait_for_a_lease_only_after_a_predecessor_died_without_a_goodbye(tmp_path: Path, ros_domain_id: int) -> None:
    temp = tmp_path / "tmp"
    temp.mkdir()
    env = ros_env(ros_domain_id) | {"TMPDIR": str(temp)}
    learner = NodeSpec("learner", "saccade_learner.learner_node", config_dir() / "learner.yaml", {"dataset": str(tmp_path / "explore.samples")})
    log = tmp_path / "logs" / "learner.log"
    presence = temp / "saccade_servers" / f"domain{ros_domain_id}~learner.pid"  # the node's TMPDIR, its domain and name
    assert presence_path("/learner", str(ros_domain_id)).name == presence.name
    with Graph([learner], env=env, log_dir=tmp_path / "logs") as graph, client_node("presence_test", ros_domain_id) as (node, executor):
        train = node.create_client(Train, "learner/train")

        def started(readies: int) -> str:
            assert spin_until(executor, lambda: log.read_text().count("ready:") > readies and train.service_is_ready(), 60.0), graph.failed()
            return log.read_text()

        text = started(0)
        assert "offering" not in text, text  # a first start
        assert presence.read_text().strip() == str(graph.processes["learner"].pid)
        graph.restart("learner", sig=signal.SIGINT)  # a clean stop: the file goes with its process
        text = started(1)
        assert "offering" not in text, text
        assert presence.read_text().strip() == str(graph.processes["learner"].pid)
        graph.restart("learner")  # SIGKILL: the file stays behind, the next one waits for the dead one's lease
        text = started(2)
        waited = [line for line in text.splitlines() if "offering learner/explore, learner/train in" in line]
        assert len(waited) == 1 and f"({presence} was left behind)" in waited[0], waited
        pid = graph.processes["learner"].pid
    assert graph.processes["learner"].returncode == 0 and not presence.exists(), pid  # stopped cleanly at the end
