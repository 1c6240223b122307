"""A camera that goes blank during an exploration (a lens cap: uniform grey mono8 on one side, all-zero yuv422 on the
other), over real DDS: the saccades that yield nothing are reported, not recorded, and a run of them stops the run.
The stand-in cameras keep the simulator's stamps: this test is about blank frames, not the pairing of restamped
halves (``test_any_camera``)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest
from rclpy.action import ActionClient
from rosclient import client_node, spin_until
from rosproc import ros_env

from saccade_bringup.graph import Graph, NodeSpec, simulated_graph
from saccade_interfaces.action import Explore
from saccade_interfaces.msg import Saccade
from saccade_model.samples import SampleSet

pytestmark = [pytest.mark.ros, pytest.mark.slow]
HERE = Path(__file__).resolve().parent


def test_blank_frames_are_no_saccades_and_a_run_of_them_stops_the_exploration(tmp_path: Path, ros_domain_id: int) -> None:
    cap = tmp_path / "lens_cap"
    nodes = []
    for spec in simulated_graph(tmp_path):
        if spec.name == "controller":
            continue
        if spec.name == "sim":  # the simulator's cameras go to the stand-ins
            spec = NodeSpec(
                spec.name, spec.module, spec.params_file, spec.overrides, {f"stereo/{s}/image_raw": f"sim/{s}/image_raw" for s in ("left", "right")}
            )
        nodes.append(spec)
    for side, encoding in (("left", "mono8"), ("right", "yuv422")):
        nodes.append(
            NodeSpec(
                f"camera_{side}",
                "camera_standin",
                None,
                {"side": side, "cover_file": str(cap), "cover_encoding": encoding, "restamp": False},
                {"__node": f"camera_{side}"},
            )
        )
    env = ros_env(ros_domain_id)
    env["PYTHONPATH"] = f"{HERE}{os.pathsep}{env.get('PYTHONPATH', '')}"
    with Graph(nodes, env=env, log_dir=tmp_path / "logs") as graph, client_node("covered_test", ros_domain_id) as (node, executor):
        messages: list[Saccade] = []
        node.create_subscription(Saccade, "saccades", messages.append, 50)
        explore = ActionClient(node, Explore, "learner/explore")
        assert spin_until(executor, explore.server_is_ready, 60.0), f"graph did not come up; exited: {graph.failed()}"
        feedback: list[Any] = []

        def on_feedback(msg: Any) -> None:
            feedback.append(msg.feedback)
            if msg.feedback.saccades_done >= 3:
                cap.touch()  # the lens is capped after the third saccade

        send = explore.send_goal_async(Explore.Goal(saccades=40), feedback_callback=on_feedback)
        assert spin_until(executor, send.done, 30.0) and send.result().accepted
        done = send.result().get_result_async()
        assert spin_until(executor, done.done, 240.0), f"exploration did not finish; exited: {graph.failed()}"
        spin_until(executor, lambda: False, 0.5)  # the last Saccade messages
        result = done.result().result
    assert not result.success and "the last 5 saccades yielded no motion vectors" in result.message, result.message
    assert "no image features in the view" in result.message and "camera covered or blind" in result.message
    assert result.saccades_empty >= 5 and 3 <= result.saccades_done < 40, (result.saccades_done, result.saccades_empty)
    assert feedback[-1].saccades_empty == result.saccades_empty and feedback[-1].saccades_done == result.saccades_done
    samples = SampleSet.load(result.dataset)
    assert samples.n_saccades == result.saccades_done and min(r.n_samples for r in samples.records) > 20  # none recorded empty
    blank = [m for m in messages if not m.success]
    assert len(blank) == result.saccades_empty and all("no motion vectors, not recorded" in m.message for m in blank)
    assert all(not m.motion_vectors for m in blank) and all(m.motion_vectors for m in messages if m.success)
