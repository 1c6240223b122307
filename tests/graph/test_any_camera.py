"""Any camera driver: two independent publisher processes, each stamping its own rgb8 frames in another clock."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from rclpy.action import ActionClient
from rosclient import client_node, spin_until
from rosproc import ros_env

from saccade_bringup.graph import Graph, NodeSpec, simulated_graph
from saccade_interfaces.action import Explore
from saccade_interfaces.msg import HeadLimits, Saccade
from saccade_interfaces.srv import CenterFeature, Train
from saccade_model.samples import SampleSet

pytestmark = [pytest.mark.ros, pytest.mark.slow]

HERE = Path(__file__).resolve().parent
CLOCK_OFFSET_S = -1000.0  # the cameras' clock runs 1000 s behind the nodes'
SACCADES = 24  # enough to train a model across the unit's whole range that centres a random feature


def _call(executor, client, request, timeout=120.0):  # type: ignore[no-untyped-def]
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout), "no answer"
    return future.result()


def test_explore_and_centre_with_separately_stamped_colour_cameras_and_the_units_limits(tmp_path: Path, ros_domain_id: int) -> None:
    nodes = []
    # the stand-ins are free-running cameras: the sim streams (and answers the nodes' triggers at once)
    for spec in simulated_graph(tmp_path, overrides={"controller": {"pick_radius_px": 40.0}}, image_link="stream_triggered"):
        if spec.name == "sim":  # the simulator's cameras go to the stand-ins, not to the learner
            spec = NodeSpec(
                spec.name, spec.module, spec.params_file, spec.overrides, {f"stereo/{s}/image_raw": f"sim/{s}/image_raw" for s in ("left", "right")}
            )
        nodes.append(spec)
    for side in ("left", "right"):
        nodes.append(NodeSpec(f"camera_{side}", "camera_standin", None, {"side": side, "clock_offset_s": CLOCK_OFFSET_S}, {"__node": f"camera_{side}"}))
    env = ros_env(ros_domain_id)
    env["PYTHONPATH"] = f"{HERE}{os.pathsep}{env.get('PYTHONPATH', '')}"
    graph = Graph(nodes, env=env, log_dir=tmp_path / "logs")
    with graph, client_node("any_camera_test", ros_domain_id) as (node, executor):
        limits: list[HeadLimits] = []
        from rclpy.qos import DurabilityPolicy, QoSProfile

        node.create_subscription(HeadLimits, "ptu/limits", limits.append, QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        records: list[Saccade] = []
        node.create_subscription(Saccade, "saccades", records.append, 50)
        explore = ActionClient(node, Explore, "learner/explore")
        train = node.create_client(Train, "learner/train")
        centre = node.create_client(CenterFeature, "controller/center_feature")
        ready = lambda: explore.server_is_ready() and train.service_is_ready() and centre.service_is_ready() and limits
        assert spin_until(executor, ready, 60.0), f"graph did not come up; exited: {graph.failed()}"
        # the driver's latched limits are the unit's (the rig's PTU-D46-17.5: +-90 pan, -47..31 tilt, 0.0129 deg steps)
        lim = limits[-1]
        assert (round(lim.pan_max * 57.29578, 1), round(lim.tilt_min * 57.29578, 1)) == (90.0, -47.0)
        assert lim.pan_resolution == pytest.approx(0.0129 / 57.29578, rel=1e-3)

        send = explore.send_goal_async(Explore.Goal(saccades=SACCADES))
        assert spin_until(executor, send.done, 30.0) and send.result().accepted
        done = send.result().get_result_async()
        assert spin_until(executor, done.done, 200.0), f"exploration did not finish; exited: {graph.failed()}"
        result = done.result().result
        assert result.success and result.saccades_done == SACCADES, result.message
        samples = SampleSet.load(result.dataset)
        # every saccade paired a left and a right image stamped apart, decoded rgb8, and matched features
        assert samples.n_saccades == SACCADES and min(r.n_samples for r in samples.records) > 20
        # the captures waited for pairs exposed after each move although the stamps lie 1000 s in the past
        assert all(abs(r.end[0] - r.target[0]) < 0.05 and abs(r.end[1] - r.target[1]) < 0.05 for r in samples.records)

        trained = _call(executor, train, Train.Request(prototypes=4000))
        assert trained.success, trained.message
        res = _call(executor, centre, CenterFeature.Request(random_feature=True))
        assert res.status in (CenterFeature.Response.STATUS_CENTRED, CenterFeature.Response.STATUS_NOT_CENTRED), res.message
        assert res.saccades and res.saccades[0].redetected, res.message
