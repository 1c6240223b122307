"""Sample sets: the exploration trajectory and the motion vectors (paper eq. 3) of every saccade, crash-safe on disk.

A sample set holds, per saccade ``t``: the measured states ``s(t)``, ``s(t+1)`` (degrees), the
commanded target, a stamp, a kind (exploration or centring) and the matched feature positions
``p_l(t), p_r(t), p_l(t+1), p_r(t+1)`` in **centred pixels**. One motion vector is then the 8-D input
``a = (s(t), s(t+1), p_l(t), p_r(t))`` and the 4-D output ``u = (p_l(t+1), p_r(t+1))``.

File format (version 2, little-endian), a single append-only file of framed records::

    header  = b"SACSAMP\\0" | u32 version | u32 json_length | u32 crc32(json) | json metadata (UTF-8)
    record  = b"SREC" | u32 payload_length | u32 crc32(payload) | payload
    payload = u32 saccade_index | u8 kind | u8 0 | u16 n_rejected | u32 n | f64 stamp | f64[2] start
              | f64[2] target | f64[2] end | f64[n, 8] points

``n_rejected`` counts the vectors matched but not explained by the saccade (see
:class:`~saccade_core.saccade_record.SaccadeRecord`; at most 65535 are counted). Version 1 files (the
same layout, with three pad bytes where version 2 has ``u8 0 | u16 n_rejected``) are read with
``n_rejected = 0``, and a writer resuming one appends version-1 records.

:class:`SampleSetWriter` writes the header atomically, then appends each saccade with one write and
an ``fsync``, so a run killed mid-way keeps every completed saccade. Reading, resuming and
:mod:`saccade_model.salvage` classify each record with one scan
(:mod:`saccade_model.sample_frames`) and agree on every file:

- a torn last record (a write cut short: its frame declares more bytes than the file holds, and
  those fail its CRC) is dropped: :meth:`SampleSet.load` warns (:class:`TornRecordWarning`; raises
  with ``strict=True``) and keeps the earlier records; a resuming writer cuts it off, saying so.
- a record whose marker or length field alone is damaged, its payload passing its CRC, is kept:
  :meth:`SampleSet.load` warns (:class:`RepairedRecordWarning`; raises with ``strict=True``); a
  resuming writer rewrites the damaged field (the only bytes it ever rewrites), saying so.
- any other damage (bad magic, version, a payload failing its CRC, garbage) raises
  :class:`SampleSetError` naming the file, the record and the offset, and the salvage command that
  copies every intact saccade.
"""

from __future__ import annotations

import fcntl
import json
import os
import struct
import warnings
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

import numpy as np
import numpy.typing as npt

from saccade_core.atomic import atomic_write, fsync_directory
from saccade_core.saccade_record import KIND_CENTER, KIND_EXPLORE, SaccadeRecord
from saccade_model.sample_frames import RECORD_MARK, Frame, frame_field_bytes, scan_frames

__all__ = [
    "FORMAT_VERSION",
    "KIND_CENTER",
    "KIND_EXPLORE",
    "SaccadeRecord",
    "SampleSet",
    "SampleSetError",
    "SampleSetMetadata",
    "RepairedRecordWarning",
    "SampleSetWriter",
    "TornRecordWarning",
]

FORMAT_VERSION = 2
_READABLE_VERSIONS = (1, 2)

_MAGIC = b"SACSAMP\x00"
_HEADER = struct.Struct("<III")  # version, json length, json crc32
_FRAME = struct.Struct("<II")  # payload length, payload crc32
_PAYLOAD_HEAD = struct.Struct("<IBxHId6d")  # index, kind, n_rejected (version 2; pad in 1), n, stamp, start, target, end
_MAX_REJECTED = 0xFFFF
_POINT_BYTES = 8 * 8

FloatArray = npt.NDArray[np.float64]


class SampleSetError(ValueError):
    """A sample-set file (or record) is unreadable, damaged or of another format version."""


class TornRecordWarning(UserWarning):
    """The last record of a sample-set file was cut short (a killed writer); it was dropped."""


class RepairedRecordWarning(UserWarning):
    """A record's marker or length field is damaged and its payload passes its CRC: the record was kept."""


@dataclass(frozen=True)
class SampleSetMetadata:
    """What a sample set was recorded with: rig and scene names (or file paths), seed, image size, anything else."""

    rig: str = ""
    scene: str = ""
    seed: int | None = None
    image_size: tuple[int, int] | None = None  # (width, height) [px]
    extra: Mapping[str, Any] = field(default_factory=dict)  # JSON-serialisable

    def to_json(self) -> str:
        """The metadata as a JSON document (raises ``ValueError`` when ``extra`` is not JSON-serialisable)."""
        doc = {
            "rig": self.rig,
            "scene": self.scene,
            "seed": self.seed,
            "image_size": None if self.image_size is None else [int(v) for v in self.image_size],
            "extra": dict(self.extra),
        }
        try:
            return json.dumps(doc, sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as err:
            raise ValueError(f"sample-set metadata is not JSON-serialisable: {err}") from err

    @classmethod
    def from_json(cls, text: str) -> SampleSetMetadata:
        """Inverse of :meth:`to_json`; raises ``ValueError`` on a malformed document."""
        doc = json.loads(text)
        if not isinstance(doc, dict):
            raise ValueError(f"metadata must be a JSON object, got {type(doc).__name__}")
        size = doc.get("image_size")
        return cls(
            rig=str(doc.get("rig", "")),
            scene=str(doc.get("scene", "")),
            seed=None if doc.get("seed") is None else int(doc["seed"]),
            image_size=None if size is None else (int(size[0]), int(size[1])),
            extra=dict(doc.get("extra", {})),
        )


def _encode_header(metadata: SampleSetMetadata) -> bytes:
    text = metadata.to_json().encode("utf-8")
    return _MAGIC + _HEADER.pack(FORMAT_VERSION, len(text), zlib.crc32(text)) + text


def _encode_record(index: int, record: SaccadeRecord, version: int = FORMAT_VERSION) -> bytes:
    assert record.target is not None  # set by __post_init__
    rejected = min(record.n_rejected, _MAX_REJECTED) if version >= 2 else 0
    payload = (
        _PAYLOAD_HEAD.pack(index, record.kind, rejected, record.n_samples, record.stamp, *record.start, *record.target, *record.end)
        + np.ascontiguousarray(record.points, dtype="<f8").tobytes()
    )
    return RECORD_MARK + _FRAME.pack(len(payload), zlib.crc32(payload)) + payload


def _decode_payload(payload: bytes, expected_index: int, where: str, version: int = FORMAT_VERSION) -> SaccadeRecord:
    if len(payload) < _PAYLOAD_HEAD.size:
        raise SampleSetError(f"{where}: payload of {len(payload)} bytes is shorter than its {_PAYLOAD_HEAD.size}-byte head")
    index, kind, rejected, n, stamp, *states = _PAYLOAD_HEAD.unpack_from(payload)
    rejected = rejected if version >= 2 else 0
    if index != expected_index:
        raise SampleSetError(f"{where}: saccade index {index}, expected {expected_index} (records out of order)")
    if len(payload) != _PAYLOAD_HEAD.size + n * _POINT_BYTES:
        raise SampleSetError(f"{where}: payload of {len(payload)} bytes does not hold the {n} motion vectors it declares")
    points = np.frombuffer(payload, dtype="<f8", offset=_PAYLOAD_HEAD.size).reshape(n, 8)
    try:
        values = np.array(states, dtype=np.float64)
        return SaccadeRecord(start=values[0:2], target=values[2:4], end=values[4:6], points=points, stamp=stamp, kind=kind, n_rejected=rejected)
    except ValueError as err:
        raise SampleSetError(f"{where}: invalid contents: {err}") from err


@dataclass(frozen=True)
class _Parsed:
    version: int
    metadata: SampleSetMetadata
    records: tuple[SaccadeRecord, ...]
    valid_end: int  # byte offset after the last record kept
    torn: Frame | None  # a torn last record (a write cut short), dropped
    repaired: tuple[tuple[int, Frame], ...]  # (saccade, frame) of records with one damaged frame field: kept


def _header(path: Path, data: bytes) -> tuple[int, SampleSetMetadata, int]:
    """The format version, the metadata and where the records begin; :class:`SampleSetError` when the header is not a
    sample set's or damaged."""
    fixed = len(_MAGIC) + _HEADER.size
    if len(data) < len(_MAGIC) or data[: len(_MAGIC)] != _MAGIC:
        raise SampleSetError(f"{path}: not a sample-set file (starts with {data[: len(_MAGIC)]!r}, expected magic {_MAGIC!r})")
    if len(data) < fixed:
        raise SampleSetError(f"{path}: truncated header ({len(data)} bytes, the fixed header has {fixed})")
    version, json_length, json_crc = _HEADER.unpack_from(data, len(_MAGIC))
    if version not in _READABLE_VERSIONS:
        raise SampleSetError(f"{path}: sample-set format version {version}, this reader supports versions {', '.join(map(str, _READABLE_VERSIONS))}")
    text = data[fixed : fixed + json_length]
    if len(text) != json_length:
        raise SampleSetError(f"{path}: truncated header (metadata of {json_length} bytes, {len(text)} present)")
    if zlib.crc32(text) != json_crc:
        raise SampleSetError(f"{path}: header metadata fails its CRC32 check (corrupt file)")
    try:
        return version, SampleSetMetadata.from_json(text.decode("utf-8")), fixed + json_length
    except (UnicodeDecodeError, ValueError, TypeError, KeyError, IndexError) as err:
        raise SampleSetError(f"{path}: malformed header metadata: {err}") from err


def _parse(path: Path, data: bytes) -> _Parsed:
    """Every record of the file; :class:`SampleSetError` for damage that loses data (a torn last record does not raise)."""
    version, metadata, offset = _header(path, data)
    records: list[SaccadeRecord] = []
    repaired: list[tuple[int, Frame]] = []
    for frame in scan_frames(data, offset):
        where = f"{path}: record {len(records)} at byte {frame.offset}"
        if frame.status == "damaged":
            raise SampleSetError(f"{where}: {frame.reason}: corrupt file; python -m saccade_model.salvage {path} OUT.samples copies every intact saccade")
        if frame.status == "torn":
            return _Parsed(version, metadata, tuple(records), offset, frame, tuple(repaired))
        if frame.status == "repaired":
            repaired.append((len(records), frame))
        records.append(_decode_payload(data[frame.payload_slice], len(records), where, version))
        offset = frame.end
    return _Parsed(version, metadata, tuple(records), offset, None, tuple(repaired))


def _torn_message(path: Path, parsed: _Parsed) -> str:
    assert parsed.torn is not None
    torn = parsed.torn
    return f"{path}: last record (saccade {len(parsed.records)}) at byte {torn.offset} is torn, {torn.end - torn.offset} bytes: {torn.reason}"


def _repair_message(path: Path, index: int, frame: Frame) -> str:
    return f"{path}: record {index} at byte {frame.offset}: {frame.describe()}"


def _read(path: str | os.PathLike[str]) -> tuple[Path, bytes]:
    file = Path(path)
    try:
        return file, file.read_bytes()
    except OSError as err:
        raise SampleSetError(f"{file}: cannot read sample set: {err}") from err


class SampleSet:
    """An in-memory sample set: records of saccades plus metadata, with the array views the learner needs."""

    def __init__(self, records: Iterable[SaccadeRecord] = (), metadata: SampleSetMetadata | None = None) -> None:
        self.metadata = metadata if metadata is not None else SampleSetMetadata()
        self._records = tuple(records)
        for k, record in enumerate(self._records):
            if not isinstance(record, SaccadeRecord):
                raise TypeError(f"record {k} is a {type(record).__name__}, expected SaccadeRecord")
        counts = np.array([r.n_samples for r in self._records], dtype=np.int64)
        self._saccade_index = np.repeat(np.arange(len(self._records), dtype=np.int64), counts)
        self._points = np.vstack([r.points for r in self._records]) if self._records else np.empty((0, 8))
        self._start = np.array([r.start for r in self._records]).reshape(-1, 2)
        self._end = np.array([r.end for r in self._records]).reshape(-1, 2)
        for array in (self._saccade_index, self._points, self._start, self._end):
            array.setflags(write=False)

    def __repr__(self) -> str:
        return f"SampleSet(n_saccades={self.n_saccades}, n_samples={self.n_samples}, metadata={self.metadata!r})"

    @property
    def records(self) -> tuple[SaccadeRecord, ...]:
        """The saccade records in order."""
        return self._records

    @property
    def n_saccades(self) -> int:
        """Number of saccades ``S``."""
        return len(self._records)

    @property
    def n_samples(self) -> int:
        """Number of motion vectors ``N`` over all saccades."""
        return int(self._points.shape[0])

    @property
    def saccade_index(self) -> npt.NDArray[np.int64]:
        """``(N,)`` index of the saccade each motion vector came from."""
        return self._saccade_index

    @property
    def points(self) -> FloatArray:
        """``(N, 8)`` centred pixels ``p_l(t), p_r(t), p_l(t+1), p_r(t+1)``."""
        return self._points

    @property
    def inputs(self) -> FloatArray:
        """``(N, 8)`` inputs ``(s(t), s(t+1), p_l(t), p_r(t))``: degrees, then centred pixels."""
        return np.hstack([self._start[self._saccade_index], self._end[self._saccade_index], self._points[:, :4]])

    @property
    def outputs(self) -> FloatArray:
        """``(N, 4)`` outputs ``(p_l(t+1), p_r(t+1))`` in centred pixels."""
        return np.array(self._points[:, 4:])

    @property
    def start_states(self) -> FloatArray:
        """``(S, 2)`` measured ``s(t)`` of each saccade [deg]."""
        return self._start

    @property
    def end_states(self) -> FloatArray:
        """``(S, 2)`` measured ``s(t+1)`` of each saccade [deg]."""
        return self._end

    @property
    def states(self) -> FloatArray:
        """``(S+1, 2)`` trajectory [deg]: the start of the first saccade, then the end of every saccade."""
        if not self._records:
            return np.empty((0, 2))
        return np.vstack([self._start[:1], self._end])

    def subset(self, saccades: slice | Sequence[int] | npt.NDArray[np.integer[Any]] | npt.NDArray[np.bool_]) -> SampleSet:
        """A new sample set of the chosen saccades (a slice, indices or a boolean mask over saccades), renumbered from 0."""
        chosen = np.arange(self.n_saccades)[saccades]
        return SampleSet((self._records[int(k)] for k in np.atleast_1d(chosen)), self.metadata)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the whole set to ``path`` atomically (temporary file, fsync, ``os.replace``)."""
        header = _encode_header(self.metadata)

        def write(stream: BinaryIO) -> None:
            stream.write(header)
            for index, record in enumerate(self._records):
                stream.write(_encode_record(index, record))

        return atomic_write(path, write)

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, strict: bool = False) -> SampleSet:
        """Read and validate a sample-set file.

        A torn last record (the writer was killed during an append) is dropped with a
        :class:`TornRecordWarning`; a record whose marker or length field alone is damaged is kept with
        a :class:`RepairedRecordWarning`; both raise :class:`SampleSetError` when ``strict``. Everything
        else that is wrong raises :class:`SampleSetError` naming the file and, for a record, its index and offset.
        """
        file, data = _read(path)
        parsed = _parse(file, data)
        for index, frame in parsed.repaired:
            message = _repair_message(file, index, frame) + "; kept"
            if strict:
                raise SampleSetError(message)
            warnings.warn(message, RepairedRecordWarning, stacklevel=2)
        if parsed.torn is not None:
            message = _torn_message(file, parsed) + f"; kept the {len(parsed.records)} complete saccades"
            if strict:
                raise SampleSetError(message)
            warnings.warn(message, TornRecordWarning, stacklevel=2)
        return cls(parsed.records, parsed.metadata)


class SampleSetWriter:
    """Appends saccades to a sample-set file, durably and without rewriting what is already on disk.

    ``resume=False`` creates a new file (``FileExistsError`` if ``path`` exists) whose header is written
    atomically. ``resume=True`` continues an existing file: it is validated, a torn last record is cut
    off, the damaged marker or length field of an intact record is rewritten (each with a warning saying
    so), and ``metadata`` (if given) must equal the file's. The file is locked (``flock``) against a
    second writer for the writer's lifetime.
    """

    def __init__(self, path: str | os.PathLike[str], metadata: SampleSetMetadata | None = None, *, resume: bool = False) -> None:
        self.path = Path(path)
        self._fd: int | None = None
        if not resume:
            if self.path.exists():
                raise FileExistsError(f"{self.path}: sample set exists; pass resume=True to append to it")
            header = _encode_header(metadata if metadata is not None else SampleSetMetadata())

            def write(stream: BinaryIO) -> None:
                stream.write(header)

            atomic_write(self.path, write)
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        except OSError as err:
            raise SampleSetError(f"{self.path}: cannot open sample set for appending: {err}") from err
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # one writer per file; released on close, exit or kill
        except OSError as err:
            os.close(fd)
            raise SampleSetError(f"{self.path}: another SampleSetWriter is appending to this file") from err
        try:
            # validated under the lock, so that no other writer is mid-append while a torn tail is cut
            file, data = _read(self.path)
            parsed = _parse(file, data)
            if resume and metadata is not None and metadata.to_json() != parsed.metadata.to_json():
                raise ValueError(f"{self.path}: metadata {metadata!r} differs from the file's {parsed.metadata!r}")
            self._mend(parsed)
        except BaseException:
            os.close(fd)
            raise
        self.metadata = parsed.metadata
        self.version = parsed.version  # a resumed version-1 file gets version-1 records
        self._n_saccades = len(parsed.records)
        self._fd = fd
        fsync_directory(self.path.parent if str(self.path.parent) else Path("."))

    def _mend(self, parsed: _Parsed) -> None:
        """Before appending (under the lock): cut a torn last record off, rewrite the damaged field of a repaired one."""
        for index, frame in parsed.repaired:
            offset, fix = frame_field_bytes(frame)
            fd = os.open(self.path, os.O_WRONLY)  # not the O_APPEND descriptor: pwrite would append there
            try:
                os.pwrite(fd, fix, offset)
                os.fsync(fd)
            finally:
                os.close(fd)
            warnings.warn(
                f"{_repair_message(self.path, index, frame)}: the {frame.field} field is rewritten before resuming", RepairedRecordWarning, stacklevel=3
            )
        if parsed.torn is not None:
            os.truncate(self.path, parsed.valid_end)
            warnings.warn(f"{_torn_message(self.path, parsed)}: cut off before resuming", TornRecordWarning, stacklevel=3)

    @staticmethod
    def check_appendable(path: str | os.PathLike[str]) -> None:
        """Refuse (:class:`SampleSetError`, quoting none of its bytes) an existing file that is no sample set or that
        another writer (an exploration, an observation, ``bag_learning``: any process) is appending to; a path that does
        not exist passes."""
        file = Path(path)
        try:
            fd = os.open(file, os.O_RDONLY | os.O_NONBLOCK)
        except FileNotFoundError:
            return
        except OSError as err:
            raise SampleSetError(f"{file}: cannot open sample set: {err.strerror}") from err
        try:
            if os.pread(fd, len(_MAGIC), 0) != _MAGIC:
                raise SampleSetError(f"{file}: not a sample-set file; only a sample set can be appended to")
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)  # taken only while no writer holds its exclusive lock
            except OSError as err:
                raise SampleSetError(
                    f"{file}: another writer is appending to this sample set (an exploration, an observation or bag_learning); name another file"
                ) from err
        finally:
            os.close(fd)

    @property
    def n_saccades(self) -> int:
        """Saccades safely on disk."""
        return self._n_saccades

    def append(self, record: SaccadeRecord) -> int:
        """Append one saccade durably (one write, then fsync); returns its saccade index."""
        if self._fd is None:
            raise ValueError(f"{self.path}: writer is closed")
        if not isinstance(record, SaccadeRecord):
            raise TypeError(f"append expects a SaccadeRecord, got {type(record).__name__}")
        frame = memoryview(_encode_record(self._n_saccades, record, self.version))
        while frame:
            written = os.write(self._fd, frame)
            frame = frame[written:]
        os.fsync(self._fd)
        self._n_saccades += 1
        return self._n_saccades - 1

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> SampleSetWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
