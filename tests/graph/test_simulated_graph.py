"""The whole simulated graph over real DDS: sim, ptu_driver, learner and controller as separate processes."""

from __future__ import annotations

import concurrent.futures
import math
import statistics
import time
from pathlib import Path

import pytest
from rclpy.action import ActionClient
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosclient import client_node, spin_until
from rosproc import ros_env
from sensor_msgs.msg import JointState

from saccade_bringup.graph import Graph, simulated_graph
from saccade_core.head import HeadLimits
from saccade_interfaces.action import Explore
from saccade_interfaces.msg import Saccade
from saccade_interfaces.srv import CenterFeature, Train
from saccade_learner.exploration import ExplorationPlanner
from saccade_learner.explorer import explore
from saccade_model.matching import MatchOptions
from saccade_model.samples import SampleSet, SampleSetMetadata, SampleSetWriter
from saccade_sim.head import SimulatedHead

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _call(node, executor, client, request, timeout=120.0):  # type: ignore[no-untyped-def]
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout), "no answer"
    return future.result()


PAN, TILT = (-40.0, 40.0), (-20.0, 20.0)  # a window of the unit that 300 saccades cover densely
SEEDED = 40  # explored offline before the graph starts (the learner resumes them); the graph explores LIVE more
LIVE = 15


def _seed_sample_set(path: Path, n_saccades: int) -> None:
    """An earlier exploration of the same head, made offline (the learner resumes it, as after a restart); written
    beside ``path`` and moved there when complete."""
    head = SimulatedHead("bumblebee_ptu_d46", "lab", seed=11)
    limits = HeadLimits(PAN[0], PAN[1], TILT[0], TILT[1], head.limits.resolution)
    partial = path.with_name(f".{path.name}.partial")
    with SampleSetWriter(partial, SampleSetMetadata(rig="bumblebee_ptu_d46", scene="lab", seed=0)) as writer:
        explore(head, n_saccades, ExplorationPlanner(limits, random_state=11), writer=writer, match_options=MatchOptions(ratio=0.6))
    partial.replace(path)


def test_explore_train_centre_over_dds(tmp_path: Path, ros_domain_id: int) -> None:
    # the earlier exploration is made while the nodes start (the learner reads the set when a goal comes)
    seeding = concurrent.futures.ThreadPoolExecutor(1).submit(_seed_sample_set, tmp_path / "explore.samples", SEEDED)
    # the test names pixels, not features: accept the stereo correspondence nearest to each
    nodes = simulated_graph(tmp_path, pan_limits_deg=PAN, tilt_limits_deg=TILT, overrides={"controller": {"pick_radius_px": 40.0}})
    graph = Graph(nodes, env=ros_env(ros_domain_id), log_dir=tmp_path / "logs")
    with graph, client_node("graph_test", ros_domain_id) as (node, executor):
        records: list[Saccade] = []
        node.create_subscription(Saccade, "saccades", records.append, 50)
        explore = ActionClient(node, Explore, "learner/explore")
        train = node.create_client(Train, "learner/train")
        centre = node.create_client(CenterFeature, "controller/center_feature")
        ready = lambda: explore.server_is_ready() and train.service_is_ready() and centre.service_is_ready()
        assert spin_until(executor, ready, 60.0), f"graph did not come up; exited: {graph.failed()}"

        # bad requests first: no model yet -> a clear refusal, and the node keeps running
        res = _call(node, executor, centre, CenterFeature.Request(random_feature=True))
        assert not res.success and "no model" in res.message

        seeding.result(timeout=120.0)
        feedback: list[Explore.Feedback] = []
        send = explore.send_goal_async(Explore.Goal(saccades=LIVE), feedback_callback=lambda m: feedback.append(m.feedback))
        assert spin_until(executor, send.done, 30.0)
        handle = send.result()
        assert handle.accepted
        result_future = handle.get_result_async()
        assert spin_until(executor, result_future.done, 300.0), f"exploration did not finish; exited: {graph.failed()}"
        result = result_future.result().result
        assert result.success and result.saccades_done == LIVE, result.message
        assert [f.saccades_done for f in feedback][-1] == LIVE and feedback[-1].samples == result.samples
        assert SampleSet.load(result.dataset).n_saccades == SEEDED + LIVE  # resumed: every saccade on disk
        assert spin_until(executor, lambda: len(records) >= LIVE, 10.0)
        assert all(r.kind == Saccade.KIND_EXPLORE and len(r.motion_vectors) > 20 for r in records[:LIVE])
        ns = lambda t: t.sec * 1_000_000_000 + t.nanosec
        # header.stamp is when the move was commanded: after the pair before it, before the pair after it
        assert all(ns(r.start_stamp) <= ns(r.header.stamp) < ns(r.end_stamp) for r in records[:LIVE])

        trained = _call(node, executor, train, Train.Request(prototypes=16000))
        assert trained.success and Path(trained.model_path).is_file(), trained.message
        # held-out saccades (not trained on) are predicted to about a pixel: the model generalises
        assert math.isfinite(trained.train_rms) and 0.0 < trained.heldout_rms < 1.5, trained.message

        # a pixel outside the image: refused with the value in the message
        bad = CenterFeature.Request()
        bad.left_pixel.x, bad.left_pixel.y = 900.0, 100.0
        res = _call(node, executor, centre, bad)
        assert not res.success and "900" in res.message

        home = node.create_publisher(JointState, "ptu/cmd", 1)
        states: list[JointState] = []
        node.create_subscription(JointState, "joint_states", states.append, 10)

        def go_home() -> None:
            home.publish(JointState(name=["ptu_pan", "ptu_tilt"], position=[0.0, 0.0]))
            settled = lambda: bool(states) and max(abs(v) for v in states[-1].position) < 1e-3 and states.clear() is None
            assert spin_until(executor, settled, 20.0), "the head did not return home"
            spin_until(executor, lambda: len(states) >= 3, 2.0)  # a few samples: it stays there

        # the same features for both planners: pixels 130-220 px off the centre, seen from home, where the
        # lens distortion and the offset principal points make an ideal pinhole's saccade miss by 10-20 px
        pixels = [
            (500.0, 150.0),
            (490.0, 330.0),
            (130.0, 240.0),
            (510.0, 240.0),
            (200.0, 120.0),
            (440.0, 370.0),
            (180.0, 360.0),
            (460.0, 110.0),
            (160.0, 180.0),
            (480.0, 290.0),
        ]

        messages: list[str] = []

        def trials(n: int) -> list[CenterFeature.Response]:
            answers = []
            for x, y in pixels[:n]:
                go_home()
                request = CenterFeature.Request()
                request.left_pixel.x, request.left_pixel.y = x, y
                answers.append(_call(node, executor, centre, request))
                messages.append(f"({x:.0f}, {y:.0f}): {answers[-1].message}")
            return answers

        def first(r: CenterFeature.Response) -> float:
            return float(r.saccades[0].achieved_error) if r.saccades and r.saccades[0].redetected else math.inf

        random_trial = _call(node, executor, centre, CenterFeature.Request(random_feature=True))
        assert random_trial.message, "a random-feature request gets an answer"
        learned = trials(len(pixels))
        params = AsyncParameterClient(node, "controller")
        assert params.wait_for_services(10.0)
        done = params.set_parameters([Parameter("planner", value="geometric")])
        assert spin_until(executor, done.done, 10.0) and done.result().results[0].successful
        geometric = trials(4)  # enough to show the parameter took effect and the pinhole misses
        print(
            f"graph centring of {len(pixels)} off-centre features: learned {[first(r) for r in learned]} first, "
            f"geometric {[first(r) for r in geometric]} first",
            *messages,
            sep="\n",
        )
        # the response says which correspondence it took for the pixel named, and how far from it that lies
        for (x, y), r in zip(pixels, learned):
            if r.status != CenterFeature.Response.STATUS_REFUSED:
                taken = (r.target_left_pixel.x, r.target_left_pixel.y)
                assert r.target_offset_px == pytest.approx(math.hypot(taken[0] - x, taken[1] - y), abs=1e-3)
                assert r.target_offset_px <= 40.0 and "from the request" in r.message  # pick_radius_px
        assert random_trial.status == CenterFeature.Response.STATUS_REFUSED or (
            math.isnan(random_trial.target_offset_px) and 0.0 <= random_trial.target_left_pixel.x <= 639.0
        )
        # the closed loop: every saccade listed, each starting where the last one ended; success within 0.60 deg
        for r in learned + geometric:
            if r.saccades:
                assert all(a.reached_pan == b.start_pan and a.reached_tilt == b.start_tilt for a, b in zip(r.saccades, r.saccades[1:]))
                assert r.achieved_error == pytest.approx(r.saccades[-1].achieved_error, nan_ok=True)
            if r.success:
                assert r.status == CenterFeature.Response.STATUS_CENTRED and r.achieved_error_deg <= 0.6
        centred = [r for r in learned if r.success]
        assert len(centred) >= 8, [r.message for r in learned]
        assert statistics.median(r.achieved_error_deg for r in centred) < 0.2
        assert any(r.saccades for r in geometric)  # the planner parameter took effect
        # the learned model's first saccade lands closer than the pinhole's, so it needs fewer corrections
        assert statistics.median(first(r) for r in learned) < statistics.median(first(r) for r in geometric)
        assert statistics.fmean(len(r.saccades) for r in learned) <= statistics.fmean(len(r.saccades) for r in geometric)
        centre_records = [r for r in records if r.kind == Saccade.KIND_CENTER]
        assert len(centre_records) >= len(pixels) and any(math.isfinite(r.achieved_error) for r in centre_records)
        assert not graph.failed(), graph.failed()

        # Ctrl-C in the middle of an exploration (SIGINT to every process group, as bringup and a terminal
        # send it): every node stops cleanly within 2 s, the saccades made are kept
        progress: list[Explore.Feedback] = []
        send = explore.send_goal_async(Explore.Goal(saccades=30), feedback_callback=lambda m: progress.append(m.feedback))
        assert spin_until(executor, lambda: len(progress) >= 2, 30.0), "the second exploration did not start"
        stopping = time.monotonic()
        codes = graph.stop(timeout=10.0)
        took = time.monotonic() - stopping
        assert codes == dict.fromkeys(codes, 0) and took < 2.0, (codes, f"{took:.2f} s")
        assert SampleSet.load(result.dataset).n_saccades >= SEEDED + LIVE + progress[-1].saccades_done
