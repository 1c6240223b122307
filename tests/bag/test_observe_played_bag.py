"""The learner node learning live from a bag being played: the samples of learning from the same bag offline."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
from bagutil import SAMPLE_BAG
from rclpy.action import ActionClient
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosclient import client_node, spin_until
from rosproc import node_process

from saccade_interfaces.action import Explore
from saccade_interfaces.msg import Saccade
from saccade_learner.bag_learning import learn_from_bag
from saccade_model.samples import SampleSet

pytestmark = [pytest.mark.ros, pytest.mark.slow]

LEARNER = [
    "-m",
    "saccade_learner.learner_node",
    "--ros-args",
    "-p",
    "observe:=true",
    "-p",
    "ratio:=0.6",
    "-p",
    "observe_left_topic:=/stereo/left/image_raw/compressed",
    "-p",
    "observe_right_topic:=/stereo/right/image_raw/compressed",
]
PLAY = ["-m", "saccade_bag.play_node", str(SAMPLE_BAG), "--wait-for-subscribers", "4", "--delay", "1.0"]


def test_learner_observing_a_played_bag_appends_the_saccades_learn_from_bag_finds(tmp_path: pathlib.Path, ros_domain_id: int) -> None:
    dataset = tmp_path / "observed.samples"
    offline = learn_from_bag(SAMPLE_BAG, segmentation="joint_states")
    assert offline.n_saccades == 6
    with client_node("observe_test", ros_domain_id) as (node, executor):
        records: list[Saccade] = []
        node.create_subscription(Saccade, "/saccades", lambda m: records.append(m) if m.message.startswith("observed") else None, 20)
        with node_process([*LEARNER, "-p", f"dataset:={dataset}"], ros_domain_id) as learner:
            params = AsyncParameterClient(node, "learner")
            assert params.wait_for_services(30.0), "learner did not come up"
            with node_process(PLAY, ros_domain_id) as player:
                assert spin_until(executor, lambda: player.poll() is not None, 60.0), "the bag did not finish playing"
                assert player.returncode == 0, player.stdout.read() if player.stdout else ""
            # each saccade is final once a later stereo pair came: 5 while the bag plays, the 6th when the stream ends
            assert spin_until(executor, lambda: len(records) >= 5, 20.0), len(records)
            assert len(records) == 5
            explore = ActionClient(node, Explore, "learner/explore")
            assert explore.wait_for_server(10.0)
            send = explore.send_goal_async(Explore.Goal(saccades=3))
            assert spin_until(executor, send.done, 10.0) and not send.result().accepted  # observing: no exploring meanwhile
            done = params.set_parameters([Parameter("observe", value=False)])
            assert spin_until(executor, done.done, 30.0) and done.result().results[0].successful
            assert spin_until(executor, lambda: len(records) == 6, 10.0), len(records)
            assert learner.poll() is None, "the learner keeps running"
    live = SampleSet.load(dataset)
    assert live.n_saccades == offline.n_saccades == 6
    for got, want in zip(live.records, offline.samples.records, strict=True):
        np.testing.assert_array_equal(got.start, want.start)
        np.testing.assert_array_equal(got.end, want.end)
        np.testing.assert_array_equal(got.target, want.target)
        assert got.stamp == pytest.approx(want.stamp, abs=1e-6)
        np.testing.assert_array_equal(got.points, want.points)
    assert [len(r.motion_vectors) for r in records] == [r.n_samples for r in live.records]
