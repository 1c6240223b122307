"""Two simulated heads in one ROS graph, in /head1 and /head2: both explore, train and centre, and nothing crosses.

Each head is the graph ``bringup --namespace headN`` starts (sim, ptu_driver, learner, controller), its
emulated PTU on the default pty link of its namespace (``pty_link``/``port`` ``auto``, under a private
``TMPDIR``), its data in its own work directory. The two heads are driven at once by two demo clients,
each in its head's namespace; meanwhile the graph is inspected: every node of a head publishes,
subscribes and serves inside its namespace only, both namespaces hold the same topics, and a
recorder started in /head1 with its default topics records /head1 alone. Afterwards each work
directory holds that head's files and nothing else.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from contextlib import ExitStack
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosclient import client_node, spin_until
from rosproc import ros_env
from tf2_msgs.msg import TFMessage

from saccade_bag.reader import BagReader
from saccade_bringup.graph import Graph, simulated_graph
from saccade_core.head import HeadLimits
from saccade_interfaces.msg import Saccade
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import explore
from saccade_model.matching import MatchOptions
from saccade_model.samples import SampleSet, SampleSetMetadata, SampleSetWriter
from saccade_sim.head import SimulatedHead

pytestmark = [pytest.mark.ros, pytest.mark.slow]

HEADS = ("head1", "head2")
PAN, TILT = (-40.0, 40.0), (-20.0, 20.0)  # a window of the unit that the seeded and the live saccades cover
SEEDED, SACCADES, REQUESTS = 20, 8, 4
# the ROS-wide topics every node may use: TF is one tree for the whole robot, each head's frames under its own prefix
# (checked below: every frame a head sends on them carries its prefix)
GLOBAL = {"/rosout", "/parameter_events", "/diagnostics", "/tf", "/tf_static"}


def _seed(path: Path, seed: int) -> None:
    """An earlier exploration of the head, made offline (its learner resumes it, as after a restart)."""
    head = SimulatedHead("bumblebee_ptu_d46", "lab", seed=seed)
    limits = HeadLimits(PAN[0], PAN[1], TILT[0], TILT[1], head.limits.resolution)
    with SampleSetWriter(path, SampleSetMetadata(rig="bumblebee_ptu_d46", scene="lab", seed=seed)) as writer:
        explore(head, SEEDED, ExplorationPlanner(limits, random_state=seed), writer=writer, match_options=MatchOptions(ratio=0.6))


def _crossings(node, namespace: str) -> list[str]:  # type: ignore[no-untyped-def]
    """Every name a node of ``namespace`` publishes, subscribes, serves or calls outside it (the ROS-wide topics aside)."""
    found = []
    for name, ns in node.get_node_names_and_namespaces():
        if ns != namespace:
            continue
        for kind, query in (
            ("publishes", node.get_publisher_names_and_types_by_node),
            ("subscribes", node.get_subscriber_names_and_types_by_node),
            ("serves", node.get_service_names_and_types_by_node),
            ("calls", node.get_client_names_and_types_by_node),
        ):
            found += [f"{ns}/{name} {kind} {topic}" for topic, _ in query(name, ns) if topic not in GLOBAL and not topic.startswith(f"{namespace}/")]
    return found


def test_two_heads_in_one_graph_explore_train_and_centre_and_nothing_crosses(tmp_path: Path, ros_domain_id: int) -> None:
    links = tmp_path / "tmp"
    links.mkdir()
    env = ros_env(ros_domain_id) | {"TMPDIR": str(links)}  # the default pty links of the namespaces lie here
    for k, head in enumerate(HEADS):
        (tmp_path / head).mkdir()
        _seed(tmp_path / head / "explore.samples", seed=11 + k)
    with ExitStack() as stack, client_node("two_heads_test", ros_domain_id) as (node, executor):
        graphs = {}
        for k, head in enumerate(HEADS):
            nodes = simulated_graph(
                tmp_path / head,
                namespace=head,
                pty_link="auto",
                image_link="triggered",
                pan_limits_deg=PAN,
                tilt_limits_deg=TILT,
                overrides={"sim": {"seed": k}},
            )
            graphs[head] = stack.enter_context(Graph(nodes, env=env, log_dir=tmp_path / "logs" / head))
        records: dict[str, list[Saccade]] = {head: [] for head in HEADS}
        for head in HEADS:
            node.create_subscription(Saccade, f"/{head}/saccades", records[head].append, 50)
        frames: set[tuple[str, str]] = set()  # (parent, child) of every transform on the shared TF topics
        tf_qos = {"/tf": QoSProfile(depth=100), "/tf_static": QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)}
        for topic, qos in tf_qos.items():
            node.create_subscription(TFMessage, topic, lambda m: frames.update((t.header.frame_id, t.child_frame_id) for t in m.transforms), qos)
        demos = {
            head: subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "saccade_bringup.demo",
                    "--no-graph",
                    "--namespace",
                    head,
                    "--saccades",
                    str(SACCADES),
                    "--centre",
                    str(REQUESTS),
                    "--workdir",
                    str(tmp_path / head),
                    "--timeout",
                    "90",
                    "--json",
                    str(tmp_path / f"{head}.json"),
                ],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                start_new_session=True,
            )
            for head in HEADS
        }
        try:
            exploring = lambda: all(len(r) >= 2 for r in records.values())
            assert spin_until(executor, exploring, 120.0), f"the heads did not start exploring; exited: {[g.failed() for g in graphs.values()]}"
            # each namespace's sim and driver met on its own link, and no head used the root namespace's
            assert sorted(p.name for p in links.iterdir() if p.name.startswith("saccade_ptu")) == ["saccade_ptu-head1", "saccade_ptu-head2"]
            presence = sorted(p.name for p in (links / "saccade_servers").iterdir())  # one per node with request servers
            assert presence == sorted(f"domain{ros_domain_id}~{h}~{n}.pid" for h in HEADS for n in ("controller", "learner", "ptu_driver")), presence
            crossings = [c for head in HEADS for c in _crossings(node, f"/{head}")]
            assert crossings == [], crossings
            topics = {head: {t[len(head) + 1 :] for t, _ in node.get_topic_names_and_types() if t.startswith(f"/{head}/")} for head in HEADS}
            assert topics["head1"] == topics["head2"] and {"/joint_states", "/ptu/limits", "/stereo/left/image_raw"} <= topics["head1"]
            assert {t for t, _ in node.get_topic_names_and_types()} - GLOBAL <= {f"/{h}{t}" for h in HEADS for t in topics[h]}
            recorder = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "saccade_bag.record_node",
                    "-o",
                    str(tmp_path / "head1" / "head1.mcap"),
                    "--duration",
                    "4",
                    "--discovery-period",
                    "0.2",
                    "--ros-args",
                    "-r",
                    "__ns:=/head1",
                ],
                env=env,
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert recorder.returncode == 0, recorder.stdout + recorder.stderr
            outputs = {}
            for head, demo in demos.items():
                while demo.poll() is None:
                    spin_until(executor, lambda: False, 0.5)  # keep the saccade records flowing in
                outputs[head] = demo.communicate()[0]
        finally:
            for demo in demos.values():
                if demo.poll() is None:
                    os.killpg(demo.pid, signal.SIGINT)
                    demo.wait(timeout=20)
        for head, demo in demos.items():
            assert demo.returncode == 0, f"{head}: {outputs[head][-3000:]}"
        assert not any(g.failed() for g in graphs.values()), [g.failed() for g in graphs.values()]
        spin_until(executor, lambda: False, 1.0)
    # one TF tree for the robot: every frame each head sends carries that head's prefix, and both heads' models are in it
    assert frames and all(a.split("/")[0] == b.split("/")[0] and a.split("/")[0] in HEADS for a, b in frames), sorted(frames)
    assert {a.split("/")[0] for a, _ in frames} == set(HEADS)

    for head in HEADS:
        result = json.loads((tmp_path / f"{head}.json").read_text())
        within = [r for r in result["requests"] if r["success"] and r["error_deg"] <= 0.6]
        print(
            f"{head}: {result['saccades_per_second']:.2f} saccades/s; {len(within)} of {len(result['requests'])} within 0.60 deg; "
            f"{[round(r['error_deg'], 3) for r in result['requests']]}"
        )
        assert len(result["requests"]) == REQUESTS and len(within) >= 0.9 * REQUESTS, result["requests"]
        kinds = [r.kind for r in records[head]]
        assert kinds.count(Saccade.KIND_EXPLORE) == SACCADES, kinds  # this head's saccades, not the other's
        assert SampleSet.load(tmp_path / head / "explore.samples").n_saccades == SEEDED + SACCADES
    # the recorder's default topics resolved in its namespace: /head1 only, the latched driver topics included
    recorded = set(BagReader(tmp_path / "head1" / "head1.mcap").topics)
    assert recorded and all(t.startswith("/head1/") for t in recorded) and "/head1/ptu/limits" in recorded, recorded
    # each head's files in its own work directory, nothing else there
    assert sorted(p.name for p in (tmp_path / "head1").iterdir()) == ["explore.samples", "forward.model", "head1.mcap"]
    assert sorted(p.name for p in (tmp_path / "head2").iterdir()) == ["explore.samples", "forward.model"]
    # no pty link left behind, and every node took its presence file with it when it stopped
    assert [p.name for p in links.iterdir()] == ["saccade_servers"] and list((links / "saccade_servers").iterdir()) == []
