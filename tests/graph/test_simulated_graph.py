"""The whole simulated graph over real DDS: sim, ptu_driver, learner and controller as separate processes."""

from __future__ import annotations

import math
import statistics
from pathlib import Path

import pytest
from rclpy.action import ActionClient
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from saccade_bringup.graph import Graph, simulated_graph
from saccade_interfaces.action import Explore
from saccade_interfaces.msg import Saccade
from saccade_interfaces.srv import CenterFeature, Train
from saccade_learner.samples import SampleSet

from rosclient import client_node, spin_until
from rosproc import ros_env

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _call(node, executor, client, request, timeout=120.0):  # type: ignore[no-untyped-def]
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout), "no answer"
    return future.result()


def test_explore_train_centre_beats_the_geometric_baseline(tmp_path: Path, ros_domain_id: int) -> None:
    # 30 saccades cover a +-40 x +-20 deg window densely enough to learn it (the whole unit needs ~300)
    nodes = simulated_graph(tmp_path, pan_limits_deg=(-40.0, 40.0), tilt_limits_deg=(-20.0, 20.0))
    graph = Graph(nodes, env=ros_env(ros_domain_id), log_dir=tmp_path / "logs")
    with graph, client_node("graph_test", ros_domain_id) as (node, executor):
        records: list[Saccade] = []
        node.create_subscription(Saccade, "saccades", records.append, 50)
        explore = ActionClient(node, Explore, "learner/explore")
        train = node.create_client(Train, "learner/train")
        centre = node.create_client(CenterFeature, "controller/center_feature")
        ready = lambda: explore.server_is_ready() and train.service_is_ready() and centre.service_is_ready()  # noqa: E731
        assert spin_until(executor, ready, 60.0), f"graph did not come up; exited: {graph.failed()}"

        # bad requests first: no model yet -> a clear refusal, and the node keeps running
        res = _call(node, executor, centre, CenterFeature.Request(random_feature=True))
        assert not res.success and "no model" in res.message

        feedback: list[Explore.Feedback] = []
        send = explore.send_goal_async(Explore.Goal(saccades=30), feedback_callback=lambda m: feedback.append(m.feedback))
        assert spin_until(executor, send.done, 30.0)
        handle = send.result()
        assert handle.accepted
        result_future = handle.get_result_async()
        assert spin_until(executor, result_future.done, 300.0), f"exploration did not finish; exited: {graph.failed()}"
        result = result_future.result().result
        assert result.success and result.saccades_done == 30, result.message
        assert [f.saccades_done for f in feedback][-1] == 30 and feedback[-1].samples == result.samples
        assert SampleSet.load(result.dataset).n_saccades == 30  # every saccade on disk
        assert spin_until(executor, lambda: len(records) >= 30, 10.0)
        assert all(r.kind == Saccade.KIND_EXPLORE and len(r.motion_vectors) > 20 for r in records[:30])

        trained = _call(node, executor, train, Train.Request(prototypes=16000))
        assert trained.success and Path(trained.model_path).is_file(), trained.message
        assert math.isfinite(trained.heldout_rms) and trained.train_rms < trained.heldout_rms, trained.message

        # a pixel outside the image: refused with the value in the message
        bad = CenterFeature.Request()
        bad.left_pixel.x, bad.left_pixel.y = 900.0, 100.0
        res = _call(node, executor, centre, bad)
        assert not res.success and "900" in res.message

        def trials(n: int) -> list[float]:
            errors = []
            for _ in range(n):
                r = _call(node, executor, centre, CenterFeature.Request(random_feature=True))
                errors.append(r.achieved_error if r.success else math.inf)
            return errors

        learned = trials(5)
        params = AsyncParameterClient(node, "controller")
        assert params.wait_for_services(10.0)
        done = params.set_parameters([Parameter("planner", value="geometric")])
        assert spin_until(executor, done.done, 10.0) and done.result().results[0].successful
        geometric = trials(5)
        assert sum(math.isfinite(e) for e in learned) >= 3, learned
        assert statistics.median(learned) < statistics.median(geometric), (learned, geometric)
        centred = [r for r in records if r.kind == Saccade.KIND_CENTER]
        assert len(centred) >= 8 and any(math.isfinite(r.achieved_error) for r in centred)
        assert not graph.failed(), graph.failed()
