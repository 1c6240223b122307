"""The learner node's files, over real DDS: what a goal may name, and a damaged sample set on disk.

An explore goal from the network names a file in the data directory (or in a directory that exists
in it) ending in ``.samples``; never a new directory, the model's files, a file that is no sample set,
or a sample set another writer is appending to. Each refusal is the goal's result, names the rule and
quotes no file's contents. A sample set whose last record's length field is damaged trains on every
saccade, and the answer says what was found.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from node_helpers import call
from rclpy.action import ActionClient
from rosclient import client_node, spin_until
from rosproc import node_process

from saccade_interfaces.action import Explore
from saccade_interfaces.srv import Train
from saccade_model.samples import RepairedRecordWarning, SaccadeRecord, SampleSet, SampleSetMetadata, SampleSetWriter

pytestmark = pytest.mark.ros


def test_explore_goals_name_only_sample_sets_of_their_own_in_the_data_directory(tmp_path: Path, ros_domain_id: int) -> None:
    data = tmp_path / "data"
    data.mkdir()
    (data / "forward.model").write_bytes(b"a model")
    (data / "notes.samples").write_text("root:x:0:0:root:/root:/bin/bash\n")
    args = ["-m", "saccade_learner.learner_node", "--ros-args", "-p", f"dataset:={data / 'explore.samples'}", "-p", f"model_path:={data / 'forward.model'}"]
    refusals = [
        ("new/deeper/run.samples", "a request creates no directories"),
        ("forward.model", "one of the node's own files"),
        ("forward.model.previous", "one of the node's own files"),
        ("run.txt", "must end with '.samples'"),
        (".hidden.samples", "not start with a dot"),
        ("notes.samples", "not a sample-set file"),
        ("busy.samples", "another writer is appending"),
        ("../outside.samples", "outside the data directory"),
    ]
    with (
        SampleSetWriter(data / "busy.samples", SampleSetMetadata()),
        node_process(args, ros_domain_id),
        client_node("explore_paths", ros_domain_id) as (node, executor),
    ):
        explore = ActionClient(node, Explore, "learner/explore")
        assert spin_until(executor, explore.server_is_ready, 60.0), "learner/explore did not come up"
        for dataset, words in refusals:
            sent = explore.send_goal_async(Explore.Goal(saccades=1, dataset=dataset))
            assert spin_until(executor, sent.done, 30.0), dataset
            handle = sent.result()
            assert handle.accepted, dataset
            answer = handle.get_result_async()
            assert spin_until(executor, answer.done, 30.0), dataset
            result = answer.result().result
            assert not result.success and result.message.startswith("refused:") and words in result.message, (dataset, result.message)
            assert "root:x" not in result.message
    assert sorted(p.name for p in data.iterdir()) == ["busy.samples", "forward.model", "notes.samples"]  # nothing made
    assert (data / "forward.model").read_bytes() == b"a model" and not (tmp_path / "outside.samples").exists()


def test_a_damaged_length_field_of_the_last_record_costs_no_saccade_in_training(tmp_path: Path, ros_domain_id: int) -> None:
    rng = np.random.default_rng(4)
    dataset = tmp_path / "explore.samples"
    with SampleSetWriter(dataset, SampleSetMetadata()) as writer:
        for _ in range(10):  # the scene shifts 20 px per degree the head turns
            start, end = rng.uniform(-20, 20, 2), rng.uniform(-20, 20, 2)
            before = rng.uniform(-300, 300, (30, 4))
            last = dataset.stat().st_size  # where this record starts
            writer.append(SaccadeRecord(start=start, end=end, points=np.hstack([before, before + np.tile((end - start) * 20.0, 2)])))
    data = bytearray(dataset.read_bytes())
    data[last + 5] ^= 0x40  # a flipped bit in the last record's length field
    dataset.write_bytes(bytes(data))
    args = ["-m", "saccade_learner.learner_node", "--ros-args", "-p", f"dataset:={dataset}", "-p", f"model_path:={tmp_path / 'm.model'}"]
    with node_process(args, ros_domain_id), client_node("train_damaged", ros_domain_id) as (node, executor):
        answer = call(node, executor, Train, "learner/train", Train.Request(prototypes=50), timeout=120.0)
    assert answer.success, answer.message
    assert "270 motion vectors of 9 saccades" in answer.message and "on 1 held-out saccades" in answer.message, answer.message
    assert f"record 9 at byte {last}: its length field is damaged" in answer.message, answer.message
    with pytest.warns(RepairedRecordWarning):
        assert SampleSet.load(dataset).n_saccades == 10
