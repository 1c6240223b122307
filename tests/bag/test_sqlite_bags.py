"""rosbag2 sqlite3 bags (written by rosbags itself) read and teach like the MCAP bag they were converted from."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
from bagutil import SAMPLE_BAG
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from saccade_bag.reader import BagError, BagReader
from saccade_learner.bag_learning import learn_from_bag

STANDARD = ("sensor_msgs/msg/JointState", "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/CameraInfo")


def sqlite_copy(source: pathlib.Path, destination: pathlib.Path, *, with_definitions: bool = True) -> dict[str, int]:
    """The standard-typed topics of ``source`` as a rosbag2 sqlite3 bag written by ``rosbags`` (raw CDR copied)."""
    reader = BagReader(source)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    counts: dict[str, int] = {}
    with Writer(destination, version=8) as writer:
        connections = {}
        for topic in reader.topics.values():
            if topic.type in STANDARD:
                if with_definitions:
                    connections[topic.name] = writer.add_connection(topic.name, topic.type, typestore=typestore)
                else:  # as rosbag2 before Iron wrote them: no message definition at all
                    connections[topic.name] = writer.add_connection(topic.name, topic.type, msgdef="", rihs01="RIHS01_" + "0" * 64)
        for message in reader.messages(list(connections)):
            writer.write(connections[message.topic], message.log_time_ns, message.data)
            counts[message.topic] = counts.get(message.topic, 0) + 1
    return counts


@pytest.mark.parametrize("with_definitions", [True, False])
def test_a_sqlite3_bag_lists_decodes_and_teaches_the_same_samples(tmp_path: pathlib.Path, with_definitions: bool) -> None:
    bag = tmp_path / "sqlite_bag"
    counts = sqlite_copy(SAMPLE_BAG, bag, with_definitions=with_definitions)
    assert (bag / "metadata.yaml").is_file() and any(bag.glob("*.db3"))
    reader = BagReader(bag)
    assert {name: t.message_count for name, t in reader.topics.items()} == counts
    mcap = BagReader(SAMPLE_BAG)
    assert (reader.start_ns, reader.end_ns) == (mcap.start_ns, mcap.end_ns)
    joints = [reader.decode(m) for m in reader.messages(["/joint_states"])]
    want = [mcap.decode(m) for m in mcap.messages(["/joint_states"])]
    assert [list(j.position) for j in joints] == [list(j.position) for j in want]
    window = list(reader.messages(["/joint_states"], start_ns=want and mcap.start_ns, end_ns=mcap.start_ns + 1_000_000_000))
    assert 0 < len(window) < len(joints)

    if with_definitions:
        return  # learning reads the bag through the same reader: once, on the bag without definitions, is enough
    params = {"n_prototypes": 300, "random_state": 0}
    got = learn_from_bag(bag, segmentation="joint_states", model_path=tmp_path / "a.npz", model_params=params)
    ref = learn_from_bag(SAMPLE_BAG, segmentation="joint_states", model_path=tmp_path / "b.npz", model_params=params)
    assert (got.n_saccades, got.n_samples) == (ref.n_saccades, ref.n_samples) and got.n_saccades == 6
    for a, b in zip(got.samples.records, ref.samples.records, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
        np.testing.assert_array_equal(a.start, b.start)


def test_a_damaged_sqlite3_bag_is_a_clear_error(tmp_path: pathlib.Path) -> None:
    bag = tmp_path / "sqlite_bag"
    sqlite_copy(SAMPLE_BAG, bag)
    db = next(bag.glob("*.db3"))
    db.write_bytes(b"not a database" * 100)
    with pytest.raises(BagError, match=r"sqlite_bag: unreadable sqlite3 bag"):
        BagReader(bag)
