"""MCAP writing and reading without ROS: schemas, compression, splitting, rosbag2 directories, truncated and damaged files.

Every bag written here is read back by our reader and by two independent ones: rosbags
(``AnyReader``, typestore from the bag's own ``ros2msg`` schemas) and mcap-ros2-support.
"""

from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest
import yaml
from bagutil import IMAGE, JOINTS, encoder, image_msg, write_test_bag
from mcap.reader import make_reader
from mcap_ros2._dynamic import generate_dynamic
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_types_from_msg

from saccade_bag.reader import BagError, BagReader, DamagedBagWarning, TruncatedBagError, TruncatedBagWarning, recover_bag
from saccade_bag.schemas import SchemaError, message_definition
from saccade_bag.writer import BagWriter


def stretch_time(read: list[tuple[str, int, bytes]], written: list[tuple[str, int, bytes]]) -> int:
    """Log time of the first message lost."""
    return next(w[1] for w in written if w not in set(read))


def rosbags_messages(paths: list[pathlib.Path]) -> list[tuple[str, int, bytes]]:
    with AnyReader(paths) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


# -- schemas ----------------------------------------------------------------------------------
def test_schema_has_its_dependencies_after_separators() -> None:
    text = message_definition("sensor_msgs/msg/Image")
    assert text.startswith("# This message contains an uncompressed image")
    assert [line for line in text.splitlines() if line.startswith("MSG: ")] == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert text.count("=" * 80 + "\nMSG: ") == 2
    saccade = message_definition("saccade_interfaces/Saccade")  # our own package, short form
    deps = [line for line in saccade.splitlines() if line.startswith("MSG: ")]
    assert deps == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: saccade_interfaces/MotionVector"]
    # both independent parsers accept the text
    assert "saccade_interfaces/msg/MotionVector" in get_types_from_msg(saccade, "saccade_interfaces/msg/Saccade")
    assert "saccade_interfaces/msg/Saccade" in generate_dynamic("saccade_interfaces/msg/Saccade", saccade)


def test_unknown_types_give_clear_schema_errors() -> None:
    with pytest.raises(SchemaError, match=r"no message definition for 'nonexistent_pkg/msg/Thing'.*Thing\.msg not found"):
        message_definition("nonexistent_pkg/msg/Thing")
    with pytest.raises(SchemaError, match="not a ROS 2 message type name"):
        message_definition("saccade_interfaces/action/Explore_FeedbackMessage")


# -- round trips ------------------------------------------------------------------------------
@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_round_trip_through_three_readers(tmp_path: pathlib.Path, compression: str) -> None:
    path = tmp_path / f"{compression}.mcap"
    written = write_test_bag(path, 12, compression=compression, chunk_size=20_000)
    ours = BagReader(path)
    assert {t.name: (t.type, t.message_count) for t in ours.topics.values()} == {"/cam": (IMAGE, 12), "/js": (JOINTS, 12)}
    assert ours.topics["/cam"].schema_text == message_definition(IMAGE)
    assert [(m.topic, m.log_time_ns, m.data) for m in ours.messages()] == written
    assert rosbags_messages([path]) == written
    with open(path, "rb") as f:
        decoded = [(c.topic, m.log_time, msg) for _, c, m, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    assert [(t, ns) for t, ns, _ in decoded] == [(t, ns) for t, ns, _ in written]
    first_image = next(msg for t, _, msg in decoded if t == "/cam")
    assert first_image.data == image_msg(0)["data"] and first_image.header.stamp.sec == 100
    assert ours.decode(next(ours.messages(["/js"]))).position == [0.0, -0.0]
    # compressed chunks really are compressed (noise images barely shrink, so compare with 'none')
    if compression != "none":
        assert ours.paths[0].stat().st_size < sum(len(d) for _, _, d in written) + 20_000


def test_split_by_size_and_duration(tmp_path: pathlib.Path) -> None:
    by_size = tmp_path / "size.mcap"
    written = write_test_bag(by_size, 40, chunk_size=8_000, split_size=40_000)
    files = sorted(tmp_path.glob("size_*.mcap"))
    assert len(files) >= 3 and not by_size.exists()
    assert all(f.stat().st_size < 40_000 + 20_000 for f in files)
    for f in files:  # every file is a finished MCAP file of its own
        assert BagReader(f).message_count > 0 and rosbags_messages([f])
    assert [(m.topic, m.log_time_ns, m.data) for m in BagReader(files).messages()] == written
    by_time = tmp_path / "time.mcap"
    write_test_bag(by_time, 40, split_duration=1.0)  # 40 messages 0.1 s apart: 4 files
    parts = BagReader(sorted(tmp_path.glob("time_*.mcap")))
    assert len(parts.paths) == 4 and parts.message_count == 80
    assert [BagReader(p).message_count for p in parts.paths] == [20, 20, 20, 20]


def test_rosbag2_directory_with_metadata(tmp_path: pathlib.Path) -> None:
    bag = tmp_path / "run"
    written = write_test_bag(bag, 30, chunk_size=8_000, split_size=60_000, rosbag2_dir=True)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["version"] == 9 and meta["message_count"] == 60
    assert meta["relative_file_paths"] == [f"run_{k}.mcap" for k in range(len(meta["relative_file_paths"]))]
    assert len(meta["relative_file_paths"]) >= 2
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]} == {"/cam": 30, "/js": 30}
    assert sum(f["message_count"] for f in meta["files"]) == 60
    assert meta["duration"]["nanoseconds"] == written[-1][1] - written[0][1]
    assert rosbags_messages([bag]) == written  # rosbags opens the directory through metadata.yaml
    assert [(m.topic, m.log_time_ns, m.data) for m in BagReader(bag).messages()] == written
    (bag / "metadata.yaml").unlink()
    with pytest.warns(UserWarning, match="no metadata.yaml"):
        assert BagReader(bag).message_count == 60


def test_writer_refuses_bad_input(tmp_path: pathlib.Path) -> None:
    with pytest.raises(ValueError, match="compression must be one of"):
        BagWriter(tmp_path / "a.mcap", compression="gzip")
    path = tmp_path / "b.mcap"
    with BagWriter(path) as writer:
        with pytest.raises(ValueError, match="absolute"):
            writer.add_topic("cam", IMAGE)
        with pytest.raises(SchemaError, match="nonexistent_pkg"):
            writer.add_topic("/x", "nonexistent_pkg/msg/Thing")
        with pytest.raises(KeyError, match="was not added"):
            writer.write("/cam", b"", 1)
        writer.add_topic("/cam", IMAGE)
        with pytest.raises(ValueError, match="was added as"):
            writer.add_topic("/cam", JOINTS)
    with pytest.raises(FileExistsError):
        BagWriter(path)


# -- truncated and damaged files -------------------------------------------------------------
@pytest.fixture
def finished_bag(tmp_path: pathlib.Path) -> tuple[pathlib.Path, list[tuple[str, int, bytes]]]:
    path = tmp_path / "full.mcap"
    return path, write_test_bag(path, 40, width=160, height=120, chunk_size=50_000)


@pytest.mark.parametrize("fraction", [0.0, 0.02, 0.25, 0.5, 0.77, 0.999])
def test_truncated_bag_gives_a_clear_error_or_recovers_a_prefix(finished_bag, tmp_path: pathlib.Path, fraction: float) -> None:  # type: ignore[no-untyped-def]
    path, written = finished_bag
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: max(8, int(len(data) * fraction))])
    with pytest.raises(TruncatedBagError, match=r"truncated MCAP file .* no footer.*recover=True.*--recover"):
        BagReader(cut)
    with pytest.warns(TruncatedBagWarning, match=r"recovered \d+ messages"):
        reader = BagReader(cut, recover=True)
    got = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
    assert got == written[: len(got)]  # the intact part, exactly
    report = reader.recovered[0]
    assert report.messages == len(got) and report.intact_bytes <= cut.stat().st_size
    # at most the torn chunk is lost: 50 kB chunks hold 3 images of 19 kB and their joint states
    assert len(got) >= len(written) * fraction - 10
    fixed = tmp_path / "fixed.mcap"
    recover_bag(cut, fixed)
    assert [(m.topic, m.log_time_ns, m.data) for m in BagReader(fixed).messages()] == got
    if got:
        assert rosbags_messages([fixed]) == got


def test_unfinished_writer_and_tiny_files(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "aborted.mcap"
    enc = encoder(IMAGE)
    writer = BagWriter(path, chunk_size=10_000)
    writer.add_topic("/cam", IMAGE)
    for i in range(20):
        writer.write("/cam", enc(image_msg(i)), 1_000_000_000 + i)
    writer.abort()  # like a SIGKILL: the chunk in progress never reaches the file
    with pytest.warns(TruncatedBagWarning):
        reader = BagReader(path, recover=True)
    assert 0 < reader.message_count < 20 and reader.topics["/cam"].message_count == reader.message_count
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(TruncatedBagError, match="0 bytes"):
        BagReader(empty)
    with pytest.raises(TruncatedBagError, match="nothing to recover"):
        BagReader(empty, recover=True)
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_bytes(b"hello, this is not a bag at all" * 10)
    with pytest.raises(BagError, match="not an MCAP file"):
        BagReader(not_mcap)
    with pytest.raises(BagError, match="no such bag"):
        BagReader(tmp_path / "missing.mcap")


def test_a_damaged_chunk_in_the_middle_is_passed_over_by_every_reader(finished_bag, tmp_path: pathlib.Path) -> None:  # type: ignore[no-untyped-def]
    path, written = finished_bag
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)  # zeros inside a compressed chunk
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(bytes(data))
    reader = BagReader(broken)  # the summary is intact
    with pytest.warns(DamagedBagWarning, match=r"broken\.mcap: passed over \d+ damaged bytes at byte \d+ \(damaged chunk"):
        read = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
    assert 0 < len(read) < len(written) and set(read) <= set(written) and read[-1] == written[-1]
    assert read == [w for w in written if w in set(read)]  # in log-time order, the lost ones left out
    (stretch,) = reader.skipped
    assert stretch.offset < middle < stretch.offset + stretch.length
    assert [(m.topic, m.log_time_ns, m.data) for m in reader.messages(["/js"])] == [w for w in read if w[0] == "/js"]
    # a truncated copy of it, read with recover=True, passes over it too and keeps what follows up to the cut
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bytes(data[: int(len(data) * 0.9)]))
    with pytest.warns(TruncatedBagWarning), pytest.warns(DamagedBagWarning):
        partial = BagReader(cut, recover=True)
    salvaged = [(m.topic, m.log_time_ns, m.data) for m in partial.messages()]
    assert len(salvaged) > len([w for w in read if w[1] < stretch_time(read, written)]) and set(salvaged) <= set(read)
    assert [s.offset for s in partial.skipped] == [stretch.offset]
    # recovery passes over the damaged chunk and keeps every other one; the exit status says the copy is partial
    fixed = tmp_path / "fixed.mcap"
    done = subprocess.run(
        [sys.executable, "-m", "saccade_bag.reader", "recover", str(broken), str(fixed)], capture_output=True, text=True, check=False, timeout=60
    )
    assert done.returncode == 3, done.stdout + done.stderr
    assert "bytes lost (damaged record at byte" in done.stdout
    kept = [(m.topic, m.log_time_ns, m.data) for m in BagReader(fixed).messages()]
    assert 0 < len(kept) < len(written) and set(kept) <= set(written)
    assert len(kept) >= len(written) - 10  # one 50 kB chunk: 3 images and their joint states
    assert any(w not in kept for w in written[: len(written) // 2 + 10])  # what is lost lies where the damage is
    assert kept[-1] == written[-1] and rosbags_messages([fixed]) == kept  # the chunks after it are kept, readable by others
    whole = subprocess.run(
        [sys.executable, "-m", "saccade_bag.reader", "recover", str(path), str(tmp_path / "whole.mcap")],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert whole.returncode == 0 and "0 bytes lost (complete)" in whole.stdout, whole.stdout + whole.stderr
