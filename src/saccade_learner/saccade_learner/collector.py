"""Sample sets from saccades: SIFT of the views and matching on worker threads, records appended in order.

The one ordered, pipelined matching of the project: exploration (:func:`saccade_learner.explorer.explore`,
one worker, so SIFT and matching of a saccade run while the head makes the next move), learning from a bag
(:func:`saccade_learner.bag_learning.learn_from_bag`) and the learner node observing
a live graph (its ``observe`` mode) both get settled stereo pairs and the saccades between them
(from :class:`~saccade_learner.segmentation.SaccadeSegmenter` or from recorded Saccade records).
:class:`SaccadeCollector` extracts each view's SIFT features once (the view after one saccade is the
view before the next), matches each saccade with the project's matching
(:func:`~saccade_model.matching.match_saccade`, the consensus, and the guided second look of
:mod:`saccade_model.guided`) and appends the records to a sample set in
saccade order, each fsynced, whatever order the threads finish in. A saccade that yields no motion
vector (views without features: a covered or blind camera, a surface without texture) is not
recorded: it is counted (:attr:`SaccadeCollector.n_empty`) and reported to the callbacks with index -1. OpenCV's SIFT and numpy release
the GIL, so ``workers`` threads run views and saccades in parallel. Pure: no ROS.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TypeVar

import numpy as np
import numpy.typing as npt

from saccade_core.head import HeadState, StereoPair
from saccade_core.saccade_record import KIND_EXPLORE, SaccadeRecord
from saccade_core.validation import integer
from saccade_learner.segmentation import ObservedSaccade, SettledView
from saccade_model.consensus import DEFAULT_CONSENSUS, ConsensusOptions
from saccade_model.guided import DEFAULT_GUIDED, GuidedOptions, explained_vectors
from saccade_model.matching import FeatureExtractor, MatchOptions, MotionVectors, StereoFeatures, match_saccade
from saccade_model.samples import SampleSetWriter

__all__ = ["Matched", "Pixels", "SaccadeCollector", "ViewFeatures"]

ViewFeatures = Future[StereoFeatures]  # the SIFT features of a view, being extracted
P = TypeVar("P")
Pixels = tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]
Matched = Callable[[int, SaccadeRecord, MotionVectors], None]  # called with (index, record, motion) once appended


class SaccadeCollector:
    """Features of views and records of saccades, computed on ``workers`` threads and kept in order.

    Parameters
    ----------
    extractor, match_options:
        SIFT parameters (each thread builds its own extractor from ``extractor.params``) and matching.
    open_writer:
        Called with the image size ``(width, height)`` when the first record is ready; returns the
        :class:`~saccade_model.samples.SampleSetWriter` to append to (closed by :meth:`close`).
    writer:
        Or a writer already open, to append to (the caller closes it). Neither: records are kept in
        memory only (:attr:`records`).
    on_saccade:
        Called with ``(index, record)`` after each record is appended (on the caller's thread); index -1 for
        a saccade that yielded no motion vector and was not recorded.
    workers:
        Threads for SIFT and matching (>= 1); the records do not depend on it.
    keep_records:
        Keep every record in :attr:`records` (``False``: only the count, for long explorations).
    consensus:
        Which matches a saccade explains (:func:`~saccade_model.consensus.saccade_consensus`): only those
        reach the records, the rest are counted in ``SaccadeRecord.n_rejected``. ``None`` keeps every match.
    guided:
        Match each saccade a second time where its geometry says the partners are
        (:func:`~saccade_model.guided.guided_saccade`: on each view's stereo curve, at the position the
        consensus' map predicts), adding the vectors that a whole-image uniqueness test lost; ``None``: the
        unique matches the consensus explained alone. Needs ``consensus``.

    Attributes: :attr:`records`, :attr:`n_records`, :attr:`n_empty` (saccades without motion vectors, not
    recorded), :attr:`n_views`, :attr:`image_size`, and :attr:`wait_seconds`, the time the caller spent
    blocked on unfinished matches.
    """

    def __init__(
        self,
        extractor: FeatureExtractor | None = None,
        match_options: MatchOptions | None = None,
        *,
        open_writer: Callable[[tuple[int, int] | None], SampleSetWriter] | None = None,
        on_saccade: Callable[[int, SaccadeRecord], None] | None = None,
        workers: int = 1,
        writer: SampleSetWriter | None = None,
        keep_records: bool = True,
        consensus: ConsensusOptions | None = DEFAULT_CONSENSUS,
        guided: GuidedOptions | None = DEFAULT_GUIDED,
    ) -> None:
        integer("workers", workers, minimum=1)
        if guided is not None and consensus is None:
            raise ValueError("guided matching needs the consensus' map: give consensus options or guided=None")
        self.guided = guided
        self.extractor = extractor if extractor is not None else FeatureExtractor()
        self.match_options, self.open_writer, self.on_saccade = match_options, open_writer, on_saccade
        self.consensus = consensus
        self.workers = int(workers)
        if writer is not None and open_writer is not None:
            raise ValueError("give open_writer or writer, not both")
        self.records: list[SaccadeRecord] = []
        self.keep_records = bool(keep_records)
        self.n_records = 0
        self.n_empty = 0
        self.wait_seconds = 0.0
        self.writer: SampleSetWriter | None = writer
        self._owns_writer = writer is None
        self.image_size: tuple[int, int] | None = None
        self.n_views = 0
        self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix="collector")
        self._local = threading.local()
        self._pending: deque[tuple[Future[tuple[SaccadeRecord, MotionVectors]], Matched | None]] = deque()
        self._lock = threading.RLock()  # saccade() and drain() may be called from several threads
        self._observed_views: dict[float, Future[StereoFeatures]] = {}  # by stamp, for observed()

    def _stereo(self, pair: StereoPair) -> StereoFeatures:
        extractor = getattr(self._local, "extractor", None)
        if extractor is None:
            extractor = self._local.extractor = self.extractor if self.workers == 1 else type(self.extractor)(self.extractor.params)
        return extractor.stereo(pair)

    def view(self, pair: StereoPair) -> Future[StereoFeatures]:
        """Start extracting the SIFT features of a settled stereo pair."""
        self.n_views += 1
        self.image_size = pair.image_size
        return self._pool.submit(self._stereo, pair)

    def saccade(
        self,
        before: Future[StereoFeatures],
        after: Future[StereoFeatures],
        target: tuple[float, float],
        stamp: float,
        kind: int,
        states: tuple[HeadState, HeadState] | None = None,
        *,
        then: Matched | None = None,
        keep: int | None = None,
    ) -> None:
        """Match one saccade (``states``: measured start and end, default the views'); appended once all before it are.

        ``then(index, record, motion)`` runs once it is appended (on the caller's thread; index -1: it yielded no
        motion vector and was not recorded). Afterwards at
        most ``keep`` saccades stay unfinished (default ``2 * workers``): the caller waits for the rest.
        """
        start, end = states if states is not None else (None, None)

        def match() -> tuple[SaccadeRecord, MotionVectors]:
            motion = match_saccade(before.result(), after.result(), start, end, options=self.match_options)
            if self.consensus is None:
                return motion.to_record(target=target, stamp=stamp, kind=kind), motion
            kept, n_rejected = explained_vectors(before.result(), after.result(), motion, self.consensus, self.match_options, self.guided)
            return kept.to_record(target=target, stamp=stamp, kind=kind, n_rejected=n_rejected), kept

        with self._lock:
            self._pending.append((self._pool.submit(match), then))
            self.drain(keep=2 * self.workers if keep is None else keep)

    def observed(self, saccade: ObservedSaccade[P], pixels: Callable[[P], Pixels]) -> None:
        """One saccade of a :class:`~saccade_learner.segmentation.SaccadeSegmenter`: its views and its match.

        ``pixels`` decodes a view's payload into ``(left, right)`` images (its errors propagate and no
        saccade is added). Each view is extracted once: the view after one saccade is the view before
        the next. The record is of kind explore, stamped at the second view.
        """

        def features(view: SettledView[P]) -> Future[StereoFeatures]:
            if view.stamp not in self._observed_views:
                left, right = pixels(view.payload)
                self._observed_views[view.stamp] = self.view(StereoPair(left, right, view.stamp, view.state))
            return self._observed_views[view.stamp]

        before, after = features(saccade.before), features(saccade.after)
        self._observed_views = {k: f for k, f in self._observed_views.items() if k >= saccade.before.stamp}
        self.saccade(before, after, saccade.target, saccade.after.stamp, KIND_EXPLORE)

    def append_done(self) -> int:
        """Append the records already matched, in order, without waiting; returns how many were appended."""
        with self._lock:
            return self._drain(keep=len(self._pending))

    def drain(self, keep: int = 0) -> int:
        """Append the finished records in order (waiting while more than ``keep`` are unfinished); returns how many."""
        with self._lock:
            return self._drain(keep)

    def _drain(self, keep: int) -> int:
        appended = 0
        while len(self._pending) > keep or (self._pending and self._pending[0][0].done()):
            future, then = self._pending.popleft()
            t = time.monotonic()
            record, motion = future.result()
            self.wait_seconds += time.monotonic() - t
            if len(motion) == 0:  # nothing to learn from: counted, not recorded
                index = -1
                self.n_empty += 1
            else:
                if self.open_writer is not None and self.writer is None:
                    self.writer = self.open_writer(self.image_size)
                index = self.writer.append(record) if self.writer is not None else self.n_records
                if self.keep_records:
                    self.records.append(record)
                self.n_records += 1
                appended += 1
            if self.on_saccade is not None:
                self.on_saccade(index, record)
            if then is not None:
                then(index, record, motion)
        return appended

    def finish(self) -> None:
        """Wait for and append every started saccade."""
        self.drain(keep=0)

    def close(self) -> None:
        """Stop the threads (after :meth:`finish`, or dropping what is unfinished on an error) and close the writer it
        opened (not one it was given)."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        if self.writer is not None and self._owns_writer:
            self.writer.close()
