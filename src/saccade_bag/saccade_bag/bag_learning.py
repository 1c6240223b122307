"""Offline learning straight from an exploration bag: no ROS transport, much faster than real time.

From a bag holding the stereo images (``sensor_msgs/Image`` or ``CompressedImage``) and the joint
states, :func:`learn_from_bag` finds for every saccade (state before, stereo pair, state after, stereo
pair), matches SIFT features across it with the project's matching
(:class:`~saccade_learner.matching.FeatureExtractor`, :func:`~saccade_learner.matching.match_saccade`,
``MatchOptions(ratio=0.6)`` by default), appends each saccade to a sample set
(:class:`~saccade_learner.samples.SampleSetWriter`: durable, resumable) and optionally trains a
:class:`~saccade_learner.forward_model.ForwardModel`. Same images, same states, same options: the
same samples as the live exploration that recorded the bag.

Segmentation (``segmentation=``):

* ``"saccades"``: the ``saccades`` records (``saccade_interfaces/Saccade``, written by the learner
  and the controller) name each saccade's start and end stereo pairs by their stamps and carry the
  measured states and the commanded target;
* ``"joint_states"``: without records, the joint states are cut into *stationary runs* (positions
  within ``tolerance_deg`` of each other); a stereo pair is *settled* when its stamp lies in a run at
  least ``settle_s`` after the run began and no later than the run's last joint state (a bag's last
  run may end ``end_margin_s`` after its last joint state). The first settled pair of each run is the
  view at that state; consecutive views make the saccades; the target is the last ``ptu/cmd``
  between them (the reached state when there is none);
* ``"auto"`` (default): ``"saccades"`` when the bag has such records, else ``"joint_states"``.

Times are header stamps (acquisition times), not arrival times. Left and right images pair up by equal
stamps (within ``pair_tolerance_s``). Pure: reads the bag with :mod:`saccade_bag.reader`, no ROS.
"""

from __future__ import annotations

import argparse
import bisect
import math
import sys
import threading
import time
import warnings
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from saccade_bag.images import image_from_message, joint_positions_deg, stamp_seconds
from saccade_bag.reader import BagError, BagReader
from saccade_learner.head import HeadState, StereoPair
from saccade_learner.matching import FeatureExtractor, MatchOptions, StereoFeatures, match_saccade
from saccade_learner.samples import KIND_EXPLORE, SaccadeRecord, SampleSet, SampleSetMetadata, SampleSetWriter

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

SACCADE_TYPE = "saccade_interfaces/msg/Saccade"
DEFAULT_MATCH_OPTIONS = MatchOptions(ratio=0.6)  # the project's matching: mutual checks plus Lowe's ratio 0.6


@dataclass(frozen=True)
class BagTopics:
    """Where the exploration is in the bag; a missing image topic ``X`` falls back to ``X/compressed``."""

    left: str = "/stereo/left/image_raw"
    right: str = "/stereo/right/image_raw"
    joint_states: str = "/joint_states"
    command: str = "/ptu/cmd"
    saccades: str = "/saccades"
    joint_names: tuple[str, str] = ("ptu_pan", "ptu_tilt")

    def resolve(self, reader: BagReader) -> BagTopics:
        """These topics with image topics switched to their ``/compressed`` variants where only those exist."""
        have = reader.topics

        def pick(topic: str, side: str) -> str:
            if topic in have:
                return topic
            if f"{topic}/compressed" in have:
                return f"{topic}/compressed"
            raise BagError(f"{', '.join(map(str, reader.paths))}: no {side} image topic {topic!r} (nor {topic}/compressed); topics: {sorted(have)}")

        if self.joint_states not in have:
            raise BagError(f"{', '.join(map(str, reader.paths))}: no joint state topic {self.joint_states!r}; topics: {sorted(have)}")
        return replace(self, left=pick(self.left, "left"), right=pick(self.right, "right"))


@dataclass(frozen=True)
class SettleCriteria:
    """When the head counts as settled (see the module documentation); degrees and seconds."""

    tolerance_deg: float = 1e-3
    settle_s: float = 0.1
    end_margin_s: float = 0.5
    pair_tolerance_s: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("tolerance_deg", "settle_s", "end_margin_s", "pair_tolerance_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class StationaryRun:
    """Joint states constant (within tolerance) from ``start`` to ``end`` [s] at ``state`` [deg]."""

    start: float
    end: float
    state: HeadState


def stationary_runs(stamps: npt.ArrayLike, states: npt.ArrayLike, tolerance_deg: float) -> list[StationaryRun]:
    """Maximal runs of consecutive joint states within ``tolerance_deg`` of the run's first state.

    ``stamps (n,)`` seconds ascending, ``states (n, 2)`` degrees. A run's state is its last sample.
    """
    t = np.asarray(stamps, dtype=np.float64).reshape(-1)
    q = np.asarray(states, dtype=np.float64).reshape(-1, 2)
    if t.shape[0] != q.shape[0]:
        raise ValueError(f"stamps {t.shape} and states {q.shape} differ in length")
    runs: list[StationaryRun] = []
    first = 0
    for k in range(1, t.shape[0] + 1):
        if k == t.shape[0] or np.max(np.abs(q[k] - q[first])) > tolerance_deg:
            runs.append(StationaryRun(float(t[first]), float(t[k - 1]), HeadState(float(q[k - 1, 0]), float(q[k - 1, 1]))))
            first = k
    return runs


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


@dataclass
class _Pass1:
    runs: list[StationaryRun] = field(default_factory=list)
    commands: list[tuple[float, float, float]] = field(default_factory=list)  # (stamp s, pan deg, tilt deg)
    saccades: list[dict[str, Any]] = field(default_factory=list)


def _first_pass(reader: BagReader, topics: BagTopics, criteria: SettleCriteria, use_records: bool) -> _Pass1:
    """Joint states, commands and Saccade records (everything but the images)."""
    wanted = [topics.joint_states] + [t for t in (topics.command, topics.saccades) if t in reader.topics]
    stamps: list[float] = []
    states: list[tuple[float, float]] = []
    out = _Pass1()
    for message in reader.messages(wanted):
        msg = reader.decode(message)
        if message.topic == topics.joint_states:
            position = joint_positions_deg(msg, topics.joint_names)
            if position is not None:
                stamps.append(stamp_seconds(msg.header.stamp))
                states.append(position)
        elif message.topic == topics.command:
            target = joint_positions_deg(msg, topics.joint_names, partial=True)
            stamp = stamp_seconds(msg.header.stamp) or message.log_time_ns / 1e9
            if target is not None:
                out.commands.append((stamp, *target))
        elif use_records and message.topic == topics.saccades:
            out.saccades.append({
                "start_stamp": stamp_seconds(msg.start_stamp), "end_stamp": stamp_seconds(msg.end_stamp),
                "start": (math.degrees(msg.start_pan), math.degrees(msg.start_tilt)),
                "target": (math.degrees(msg.target_pan), math.degrees(msg.target_tilt)),
                "end": (math.degrees(msg.reached_pan), math.degrees(msg.reached_tilt)), "kind": int(msg.kind),
            })  # fmt: skip
    if not stamps:
        raise BagError(f"{topics.joint_states}: no joint states of joints {list(topics.joint_names)} in the bag")
    order = np.argsort(stamps, kind="stable")
    runs = stationary_runs(np.asarray(stamps)[order], np.asarray(states)[order], criteria.tolerance_deg)
    # runs too short to hold a settled view (the samples of a move) are no states the head rested at
    out.runs = [r for k, r in enumerate(runs) if r.end - r.start + (criteria.end_margin_s if k == len(runs) - 1 else 0.0) >= criteria.settle_s]
    out.commands.sort()
    out.saccades.sort(key=lambda s: s["start_stamp"])
    return out


@dataclass(frozen=True)
class _Frame:
    stamp: float
    msg: Any  # decoded image message (pixels are decoded only for the views used)
    type: str
    topic: str


def _stereo_pairs(reader: BagReader, topics: BagTopics, tolerance: float, counter: list[int]) -> Iterator[tuple[float, _Frame, _Frame]]:
    """``(stamp, left, right)`` image messages with equal stamps, in order of completion."""
    pending: dict[str, list[_Frame]] = {topics.left: [], topics.right: []}
    for message in reader.messages([topics.left, topics.right]):
        counter[0] += 1
        try:
            decoded = reader.decode(message)
            frame = _Frame(stamp_seconds(decoded.header.stamp), decoded, message.type, message.topic)
        except BagError as err:
            warnings.warn(f"{message.topic}: image at log time {message.log_time_ns} ns skipped: {err}", stacklevel=2)
            continue
        other = topics.right if message.topic == topics.left else topics.left
        match = next((k for k, f in enumerate(pending[other]) if abs(f.stamp - frame.stamp) <= tolerance), None)
        if match is None:
            pending[message.topic].append(frame)
            del pending[message.topic][:-8]  # a partner arrives within a few frames or never
            continue
        partner = pending[other].pop(match)
        del pending[other][:match]  # older unpaired frames of the other side will never pair
        yield (frame.stamp, frame, partner) if message.topic == topics.left else (frame.stamp, partner, frame)


def _pixels(frame: _Frame) -> npt.NDArray[np.uint8]:
    try:
        return image_from_message(frame.msg, frame.type)
    except ValueError as err:
        raise BagError(f"{frame.topic}: image stamped {frame.stamp:.6f} s: {err}") from err


def _view_chooser(runs: list[StationaryRun], criteria: SettleCriteria) -> Callable[[float], int | None]:
    starts = [r.start for r in runs]

    def choose(stamp: float) -> int | None:
        k = bisect.bisect_right(starts, stamp) - 1
        if k < 0:
            return None
        run = runs[k]
        end = run.end + (criteria.end_margin_s if k == len(runs) - 1 else 0.0)
        return k if run.start + criteria.settle_s <= stamp <= end + 1e-9 else None

    return choose


def _target_between(commands: list[tuple[float, float, float]], t0: float, t1: float, reached: HeadState) -> tuple[float, float]:
    keys = [c[0] for c in commands]
    lo, hi = bisect.bisect_right(keys, t0), bisect.bisect_right(keys, t1)
    if hi <= lo:
        return reached.pan, reached.tilt
    _, pan, tilt = commands[hi - 1]
    return (pan if math.isfinite(pan) else reached.pan, tilt if math.isfinite(tilt) else reached.tilt)


@dataclass(frozen=True, eq=False)
class _View:
    stamp: float
    state: HeadState
    features: Future[StereoFeatures]


class _Collector:
    """SIFT of the views and matching of the saccades on ``workers`` threads; records appended in order, durably.

    OpenCV's SIFT and numpy's matrix work release the GIL, so views and saccades run in parallel; every
    record is still appended (and fsynced, with a path) in saccade order, and each thread has its own
    :class:`~saccade_learner.matching.FeatureExtractor` built from the same parameters.
    """

    def __init__(self, extractor: FeatureExtractor, match_options: MatchOptions | None, samples_path: str | Path | None,
                 metadata: Callable[[tuple[int, int] | None], SampleSetMetadata],
                 on_saccade: Callable[[int, SaccadeRecord], None] | None, workers: int) -> None:  # fmt: skip
        self.extractor, self.match_options = extractor, match_options
        self.samples_path, self.metadata, self.on_saccade = samples_path, metadata, on_saccade
        self.records: list[SaccadeRecord] = []
        self.skipped: list[str] = []
        self.writer: SampleSetWriter | None = None
        self.size: tuple[int, int] | None = None
        self.n_views = 0
        self.workers = max(1, int(workers))
        self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="bag_learning")
        self._local = threading.local()
        self._pending: deque[Future[SaccadeRecord]] = deque()

    def _stereo(self, pair: StereoPair) -> StereoFeatures:
        extractor = getattr(self._local, "extractor", None)
        if extractor is None:
            extractor = self._local.extractor = self.extractor if self.workers == 1 else type(self.extractor)(self.extractor.params)
        return extractor.stereo(pair)

    def view(self, stamp: float, left: _Frame, right: _Frame, state: HeadState) -> _View | None:
        """A stereo pair's SIFT features, started (``None``, noted in :attr:`skipped`, when its pixels cannot be decoded)."""
        try:
            left_px, right_px = _pixels(left), _pixels(right)
        except BagError as err:
            self.skipped.append(f"view skipped: {err}")
            return None
        self.n_views += 1
        self.size = (int(left_px.shape[1]), int(left_px.shape[0]))
        return _View(stamp, state, self._pool.submit(self._stereo, StereoPair(left=left_px, right=right_px, stamp=stamp, state=state)))

    def saccade(self, before: _View, after: _View, target: tuple[float, float], stamp: float, kind: int,
                states: tuple[HeadState, HeadState] | None = None) -> None:  # fmt: skip
        """Match one saccade (states: the views' unless given); its record is appended once all before it are."""
        start, end = states if states is not None else (None, None)

        def match() -> SaccadeRecord:
            motion = match_saccade(before.features.result(), after.features.result(), start, end, options=self.match_options)
            return motion.to_record(target=target, stamp=stamp, kind=kind)

        self._pending.append(self._pool.submit(match))
        self._drain(keep=2 * self.workers)

    def _drain(self, keep: int) -> None:
        while len(self._pending) > keep or (self._pending and self._pending[0].done()):
            record = self._pending.popleft().result()
            if self.samples_path is not None and self.writer is None:
                self.writer = SampleSetWriter(self.samples_path, self.metadata(self.size))
            if self.writer is not None:
                self.writer.append(record)
            self.records.append(record)
            if self.on_saccade is not None:
                self.on_saccade(len(self.records) - 1, record)

    def finish(self) -> None:
        """Wait for and append every started saccade."""
        self._drain(keep=0)

    def close(self) -> None:
        """Stop the threads (after :meth:`finish`, or dropping what is unfinished on an error) and close the file."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        if self.writer is not None:
            self.writer.close()


def _by_joint_states(pairs: Iterator[tuple[float, _Frame, _Frame]], first: _Pass1, criteria: SettleCriteria, out: _Collector) -> None:
    choose = _view_chooser(first.runs, criteria)
    previous: tuple[int, _View] | None = None
    for stamp, left, right in pairs:
        run = choose(stamp)
        if run is None or (previous is not None and run <= previous[0]):
            continue
        view = out.view(stamp, left, right, first.runs[run].state)
        if view is None:
            continue
        if previous is not None:
            if run != previous[0] + 1:
                out.skipped.append(f"no settled stereo pair at the {run - previous[0] - 1} state(s) before {stamp:.3f} s: saccade joined across them")
            target = _target_between(first.commands, previous[1].stamp, stamp, view.state)
            out.saccade(previous[1], view, target, stamp, KIND_EXPLORE)
        previous = (run, view)


def _by_records(pairs: Iterator[tuple[float, _Frame, _Frame]], first: _Pass1, criteria: SettleCriteria, out: _Collector) -> None:
    tolerance = criteria.pair_tolerance_s
    needed: dict[float, list[int]] = {}
    for k, s in enumerate(first.saccades):
        needed.setdefault(s["start_stamp"], []).append(k)
        needed.setdefault(s["end_stamp"], []).append(k)
    keys = sorted(needed)
    views: dict[int, dict[str, _View]] = {}
    done = 0
    for stamp, left, right in pairs:
        at = bisect.bisect_left(keys, stamp - tolerance)
        if at >= len(keys) or abs(keys[at] - stamp) > tolerance:
            continue
        key = keys.pop(at)
        view = out.view(stamp, left, right, HeadState(math.nan, math.nan))
        for k in needed.pop(key):
            if view is not None:
                views.setdefault(k, {})["start" if abs(first.saccades[k]["start_stamp"] - key) <= tolerance else "end"] = view
        while done < len(first.saccades) and len(views.get(done, {})) == 2:
            s, pair = first.saccades[done], views.pop(done)
            out.saccade(pair["start"], pair["end"], s["target"], s["end_stamp"], s["kind"], (HeadState(*s["start"]), HeadState(*s["end"])))
            done += 1
    for k in range(done, len(first.saccades)):
        out.skipped.append(f"saccade record {k} (start {first.saccades[k]['start_stamp']:.3f} s): its stereo pairs are not in the bag")


def learn_from_bag(
    bag: str | Path | Sequence[str | Path],
    samples_path: str | Path | None = None,
    *,
    topics: BagTopics | None = None,
    criteria: SettleCriteria | None = None,
    segmentation: str = "auto",
    match_options: MatchOptions | None = DEFAULT_MATCH_OPTIONS,
    extractor: FeatureExtractor | None = None,
    metadata: SampleSetMetadata | None = None,
    model_path: str | Path | None = None,
    model_params: dict[str, Any] | None = None,
    recover: bool = False,
    on_saccade: Callable[[int, SaccadeRecord], None] | None = None,
    workers: int = 1,
) -> BagLearningResult:
    """Build the sample set of the exploration recorded in ``bag`` (and train a model if ``model_path``).

    ``samples_path``: a new sample-set file, appended saccade by saccade (None: in memory only).
    ``model_params``: :class:`~saccade_learner.forward_model.ForwardModel` arguments; ``n_prototypes``
    is capped at the number of samples. ``workers``: threads for SIFT and matching [1]; the records
    do not depend on it (on a loaded 2-core machine 2 threads gained nothing; idle cores may). With ``segmentation="auto"``, a bag whose Saccade records
    name no stereo pair of the bag is segmented by its joint states instead. Raises
    :class:`~saccade_bag.reader.BagError` for a bag that lacks the topics or cannot be read.
    """
    if segmentation not in ("auto", "saccades", "joint_states"):
        raise ValueError(f"segmentation must be 'auto', 'saccades' or 'joint_states', got {segmentation!r}")
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    started = time.monotonic()
    criteria = criteria if criteria is not None else SettleCriteria()
    reader = BagReader(bag, recover=recover)
    topics = (topics if topics is not None else BagTopics()).resolve(reader)
    info = reader.topics.get(topics.saccades)
    has_records = info is not None and info.type == SACCADE_TYPE and info.message_count > 0
    if segmentation == "saccades" and not has_records:
        raise BagError(f"segmentation 'saccades' needs {SACCADE_TYPE} records on {topics.saccades!r}; the bag has none")
    mode = "saccades" if segmentation == "saccades" or (segmentation == "auto" and has_records) else "joint_states"
    first = _first_pass(reader, topics, criteria, use_records=mode == "saccades")
    counter = [0]

    def meta(size: tuple[int, int] | None) -> SampleSetMetadata:
        return metadata if metadata is not None else SampleSetMetadata(image_size=size, extra={"bag": [str(p) for p in reader.paths], "segmentation": mode})

    out = _Collector(extractor if extractor is not None else FeatureExtractor(), match_options, samples_path, meta, on_saccade, workers)
    try:
        if mode == "saccades":
            _by_records(_stereo_pairs(reader, topics, criteria.pair_tolerance_s, counter), first, criteria, out)
            out.finish()
            if not out.records and segmentation == "auto":
                out.skipped = [f"none of the {len(first.saccades)} Saccade records names a stereo pair of the bag: segmented by the joint states instead"]
                mode, counter[0] = "joint_states", 0
        if mode == "joint_states":
            _by_joint_states(_stereo_pairs(reader, topics, criteria.pair_tolerance_s, counter), first, criteria, out)
        out.finish()
    finally:
        out.close()
    records, skipped, size, n_views = out.records, out.skipped, out.size, out.n_views
    if skipped:
        more = f" (and {len(skipped) - 5} more)" if len(skipped) > 5 else ""
        warnings.warn("; ".join(skipped[:5]) + more, stacklevel=2)
    sample_set = SampleSet(records, SampleSetMetadata(image_size=size))
    trained = None
    if model_path is not None and sample_set.n_samples:
        from saccade_learner.forward_model import ForwardModel

        params = dict(model_params or {})
        params["n_prototypes"] = min(int(params.get("n_prototypes", 16000)), sample_set.n_samples)
        trained = ForwardModel(**params).fit(sample_set.inputs, sample_set.outputs).save(model_path)
    ok = bool(records)
    return BagLearningResult(
        samples=sample_set, n_saccades=len(records), n_samples=sample_set.n_samples, n_views=n_views, n_images=counter[0],
        segmentation=mode, skipped=tuple(skipped), seconds=time.monotonic() - started, bag_seconds=reader.duration_s,
        samples_path=None if samples_path is None else Path(samples_path), model_path=trained, success=ok,
        message=f"{len(records)} saccades, {sample_set.n_samples} samples from {n_views} settled views" if ok else "no saccade found in the bag",
    )  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """``learn_from_bag BAG -o SAMPLES [--model MODEL] ...``."""
    p = argparse.ArgumentParser(prog="learn_from_bag", description="Build a sample set (and a forward model) from an exploration bag, offline.")
    p.add_argument("bag", nargs="+", help="an .mcap file, split files, or a rosbag2 bag directory")
    p.add_argument("-o", "--output", required=True, help="sample-set file to write (must not exist)")
    p.add_argument("--model", help="also train a forward model and save it here")
    p.add_argument("--prototypes", type=int, default=16000, help="K-means prototypes K of the model [16000, capped at the samples]")
    p.add_argument("--segmentation", choices=["auto", "saccades", "joint_states"], default="auto")
    p.add_argument("--ratio", type=float, default=0.6, help="Lowe's ratio for the matches [0.6]; 0: mutual checks only (the paper)")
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
            args.bag, args.output, topics=topics, segmentation=args.segmentation, recover=args.recover,
            criteria=SettleCriteria(tolerance_deg=args.tolerance, settle_s=args.settle),
            match_options=MatchOptions(ratio=args.ratio) if args.ratio > 0 else MatchOptions(),
            model_path=args.model, model_params={"n_prototypes": args.prototypes}, workers=args.workers,
            on_saccade=lambda k, r: print(f"saccade {k}: {r.n_samples} motion vectors", flush=True),
        )  # fmt: skip
    except (BagError, OSError, ValueError) as err:
        print(f"learn_from_bag: {err}", file=sys.stderr)
        return 2
    print(f"learn_from_bag: {result.message} ({result.segmentation}) in {result.seconds:.1f} s "
          f"for {result.bag_seconds:.1f} s of bag -> {args.output}{' and ' + str(result.model_path) if result.model_path else ''}")  # fmt: skip
    return 0 if result.success else 1


if __name__ == "__main__":
    raise SystemExit(main())
