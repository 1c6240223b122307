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
an ``fsync``; it never rewrites bytes already on disk, so a run killed mid-way keeps every completed
saccade. :meth:`SampleSet.load` detects a torn last record (a write cut short), drops it with a
warning (or raises with ``strict=True``) and keeps the earlier records; any other damage (bad magic,
version, CRC, framing) raises :class:`SampleSetError` naming the file, the record and the offset.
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

__all__ = [
    "FORMAT_VERSION",
    "KIND_CENTER",
    "KIND_EXPLORE",
    "SaccadeRecord",
    "SampleSet",
    "SampleSetError",
    "SampleSetMetadata",
    "SampleSetWriter",
    "TornRecordWarning",
]

FORMAT_VERSION = 2
_READABLE_VERSIONS = (1, 2)

_MAGIC = b"SACSAMP\x00"
_HEADER = struct.Struct("<III")  # version, json length, json crc32
_RECORD_MARK = b"SREC"
_FRAME = struct.Struct("<II")  # payload length, payload crc32
_PAYLOAD_HEAD = struct.Struct("<IBxHId6d")  # index, kind, n_rejected (version 2; pad in 1), n, stamp, start, target, end
_MAX_REJECTED = 0xFFFF
_FRAME_SIZE = len(_RECORD_MARK) + _FRAME.size
_POINT_BYTES = 8 * 8

FloatArray = npt.NDArray[np.float64]


class SampleSetError(ValueError):
    """A sample-set file (or record) is unreadable, damaged or of another format version."""


class TornRecordWarning(UserWarning):
    """The last record of a sample-set file was cut short (a killed writer); it was dropped."""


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
    return _RECORD_MARK + _FRAME.pack(len(payload), zlib.crc32(payload)) + payload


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
        return SaccadeRecord(start=values[0:2], target=values[2:4], end=values[4:6], points=points, stamp=stamp, kind=kind,
                             n_rejected=rejected)  # fmt: skip
    except ValueError as err:
        raise SampleSetError(f"{where}: invalid contents: {err}") from err


@dataclass(frozen=True)
class _Parsed:
    version: int
    metadata: SampleSetMetadata
    records: tuple[SaccadeRecord, ...]
    valid_end: int  # byte offset after the last intact record
    torn_bytes: int  # bytes of a torn last record (0 when the file ends cleanly)


def _frame_is_intact(data: bytes, offset: int) -> bool:
    """Whether a complete record with a correct CRC starts at ``offset``."""
    if data[offset : offset + len(_RECORD_MARK)] != _RECORD_MARK or offset + _FRAME_SIZE > len(data):
        return False
    length, crc = _FRAME.unpack_from(data, offset + len(_RECORD_MARK))
    payload = data[offset + _FRAME_SIZE : offset + _FRAME_SIZE + length]
    return bool(len(payload) == length and zlib.crc32(payload) == crc)


def _parse(path: Path, data: bytes) -> _Parsed:
    fixed = len(_MAGIC) + _HEADER.size
    if len(data) < len(_MAGIC) or data[: len(_MAGIC)] != _MAGIC:
        raise SampleSetError(f"{path}: not a sample-set file (starts with {data[:len(_MAGIC)]!r}, expected magic {_MAGIC!r})")
    if len(data) < fixed:
        raise SampleSetError(f"{path}: truncated header ({len(data)} bytes, the fixed header has {fixed})")
    version, json_length, json_crc = _HEADER.unpack_from(data, len(_MAGIC))
    if version not in _READABLE_VERSIONS:
        raise SampleSetError(f"{path}: sample-set format version {version}, this reader supports versions "
                             f"{', '.join(map(str, _READABLE_VERSIONS))}")  # fmt: skip
    text = data[fixed : fixed + json_length]
    if len(text) != json_length:
        raise SampleSetError(f"{path}: truncated header (metadata of {json_length} bytes, {len(text)} present)")
    if zlib.crc32(text) != json_crc:
        raise SampleSetError(f"{path}: header metadata fails its CRC32 check (corrupt file)")
    try:
        metadata = SampleSetMetadata.from_json(text.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, TypeError, KeyError, IndexError) as err:
        raise SampleSetError(f"{path}: malformed header metadata: {err}") from err
    records: list[SaccadeRecord] = []
    offset = fixed + json_length
    while offset < len(data):
        where = f"{path}: record {len(records)} at byte {offset}"
        head = data[offset : offset + _FRAME_SIZE]
        if head[: len(_RECORD_MARK)] != _RECORD_MARK[: len(head)]:
            raise SampleSetError(f"{where}: bad record marker {head[:len(_RECORD_MARK)]!r} (expected {_RECORD_MARK!r}): corrupt file")
        length = _FRAME.unpack_from(head, len(_RECORD_MARK))[0] if len(head) == _FRAME_SIZE else None
        if length is None or offset + _FRAME_SIZE + length > len(data):
            later = data.find(_RECORD_MARK, offset + 1)
            while later != -1:
                if _frame_is_intact(data, later):
                    raise SampleSetError(f"{where}: record length field overruns intact later records: corrupt file")
                later = data.find(_RECORD_MARK, later + 1)
            return _Parsed(version, metadata, tuple(records), offset, len(data) - offset)
        crc = _FRAME.unpack_from(head, len(_RECORD_MARK))[1]
        payload = data[offset + _FRAME_SIZE : offset + _FRAME_SIZE + length]
        if zlib.crc32(payload) != crc:
            raise SampleSetError(f"{where}: payload fails its CRC32 check (corrupt record)")
        records.append(_decode_payload(payload, len(records), where, version))
        offset += _FRAME_SIZE + length
    return _Parsed(version, metadata, tuple(records), offset, 0)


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
        :class:`TornRecordWarning`, or raises :class:`SampleSetError` when ``strict``. Everything else
        that is wrong raises :class:`SampleSetError` naming the file and, for a record, its index and offset.
        """
        file, data = _read(path)
        parsed = _parse(file, data)
        if parsed.torn_bytes:
            message = (
                f"{file}: last record (saccade {len(parsed.records)}) at byte {parsed.valid_end} is torn "
                f"({parsed.torn_bytes} bytes); kept the {len(parsed.records)} complete saccades"
            )
            if strict:
                raise SampleSetError(message)
            warnings.warn(message, TornRecordWarning, stacklevel=2)
        return cls(parsed.records, parsed.metadata)


class SampleSetWriter:
    """Appends saccades to a sample-set file, durably and without rewriting what is already on disk.

    ``resume=False`` creates a new file (``FileExistsError`` if ``path`` exists) whose header is written
    atomically. ``resume=True`` continues an existing file: it is validated, a torn last record is cut
    off, and ``metadata`` (if given) must equal the file's. The file is locked (``flock``) against a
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
            if parsed.torn_bytes:
                warnings.warn(
                    f"{self.path}: dropping a torn last record of {parsed.torn_bytes} bytes before resuming",
                    TornRecordWarning,
                    stacklevel=2,
                )
                os.truncate(self.path, parsed.valid_end)
        except BaseException:
            os.close(fd)
            raise
        self.metadata = parsed.metadata
        self.version = parsed.version  # a resumed version-1 file gets version-1 records
        self._n_saccades = len(parsed.records)
        self._fd = fd
        fsync_directory(self.path.parent if str(self.path.parent) else Path("."))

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
