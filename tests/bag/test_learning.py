"""Learning from bags gives the samples of the live exploration that recorded them."""

from __future__ import annotations

import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from bagutil import SAMPLE_BAG, encoder, load_generator, write_test_bag

from saccade_bag.reader import BagError, BagReader
from saccade_bag.writer import BagWriter
from saccade_core.pixels import to_centred
from saccade_learner.bag_learning import BagTopics, SettleCriteria, learn_from_bag, main, stationary_runs
from saccade_model.forward_model import ForwardModel
from saccade_model.samples import SaccadeRecord, SampleSet

FIELDS = ("left_before", "right_before", "left_after", "right_after")


def saccade_records(path: pathlib.Path) -> list[dict[str, np.ndarray]]:
    """The bag's own ``saccades`` records (written by the live run): states in degrees, points in centred pixels."""
    reader = BagReader(path)
    out = []
    for message in reader.messages(["/saccades"]):
        msg = reader.decode(message)
        image_xy = np.array([[getattr(v, f"{f}_{a}") for f in FIELDS for a in "xy"] for v in msg.motion_vectors]).reshape(-1, 4, 2)
        out.append(
            {
                "start": np.degrees([msg.start_pan, msg.start_tilt]),
                "end": np.degrees([msg.reached_pan, msg.reached_tilt]),
                "target": np.degrees([msg.target_pan, msg.target_tilt]),
                "points": to_centred(image_xy, (640, 480)).reshape(-1, 8),
                "stamp": np.array(msg.end_stamp.sec + 1e-9 * msg.end_stamp.nanosec),
            }
        )
    return out


def assert_same_saccades(got: tuple[SaccadeRecord, ...], want: tuple[SaccadeRecord, ...], points_atol: float = 0.0) -> None:
    assert len(got) == len(want)
    for k, (a, b) in enumerate(zip(got, want, strict=True)):
        assert a.n_samples == b.n_samples, f"saccade {k}"
        for name in ("start", "end", "target"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-9, err_msg=f"saccade {k} {name}")
        assert a.stamp == pytest.approx(b.stamp, abs=1e-6) and a.kind == b.kind
        np.testing.assert_allclose(a.points, b.points, rtol=0, atol=points_atol, err_msg=f"saccade {k} points")


def test_sample_bag_gives_the_motion_vectors_of_its_live_run(tmp_path: pathlib.Path) -> None:
    """From joint states alone (records ignored) and from the Saccade records (command line): the live run's samples."""
    live = saccade_records(SAMPLE_BAG)
    assert len(live) == 6
    model = tmp_path / "model.npz"
    result = learn_from_bag(SAMPLE_BAG, segmentation="joint_states", model_path=model, model_params={"n_prototypes": 300, "random_state": 0})
    assert (result.n_saccades, result.n_views, result.segmentation, result.skipped) == (6, 7, "joint_states", ())
    assert result.n_samples == sum(len(s["points"]) for s in live) > 6 * 100
    for k, (record, want) in enumerate(zip(result.samples.records, live, strict=True)):
        assert record.n_samples == len(want["points"]), f"saccade {k}"
        np.testing.assert_allclose(record.points, want["points"], atol=1e-3)  # the records hold float32 pixels
        for name in ("start", "end", "target"):
            np.testing.assert_allclose(getattr(record, name), want[name], atol=1e-9)
        assert record.stamp == pytest.approx(float(want["stamp"]), abs=1e-6)
    fitted = ForwardModel.load(model)
    assert fitted.n_prototypes_ == 300 and np.isfinite(fitted.predict(result.samples.inputs[:50])).all()

    out = tmp_path / "cli.samples"
    assert main([str(SAMPLE_BAG), "-o", str(out), "--segmentation", "saccades"]) == 0
    assert_same_saccades(SampleSet.load(out).records, result.samples.records)


def test_without_the_guided_look_a_bag_teaches_the_unique_matches_alone(tmp_path: pathlib.Path) -> None:
    """``guided=None`` / ``--no-guided``: fewer vectors (the guided look's are gone), every one of them among the default's."""
    guided = learn_from_bag(SAMPLE_BAG, segmentation="saccades")
    unique = learn_from_bag(SAMPLE_BAG, segmentation="saccades", guided=None)
    assert unique.n_saccades == guided.n_saccades == 6
    assert 0 < unique.n_samples < 0.9 * guided.n_samples, (unique.n_samples, guided.n_samples)
    for few, many in zip(unique.samples.records, guided.samples.records, strict=True):
        rows = {tuple(np.round(p, 2)) for p in many.points}
        assert sum(tuple(np.round(p, 2)) in rows for p in few.points) >= 0.95 * len(few.points)
    out = tmp_path / "unique.samples"
    assert main([str(SAMPLE_BAG), "-o", str(out), "--segmentation", "saccades", "--no-guided"]) == 0
    assert SampleSet.load(out).n_samples == unique.n_samples


def test_live_exploration_and_its_bag_give_the_same_sample_set(tmp_path: pathlib.Path) -> None:
    """A fresh run: explore() writes its sample set while the recording head writes the bag (with frames seen during moves)."""
    bag, live_path = tmp_path / "live.mcap", tmp_path / "live.samples"
    info = load_generator().generate(bag, 3, seed=11, image_format="raw", motion_frames=True, samples_path=live_path)
    live = SampleSet.load(live_path)
    assert info["saccades"] == live.n_saccades == 3
    for segmentation in ("joint_states", "saccades"):
        out = tmp_path / f"{segmentation}.samples"
        result = learn_from_bag(bag, out, segmentation=segmentation, workers=2)  # threads change nothing
        assert result.n_views == 4 and result.n_images > 2 * 4 + 20, "the bag has frames seen during the moves"
        assert_same_saccades(SampleSet.load(out).records, live.records)  # same images: identical motion vectors
    # Saccade records that name no stereo pair of the bag (say, another node's stamps): joint states take over
    shifted = tmp_path / "shifted.mcap"
    reader = BagReader(bag)
    with BagWriter(shifted) as writer:
        for topic in reader.topics.values():
            writer.add_topic(topic.name, topic.type, topic.schema_text)
        for message in reader.messages():
            data = message.data
            if message.topic == "/saccades":
                msg = reader.decode(message)
                msg.start_stamp.sec += 1
                msg.end_stamp.sec += 1
                data = encoder(message.type)(msg)
            writer.write(message.topic, data, message.log_time_ns)
    with pytest.warns(UserWarning, match="segmented by the joint states instead"):
        result = learn_from_bag(shifted)
    assert result.segmentation == "joint_states"
    assert_same_saccades(result.samples.records, live.records)


def test_a_saccade_record_whose_pair_is_not_in_the_bag_costs_that_record_alone(tmp_path: pathlib.Path) -> None:
    """A recording that began after the first pair, and a pair lost in the middle: the other records are learnt."""
    bag, live_path = tmp_path / "live.mcap", tmp_path / "live.samples"
    load_generator().generate(bag, 5, seed=4, image_format="raw", samples_path=live_path)
    live = SampleSet.load(live_path)
    reader = BagReader(bag)
    records = [reader.decode(m) for m in reader.messages() if m.topic == "/saccades"]
    ns = lambda t: t.sec * 1_000_000_000 + t.nanosec
    gone = {ns(records[0].start_stamp), ns(records[2].end_stamp)}  # the first pair; the pair between records 2 and 3
    holed = tmp_path / "holed.mcap"
    with BagWriter(holed) as writer:
        for topic in reader.topics.values():
            writer.add_topic(topic.name, topic.type, topic.schema_text)
        for message in reader.messages():
            if "image" in message.topic and ns(reader.decode(message).header.stamp) in gone:
                continue
            writer.write(message.topic, message.data, message.log_time_ns)
    with pytest.warns(UserWarning) as caught:
        result = learn_from_bag(holed, segmentation="saccades")
    said = " ".join(str(w.message) for w in caught)
    assert all(f"saccade record {k} " in said for k in (0, 2, 3)) and "saccade record 1 " not in said and "record 4 " not in said, said
    assert_same_saccades(result.samples.records, (live.records[1], live.records[4]))


def test_stationary_runs_and_settle_criteria() -> None:
    t = np.arange(10) * 0.1
    q = np.array([[0, 0]] * 4 + [[1, 0], [2, 0]] + [[3, 1]] * 4, dtype=float)
    runs = stationary_runs(t, q, 1e-3)
    want = [(0.0, 0.3, 0.0), (0.4, 0.4, 1.0), (0.5, 0.5, 2.0), (0.6, 0.9, 3.0)]
    assert [(r.start, r.end, r.state.pan) for r in runs] == [(pytest.approx(a), pytest.approx(b), c) for a, b, c in want]
    with pytest.raises(ValueError, match="settle_s"):
        SettleCriteria(settle_s=math.nan)


def test_bags_without_the_exploration_topics_are_clear_errors(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "other.mcap"
    write_test_bag(path, 3)
    with pytest.raises(BagError, match=r"no joint state topic '/joint_states'"):
        learn_from_bag(path)
    with pytest.raises(BagError, match=r"no left image topic '/stereo/left/image_raw' \(nor /stereo/left/image_raw/compressed\)"):
        learn_from_bag(path, topics=BagTopics(joint_states="/js"))
    with pytest.raises(ValueError, match="segmentation"):
        learn_from_bag(SAMPLE_BAG, segmentation="guess")
    with pytest.raises(BagError, match=r"/joint_states: no joint states of joints \['pan', 'tilt'\] in the bag"):
        learn_from_bag(SAMPLE_BAG, segmentation="joint_states", topics=BagTopics(joint_names=("pan", "tilt")))
    assert main([str(path), "-o", str(tmp_path / "x.samples")]) == 2


def test_a_damaged_chunk_in_the_middle_of_the_bag_costs_only_its_saccades(tmp_path: pathlib.Path) -> None:
    """bag_learning (with or without --recover) passes over a damaged chunk, learns from the rest and says what it passed over."""
    data = bytearray(SAMPLE_BAG.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    for extra in ([], ["--recover"]):
        out = tmp_path / f"learned{len(extra)}.samples"
        done = subprocess.run(
            [sys.executable, "-m", "saccade_learner.bag_learning", str(damaged), "-o", str(out), *extra],
            capture_output=True,
            text=True,
            check=False,
            timeout=120,
        )
        assert done.returncode == 0, done.stdout + done.stderr
        assert "passed over 1 damaged stretch(es) of the bag" in done.stdout and "damaged chunk: crc validation failed" in done.stdout
        kept = SampleSet.load(out)
        assert 0 < kept.n_saccades < 6, done.stdout  # the saccades whose images lie in the damaged chunk are lost
