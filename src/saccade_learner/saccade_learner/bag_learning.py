"""Offline learning straight from an exploration bag: no ROS transport, no moves, no waiting for the head.

From a bag holding the stereo images (``sensor_msgs/Image`` or ``CompressedImage``) and the joint
states, :func:`learn_from_bag` finds for every saccade (state before, stereo pair, state after, stereo
pair), matches SIFT features across it with the project's matching
(:class:`~saccade_model.matching.FeatureExtractor`, :func:`~saccade_model.matching.match_saccade`,
``MatchOptions(ratio=0.6)`` by default), appends each saccade to a sample set
(:class:`~saccade_model.samples.SampleSetWriter`: durable, resumable) and optionally trains a
:class:`~saccade_model.forward_model.ForwardModel`. Same images, same states, same options: the
same samples as the live exploration that recorded the bag; each saccade costs its SIFT and matching
only (the live run spends that plus the move, the settling and the camera transport).

Saccades are found from the bag's ``saccades`` records or from its joint states
(:mod:`saccade_learner.bag_views` describes how; ``segmentation=`` chooses). Pure: no ROS.
"""

from __future__ import annotations

import argparse
import bisect
import math
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from saccade_bag.reader import BagError, BagReader
from saccade_core.head import HeadState, StereoPair
from saccade_core.saccade_record import SaccadeRecord
from saccade_core.validation import one_of
from saccade_learner.bag_views import (
    SACCADE_TYPE,
    BagTopics,
    Frame,
    SettleCriteria,
    StationaryRun,
    exploration_stream,
    frame_pixels,
    read_saccade_records,
    stationary_runs,
)
from saccade_learner.collector import SaccadeCollector, ViewFeatures
from saccade_learner.segmentation import ObservedSaccade, SaccadeSegmenter
from saccade_model.guided import DEFAULT_GUIDED, GuidedOptions
from saccade_model.matching import FeatureExtractor, MatchOptions
from saccade_model.samples import SampleSet, SampleSetMetadata, SampleSetWriter
from saccade_ros.messages import SaccadeMessage

__all__ = [
    "DEFAULT_MATCH_OPTIONS",
    "BagLearningResult",
    "BagTopics",
    "SettleCriteria",
    "StationaryRun",
    "learn_from_bag",
    "main",
    "stationary_runs",
]

DEFAULT_MATCH_OPTIONS = MatchOptions(ratio=0.6)  # the project's matching: mutual checks plus Lowe's ratio 0.6


@dataclass(frozen=True, eq=False)
class BagLearningResult:
    """Outcome of :func:`learn_from_bag`."""

    samples: SampleSet  # every saccade appended in this run
    n_saccades: int
    n_samples: int
    n_views: int  # settled stereo pairs used
    n_images: int  # image messages read
    segmentation: str  # "saccades" or "joint_states"
    skipped: tuple[str, ...]  # why saccades or views were left out
    seconds: float  # wall-clock time of the whole run
    bag_seconds: float  # span of the bag's messages
    samples_path: Path | None = None
    model_path: Path | None = None
    success: bool = True
    message: str = ""


def _pixels(frames: tuple[Frame, Frame]) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
    return frame_pixels(frames[0]), frame_pixels(frames[1])


def _by_joint_states(
    events: Iterator[tuple[str, float, Any]], criteria: SettleCriteria, out: SaccadeCollector, skipped: list[str]
) -> SaccadeSegmenter[tuple[Frame, Frame]]:
    segmenter: SaccadeSegmenter[tuple[Frame, Frame]] = SaccadeSegmenter(criteria)

    def take(saccades: list[ObservedSaccade[tuple[Frame, Frame]]]) -> None:
        for s in saccades:
            if s.skipped_runs:
                skipped.append(f"no settled stereo pair at the {s.skipped_runs} state(s) before {s.after.stamp:.3f} s: saccade joined across them")
            try:
                out.observed(s, _pixels)
            except BagError as err:
                skipped.append(f"saccade ending at {s.after.stamp:.3f} s skipped: {err}")

    for kind, stamp, value in events:
        if kind == "joint_state":
            take(segmenter.joint_state(stamp, *value))
        elif kind == "pair":
            take(segmenter.pair(stamp, value))
        elif kind == "command":
            segmenter.command(stamp, *value)
    take(segmenter.finish())
    return segmenter


_SETTLE_AFTER_S = 0.5  # pairs this far past a record's stamp window end its search for a nearer pair


def _by_records(
    events: Iterator[tuple[str, float, Any]], all_records: list[SaccadeMessage], criteria: SettleCriteria, out: SaccadeCollector, skipped: list[str]
) -> None:
    """Give ``out`` each Saccade record's start and end views, the bag's pairs nearest to its stamps, in order."""
    records = [r for r in all_records if math.isfinite(r.start_stamp) and math.isfinite(r.end_stamp)]
    if len(records) < len(all_records):
        skipped.append(f"{len(all_records) - len(records)} saccade records without a start or end stamp")
    pairing = _RecordPairing(records, criteria.pair_tolerance_s, out, skipped)
    for _, stamp, value in events:  # pairs only
        pairing.pair(stamp, value)
    pairing.end()


class _RecordPairing:
    """Pairs come in the bag's order, nearly that of their stamps: a record's pair is the one nearest to its stamp
    (a stream frame and a pair exposed on request may lie within the tolerance of each other), final once the pairs
    have gone ``_SETTLE_AFTER_S`` past its window; a record stamp they pass with no pair near it has none in the bag
    (a recording that began after it, a lost image), and that record alone is lost. Records go to the collector in
    their order, each as soon as it is complete or lost."""

    def __init__(self, records: list[SaccadeMessage], tolerance: float, out: SaccadeCollector, skipped: list[str]) -> None:
        self.records, self.tolerance, self.out, self.skipped = records, tolerance, out, skipped
        self.needed: dict[float, list[int]] = {}  # a record stamp -> the records that need a pair there
        for k, s in enumerate(records):
            self.needed.setdefault(s.start_stamp, []).append(k)
            self.needed.setdefault(s.end_stamp, []).append(k)
        self.keys = sorted(self.needed)
        self.found: dict[int, dict[str, ViewFeatures]] = {}
        self.nearest: dict[float, tuple[float, float, Any]] = {}  # a record stamp -> (distance, stamp, frames) of its nearest pair so far
        self.lost: set[int] = set()  # records a pair of which can no longer come (the bag has gone past its stamp without one)
        self.done = 0  # records handed on
        self.passed = 0  # keys[:passed] are behind the pairs read so far

    def pair(self, stamp: float, value: Any) -> None:
        """The bag's next pair: settle what it is past, and keep it if it is the nearest yet to a record stamp."""
        while self.nearest and min(self.nearest) + self.tolerance + _SETTLE_AFTER_S < stamp:
            self._settle(min(self.nearest))
        while self.passed < len(self.keys) and self.keys[self.passed] + self.tolerance + _SETTLE_AFTER_S < stamp:
            key = self.keys[self.passed]
            self.passed += 1
            if key in self.needed and key not in self.nearest:
                self.lost.update(self.needed.pop(key))
                self._advance()
        at = bisect.bisect_left(self.keys, stamp - self.tolerance)
        near = [key for key in self.keys[at : at + 2] if abs(key - stamp) <= self.tolerance and key in self.needed]
        if not near:
            return
        key = min(near, key=lambda candidate: abs(candidate - stamp))
        if key not in self.nearest or abs(key - stamp) < self.nearest[key][0]:
            self.nearest[key] = (abs(key - stamp), stamp, value)

    def end(self) -> None:
        """The bag is over: settle every pair kept; the records still incomplete are lost, the complete ones handed on."""
        for key in sorted(self.nearest):
            self._settle(key)
        self.lost.update(k for k in range(self.done, len(self.records)) if len(self.found.get(k, {})) < 2)
        self._advance()

    def _settle(self, key: float) -> None:
        """The pair nearest to ``key`` is final (no later pair can be nearer): describe it, give it to its records."""
        _, stamp, value = self.nearest.pop(key)
        try:
            left, right = _pixels(value)
        except BagError as err:
            self.skipped.append(f"view skipped: {err}")
            view = None
        else:
            view = self.out.view(StereoPair(left, right, stamp, HeadState(math.nan, math.nan)))
        for k in self.needed.pop(key):
            if view is not None:
                self.found.setdefault(k, {})["start" if abs(self.records[k].start_stamp - key) <= self.tolerance else "end"] = view
            else:
                self.lost.add(k)
        self._advance()

    def _advance(self) -> None:
        """Hand the records, in order, to the collector as far as each is complete or lost."""
        while self.done < len(self.records) and (self.done in self.lost or len(self.found.get(self.done, {})) == 2):
            s, pair = self.records[self.done], self.found.pop(self.done, {})
            if self.done in self.lost:
                self.skipped.append(f"saccade record {self.done} (start {s.start_stamp:.3f} s): its stereo pairs are not in the bag")
            else:
                r = s.record
                target = (float(r.target[0]), float(r.target[1])) if r.target is not None else (math.nan, math.nan)
                self.out.saccade(pair["start"], pair["end"], target, s.end_stamp, r.kind, (HeadState(*r.start), HeadState(*r.end)))
            self.done += 1


def _segmentation(reader: BagReader, topics: BagTopics, segmentation: str) -> str:
    """``"saccades"`` (the bag's Saccade records) or ``"joint_states"``: what ``segmentation`` asks of this bag."""
    info = reader.topics.get(topics.saccades)
    has_records = info is not None and info.type == SACCADE_TYPE and info.message_count > 0
    if segmentation == "saccades" and not has_records:
        raise BagError(f"segmentation 'saccades' needs {SACCADE_TYPE} records on {topics.saccades!r}; the bag has none")
    return "saccades" if segmentation == "saccades" or (segmentation == "auto" and has_records) else "joint_states"


def _train(sample_set: SampleSet, model_path: str | Path, model_params: dict[str, Any] | None) -> Path:
    """A forward model fitted on ``sample_set`` with ``model_params`` (``n_prototypes`` capped at its samples), saved."""
    from saccade_model.forward_model import ForwardModel  # noqa: PLC0415

    params = dict(model_params or {})
    params["n_prototypes"] = min(int(params.get("n_prototypes", 16000)), sample_set.n_samples)
    return ForwardModel(**params).fit(sample_set.inputs, sample_set.outputs).save(model_path)


def learn_from_bag(
    bag: str | Path | Sequence[str | Path],
    samples_path: str | Path | None = None,
    *,
    topics: BagTopics | None = None,
    criteria: SettleCriteria | None = None,
    segmentation: str = "auto",
    match_options: MatchOptions | None = DEFAULT_MATCH_OPTIONS,
    guided: GuidedOptions | None = DEFAULT_GUIDED,
    extractor: FeatureExtractor | None = None,
    metadata: SampleSetMetadata | None = None,
    model_path: str | Path | None = None,
    model_params: dict[str, Any] | None = None,
    recover: bool = False,
    on_saccade: Callable[[int, SaccadeRecord], None] | None = None,
    workers: int = 1,
) -> BagLearningResult:
    """Build the sample set of the exploration recorded in ``bag`` (and train a model if ``model_path``).

    ``samples_path``: a new sample-set file, appended saccade by saccade (None: in memory only). ``guided``: the
    guided second look of the matching (:class:`~saccade_learner.collector.SaccadeCollector`; None: unique matches alone).
    ``model_params``: :class:`~saccade_model.forward_model.ForwardModel` arguments; ``n_prototypes``
    is capped at the number of samples. ``workers``: threads for SIFT and matching [1]; the records
    do not depend on it (on a loaded 2-core machine 2 threads gained nothing; idle cores may). With ``segmentation="auto"``, a bag whose Saccade records
    name no stereo pair of the bag is segmented by its joint states instead. Raises
    :class:`~saccade_bag.reader.BagError` for a bag that lacks the topics or cannot be read.
    """
    one_of("segmentation", segmentation, ("auto", "saccades", "joint_states"))
    started = time.monotonic()
    criteria = criteria if criteria is not None else SettleCriteria()
    reader = BagReader(bag, recover=recover)
    topics = (topics if topics is not None else BagTopics()).resolve(reader)
    mode = _segmentation(reader, topics, segmentation)
    counter = [0]

    def open_writer(size: tuple[int, int] | None) -> SampleSetWriter:
        assert samples_path is not None
        meta = metadata if metadata is not None else SampleSetMetadata(image_size=size, extra={"bag": [str(p) for p in reader.paths], "segmentation": mode})
        return SampleSetWriter(samples_path, meta)

    out = SaccadeCollector(
        extractor, match_options, open_writer=open_writer if samples_path is not None else None, on_saccade=on_saccade, workers=workers, guided=guided
    )
    skipped: list[str] = []
    try:
        mode = _collect(reader, topics, criteria, mode, segmentation == "auto", out, skipped, counter)
    finally:
        out.close()
    records, size, n_views = out.records, out.image_size, out.n_views
    skipped += [str(stretch) for stretch in reader.skipped]  # damaged chunks passed over: their messages are lost
    if skipped:
        more = f" (and {len(skipped) - 5} more)" if len(skipped) > 5 else ""
        warnings.warn("; ".join(skipped[:5]) + more, stacklevel=2)
    sample_set = SampleSet(records, SampleSetMetadata(image_size=size))
    trained = _train(sample_set, model_path, model_params) if model_path is not None and sample_set.n_samples else None
    ok = bool(records)
    return BagLearningResult(
        samples=sample_set,
        n_saccades=len(records),
        n_samples=sample_set.n_samples,
        n_views=n_views,
        n_images=counter[0],
        segmentation=mode,
        skipped=tuple(skipped),
        seconds=time.monotonic() - started,
        bag_seconds=reader.duration_s,
        samples_path=None if samples_path is None else Path(samples_path),
        model_path=trained,
        success=ok,
        message=(f"{len(records)} saccades, {sample_set.n_samples} samples from {n_views} settled views" if ok else "no saccade found in the bag")
        + (f"; {out.n_empty} saccade(s) without motion vectors not recorded" if out.n_empty else "")
        + (f"; passed over {len(reader.skipped)} damaged stretch(es) of the bag: {reader.skipped[0]}" if reader.skipped else ""),
    )


def _collect(
    reader: BagReader,
    topics: BagTopics,
    criteria: SettleCriteria,
    mode: str,
    fall_back: bool,
    out: SaccadeCollector,
    skipped: list[str],
    counter: list[int],
) -> str:
    """Feed the bag's saccades to ``out``, segmented by ``mode`` (``"saccades"``: the Saccade records; ``"joint_states"``),
    and finish it; returns the segmentation used. ``fall_back``: a bag whose Saccade records name none of its stereo
    pairs is segmented by its joint states instead."""
    if mode == "saccades":
        saccade_records = read_saccade_records(reader, topics)
        _by_records(exploration_stream(reader, topics, criteria.pair_tolerance_s, counter, states=False), saccade_records, criteria, out, skipped)
        out.finish()
        if not out.records and fall_back:
            skipped[:] = [f"none of the {len(saccade_records)} Saccade records names a stereo pair of the bag: segmented by the joint states instead"]
            mode, counter[0], out.n_views = "joint_states", 0, 0
    if mode == "joint_states":
        segmenter = _by_joint_states(exploration_stream(reader, topics, criteria.pair_tolerance_s, counter), criteria, out, skipped)
        if segmenter.n_joint_states == 0:
            raise BagError(f"{topics.joint_states}: no joint states of joints {list(topics.joint_names)} in the bag")
    out.finish()
    return mode


def main(argv: Sequence[str] | None = None) -> int:
    """``learn_from_bag BAG -o SAMPLES [--model MODEL] ...``."""
    p = argparse.ArgumentParser(prog="learn_from_bag", description="Build a sample set (and a forward model) from an exploration bag, offline.")
    p.add_argument("bag", nargs="+", help="an .mcap file, split files, or a rosbag2 bag directory")
    p.add_argument("-o", "--output", required=True, help="sample-set file to write (must not exist)")
    p.add_argument("--model", help="also train a forward model and save it here")
    p.add_argument("--prototypes", type=int, default=16000, help="K-means prototypes K of the model [16000, capped at the samples]")
    p.add_argument("--segmentation", choices=["auto", "saccades", "joint_states"], default="auto")
    p.add_argument("--ratio", type=float, default=0.6, help="Lowe's ratio for the matches [0.6]; 0: mutual checks only (the paper)")
    p.add_argument("--no-guided", action="store_true", help="keep the unique matches alone (no guided second look of each saccade)")
    p.add_argument("--left", default=BagTopics.left)
    p.add_argument("--right", default=BagTopics.right)
    p.add_argument("--joint-states", default=BagTopics.joint_states)
    p.add_argument("--command", default=BagTopics.command)
    p.add_argument("--saccades-topic", default=BagTopics.saccades)
    p.add_argument("--joint-names", nargs=2, default=list(BagTopics.joint_names), metavar=("PAN", "TILT"))
    p.add_argument("--settle", type=float, default=SettleCriteria.settle_s, help="seconds the joints must rest before a view [0.1]")
    p.add_argument("--tolerance", type=float, default=SettleCriteria.tolerance_deg, help="degrees within which joints count as resting")
    p.add_argument("--recover", action="store_true", help="use the intact part of a truncated bag")
    p.add_argument("--workers", type=int, default=1, help="threads for SIFT and matching [1]")
    args = p.parse_args(argv)
    topics = BagTopics(args.left, args.right, args.joint_states, args.command, args.saccades_topic, (args.joint_names[0], args.joint_names[1]))
    try:
        result = learn_from_bag(
            args.bag,
            args.output,
            topics=topics,
            segmentation=args.segmentation,
            recover=args.recover,
            criteria=SettleCriteria(tolerance_deg=args.tolerance, settle_s=args.settle),
            match_options=MatchOptions(ratio=args.ratio) if args.ratio > 0 else MatchOptions(),
            guided=None if args.no_guided else DEFAULT_GUIDED,
            model_path=args.model,
            model_params={"n_prototypes": args.prototypes},
            workers=args.workers,
            on_saccade=lambda k, r: print(
                f"saccade {k}: {r.n_samples} motion vectors" if k >= 0 else "a saccade without motion vectors: not recorded", flush=True
            ),
        )
    except (BagError, OSError, ValueError) as err:
        print(f"learn_from_bag: {err}", file=sys.stderr)
        return 2
    print(
        f"learn_from_bag: {result.message} ({result.segmentation}) in {result.seconds:.1f} s "
        f"for {result.bag_seconds:.1f} s of bag -> {args.output}{' and ' + str(result.model_path) if result.model_path else ''}"
    )
    return 0 if result.success else 1


if __name__ == "__main__":
    raise SystemExit(main())
