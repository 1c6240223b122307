"""Any PTU driver: a stand-in of flir_ptu's shape (10 Hz joint_states, positions and commanded speeds, no ptu/limits,
ptu/moving or ptu/arrived), pan as the unit's and inverted, over real DDS with the simulator's PTU on a real pty.

The learner takes the range from its parameters, the controller from a URDF file; both learn the step from the
positions and judge the settling from them. Each explores, trains and centres random features from home; the
simulator's ground truth shows the driver's pan really is the unit's negated when inverted.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import pytest
from rclpy.action import ActionClient
from rosclient import client_node, spin_until
from rosproc import ros_env
from sensor_msgs.msg import JointState

from saccade_bringup.graph import Graph
from saccade_interfaces.action import Explore
from saccade_interfaces.srv import CenterFeature, Train
from saccade_model.samples import SampleSet
from saccade_ros.joint_states_ros import joint_state_command
from saccade_sim.rig import load_rig

pytestmark = [pytest.mark.ros, pytest.mark.slow]

NODES = Path(__file__).resolve().parents[1] / "nodes"
sys.path.insert(0, str(NODES))  # the stand-in driver's module, tests/nodes/flir_standin.py
from flir_standin import standin_graph  # noqa: E402

SACCADES, TRIALS = 20, 5
ASSUMED = "no ptu/limits from the PTU driver within"


def _urdf(path: Path, pan: tuple[float, float], tilt: tuple[float, float]) -> Path:
    joints = "".join(
        f'<joint name="ptu_{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/>'
        f'<limit lower="{math.radians(lo)}" upper="{math.radians(hi)}" velocity="1.0" effort="30"/></joint>'
        for name, parent, child, (lo, hi) in (("pan", "base", "pan_link", pan), ("tilt", "pan_link", "tilt_link", tilt))
    )
    path.write_text(f'<robot name="head"><link name="base"/><link name="pan_link"/><link name="tilt_link"/>{joints}</robot>')
    return path


def _call(executor, client, request, timeout=300.0):  # type: ignore[no-untyped-def]
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout), "no answer"
    return future.result()


# The driver's pan counts against the unit's (a mirrored mounting): every step a driver that publishes only
# joint_states takes (no ptu/limits, no move reports, 10 Hz), and the learner must learn the pan's sign besides.
@pytest.mark.parametrize("invert_pan", [True], ids=["pan inverted"])
def test_explore_and_centre_through_a_driver_that_publishes_only_joint_states(tmp_path: Path, ros_domain_id: int, invert_pan: bool) -> None:
    ptu = load_rig("bumblebee_ptu_d46").ptu
    pan, tilt = (ptu.pan_min_deg, ptu.pan_max_deg), (ptu.tilt_min_deg, ptu.tilt_max_deg)
    overrides = {
        "sim": {"publish_ground_truth": True},
        "learner": {"pan_limits_deg": list(pan), "tilt_limits_deg": list(tilt)},
        "controller": {"urdf_path": str(_urdf(tmp_path / "head.urdf", pan, tilt)), "pick_radius_px": 40.0},
    }
    env = ros_env(ros_domain_id)
    env["PYTHONPATH"] = f"{NODES}{os.pathsep}{env.get('PYTHONPATH', '')}"
    graph = Graph(standin_graph(tmp_path, invert_pan=invert_pan, overrides=overrides), env=env, log_dir=tmp_path / "logs")
    with graph, client_node("third_party_test", ros_domain_id) as (node, executor):
        states: list[JointState] = []
        truth: list[JointState] = []
        node.create_subscription(JointState, "joint_states", states.append, 10)
        node.create_subscription(JointState, "sim/ground_truth_joint_states", truth.append, 10)
        cmd = node.create_publisher(JointState, "ptu/cmd", 1)
        explore = ActionClient(node, Explore, "learner/explore")
        train, centre = node.create_client(Train, "learner/train"), node.create_client(CenterFeature, "controller/center_feature")
        ready = lambda: explore.server_is_ready() and train.service_is_ready() and centre.service_is_ready() and states
        assert spin_until(executor, ready, 60.0), f"graph did not come up; exited: {graph.failed()}"
        for topic in ("ptu/limits", "ptu/moving", "ptu/arrived"):  # the driver's shape: none of ours
            assert node.get_publishers_info_by_topic(topic) == [], topic

        send = explore.send_goal_async(Explore.Goal(saccades=SACCADES))
        assert spin_until(executor, send.done, 30.0) and send.result().accepted
        done = send.result().get_result_async()
        assert spin_until(executor, done.done, 400.0), f"exploration did not finish; exited: {graph.failed()}"
        result = done.result().result
        assert result.success and result.saccades_done == SACCADES, result.message
        samples = SampleSet.load(result.dataset)
        assert min(r.n_samples for r in samples.records) > 20
        # every capture after the head had settled where it was sent: within the truncation to a whole step
        step = ptu.resolution_deg
        assert all(abs(r.end[0] - r.target[0]) <= 2 * step and abs(r.end[1] - r.target[1]) <= 2 * step for r in samples.records)
        # the driver's pan is the unit's, negated when inverted (the simulator's ground truth, the head at rest)
        executor.spin_once(timeout_sec=0.5)
        assert states[-1].position[0] == pytest.approx((-1 if invert_pan else 1) * truth[-1].position[0], abs=math.radians(step))

        trained = _call(executor, train, Train.Request(prototypes=8000))
        assert trained.success, trained.message
        errors = []
        for _ in range(TRIALS):
            cmd.publish(joint_state_command(0.0, 0.0))  # from home, as the paper's trials
            home = lambda: states and max(abs(v) for v in states[-1].position) < 1e-3
            assert spin_until(executor, home, 20.0), states[-1].position
            time.sleep(0.3)
            res = _call(executor, centre, CenterFeature.Request(random_feature=True))
            errors.append(res.achieved_error_deg if res.success else math.inf)
        within = sum(e <= 0.6 for e in errors)
        assert within >= TRIALS - 1, errors

    logs = {name: (tmp_path / "logs" / f"{name}.log").read_text() for name in ("learner", "controller")}
    for name, origin in (
        ("learner", "from the parameters pan_limits_deg/tilt_limits_deg"),
        ("controller", f"from the URDF's joint limits (urdf_path {tmp_path / 'head.urdf'})"),
    ):
        lines = [line for line in logs[name].splitlines() if ASSUMED in line]
        assert len(lines) == 1, (name, lines)
        assert f"using pan [{pan[0]:g}, {pan[1]:g}] deg, tilt [{tilt[0]:g}, {tilt[1]:g}] deg {origin}" in lines[0], lines[0]
        assert "settling judged from joint_states alone" in lines[0], lines[0]
        assert "PTU step learned from the joint_states positions" in logs[name], name
