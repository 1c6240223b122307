"""Write rosbag2-compatible MCAP bags: profile ``ros2``, ``ros2msg`` schemas, ``cdr`` messages.

:class:`BagWriter` takes already-serialised CDR messages (a recorder writes the bytes it received,
untouched) and writes them chunked and compressed (``zstd``, ``lz4`` or none), with message
indexes, chunk indexes, statistics and summary, so that any MCAP reader (``mcap``, ``rosbags``,
``ros2 bag``, Foxglove) opens the file. As Jazzy's rosbag2 MCAP storage plugin writes them, each
channel carries the metadata ``offered_qos_profiles`` (the publishers' QoS, rosbag2's YAML) and
``topic_type_hash`` (the type's RIHS01 type description hash), and each file a ``rosbag2`` metadata
record (the bag's metadata, format :data:`METADATA_VERSION`, with each topic's
``type_description_hash``).

Crash safety: a chunk is written to the file (one ``write`` system call, no user-space buffer) as soon
as it holds ``chunk_size`` bytes or ``chunk_interval`` seconds of messages, so a writer killed hard
loses at most the chunk in progress; :mod:`saccade_bag.reader` recovers everything before it.

Splitting: with ``split_size`` (bytes) or ``split_duration`` (seconds) the bag continues in a new file
when the current one is full; every file is a complete MCAP file with all schemas and channels.
Layout: a plain ``path`` (``run.mcap``) is one file, or ``run_0.mcap``, ``run_1.mcap``, ... when split;
``rosbag2_dir=True`` makes ``path`` a rosbag2 bag directory holding ``<name>_0.mcap``, ... and the
``metadata.yaml`` (format version 8) that ``ros2 bag`` and ``rosbags`` need to open a directory.
Pure: no ROS imports.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

import yaml
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from saccade_bag.schemas import installed_type_hash, message_definition, normalise_type
from saccade_core.validation import integer, optional, positive_number

__all__ = ["COMPRESSIONS", "METADATA_VERSION", "BagSummary", "BagWriter", "TopicSpec", "rosbag2_metadata"]

COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
METADATA_VERSION = 9  # rosbag2 metadata.yaml format version, Jazzy's (QoS policies by name; rosbags reads it)
LIBRARY = "saccade_bag 0.1.0"


@dataclass(frozen=True)
class TopicSpec:
    """A topic of a bag: name, type (``pkg/msg/Type``), its ``ros2msg`` schema text, the publishers' QoS (rosbag2 YAML)
    and the type's RIHS01 hash (``""``: unknown)."""

    name: str
    type: str
    schema_text: str
    offered_qos_profiles: str = ""
    type_description_hash: str = ""


@dataclass(frozen=True)
class BagSummary:
    """What :meth:`BagWriter.close` wrote: files, messages per topic, first and last log time [ns since epoch]."""

    paths: tuple[Path, ...]
    message_counts: Mapping[str, int]
    start_ns: int
    end_ns: int
    bytes_written: int

    @property
    def message_count(self) -> int:
        """Messages over all topics and files."""
        return sum(self.message_counts.values())

    @property
    def duration_s(self) -> float:
        """Seconds from the first to the last message."""
        return max(0, self.end_ns - self.start_ns) / 1e9


class _FileSink:
    """An unbuffered binary sink: every ``write`` reaches the OS at once (a SIGKILL loses nothing written)."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._position = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._position += len(data)
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        """Nothing is buffered."""

    def close(self, fsync: bool = False) -> None:
        if self._fd >= 0:
            if fsync:
                os.fsync(self._fd)
            os.close(self._fd)
            self._fd = -1


@dataclass
class _FileState:
    path: Path
    sink: _FileSink
    mcap: McapWriter
    channel_ids: dict[str, int] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    chunk_start_ns: int | None = None


def _qos_list(text: str) -> object:
    """The channel's QoS YAML as metadata.yaml format 9 holds it: a list (``[]`` for none or unreadable text)."""
    try:
        docs = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return docs if isinstance(docs, list) else []


def _duration(ns: int) -> dict[str, int]:
    return {"nanoseconds": int(ns)}


def rosbag2_metadata(files: Sequence[tuple[str, Mapping[str, int], int, int]], topics: Mapping[str, TopicSpec], compression: str) -> dict[str, object]:
    """rosbag2's ``metadata.yaml`` document (format :data:`METADATA_VERSION`).

    ``files`` lists ``(relative path, messages per topic, start_ns, end_ns)`` per file. The MCAP
    files are compressed per chunk (rosbag2's "storage" compression), so the bag-level
    ``compression_format``/``compression_mode`` are empty, as rosbag2 writes them for MCAP.
    """
    del compression  # chunk compression is internal to the MCAP storage
    totals: dict[str, int] = {name: 0 for name in topics}
    for _, counts, _, _ in files:
        for name, n in counts.items():
            totals[name] = totals.get(name, 0) + n
    starts = [s for _, c, s, _ in files if sum(c.values())]
    ends = [e for _, c, _, e in files if sum(c.values())]
    start = min(starts) if starts else 0
    end = max(ends) if ends else 0
    info = {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": _duration(max(0, end - start)),
        "starting_time": {"nanoseconds_since_epoch": int(start)},
        "message_count": int(sum(totals.values())),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": spec.name,
                    "type": spec.type,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": _qos_list(spec.offered_qos_profiles),
                    "type_description_hash": spec.type_description_hash,
                },
                "message_count": int(totals.get(spec.name, 0)),
            }
            for spec in topics.values()
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [name for name, _, _, _ in files],
        "files": [
            {
                "path": name,
                "starting_time": {"nanoseconds_since_epoch": int(s if sum(c.values()) else 0)},
                "duration": _duration(max(0, e - s) if sum(c.values()) else 0),
                "message_count": int(sum(c.values())),
            }
            for name, c, s, e in files
        ],
        "custom_data": {},
        "ros_distro": "jazzy",
    }
    return {"rosbag2_bagfile_information": info}


class BagWriter:
    """Writes serialised ROS 2 messages to an MCAP bag (one file, split files, or a rosbag2 directory).

    Parameters
    ----------
    path:
        Output file (``.mcap``) or, with ``rosbag2_dir``, the bag directory; must not exist.
    compression:
        ``"zstd"`` (default), ``"lz4"`` or ``"none"``: per-chunk compression.
    chunk_size:
        Bytes of (uncompressed) messages per chunk [1 MiB].
    chunk_interval:
        Seconds of log time after which a chunk is closed even when not full [1 s]; with
        :meth:`flush_if_due` this bounds what a hard kill can lose.
    split_size, split_duration:
        Start a new file when the current one holds this many bytes / seconds of messages (None: never).
    rosbag2_dir:
        Write a rosbag2 bag directory with ``metadata.yaml`` instead of a bare file.
    metadata:
        MCAP metadata records ``{name: {key: value}}`` written to every file (e.g. how a bag was generated).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        compression: str = "zstd",
        chunk_size: int = 1 << 20,
        chunk_interval: float | None = 1.0,
        split_size: int | None = None,
        split_duration: float | None = None,
        rosbag2_dir: bool = False,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {sorted(COMPRESSIONS)}, got {compression!r}")
        integer("chunk_size (bytes)", chunk_size, minimum=1)
        optional(positive_number, "chunk_interval", chunk_interval, unit="s")
        optional(integer, "split_size (bytes)", split_size, minimum=1)
        optional(positive_number, "split_duration", split_duration, unit="s")

        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"{self.path}: exists; bags are never overwritten")
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.chunk_interval_ns = None if chunk_interval is None else int(chunk_interval * 1e9)
        self.split_size = None if split_size is None else int(split_size)
        self.split_duration_ns = None if split_duration is None else int(split_duration * 1e9)
        self.rosbag2_dir = bool(rosbag2_dir)
        self.metadata = {str(k): {str(a): str(b) for a, b in v.items()} for k, v in (metadata or {}).items()}
        self._topics: dict[str, TopicSpec] = {}
        self._done: list[tuple[Path, dict[str, int], int, int]] = []
        self._file: _FileState | None = None
        self._closed = False
        self._bytes_done = 0
        if self.rosbag2_dir:
            parent = self.path.parent if str(self.path.parent) else Path(".")
            if not parent.is_dir():
                raise FileNotFoundError(f"{self.path}: parent directory {parent} does not exist")
            self.path.mkdir()
        self._open_next()

    # -- files -------------------------------------------------------------------------------
    def _file_path(self, index: int) -> Path:
        if self.rosbag2_dir:
            return self.path / f"{self.path.name}_{index}.mcap"
        if self.split_size is None and self.split_duration_ns is None:
            return self.path
        return self.path.with_name(f"{self.path.stem}_{index}{self.path.suffix or '.mcap'}")

    def _open_next(self) -> None:
        path = self._file_path(len(self._done))
        sink = _FileSink(path)
        writer = McapWriter(
            sink,  # type: ignore[arg-type]  # any object with write/tell/flush
            chunk_size=self.chunk_size,
            compression=COMPRESSIONS[self.compression],
            use_chunking=True,
            use_statistics=True,
            use_summary_offsets=True,
            enable_crcs=True,
        )
        writer.start(profile=Profile.ROS2, library=LIBRARY)
        state = _FileState(path=path, sink=sink, mcap=writer)
        for name, values in self.metadata.items():
            writer.add_metadata(name, values)
        self._file = state
        for spec in self._topics.values():
            self._register(state, spec)

    def _register(self, state: _FileState, spec: TopicSpec) -> None:
        schema_id = state.mcap.register_schema(spec.type, SchemaEncoding.ROS2, spec.schema_text.encode("utf-8"))
        state.channel_ids[spec.name] = state.mcap.register_channel(
            spec.name,
            MessageEncoding.CDR,
            schema_id,
            {"offered_qos_profiles": spec.offered_qos_profiles, "topic_type_hash": spec.type_description_hash},
        )
        state.counts.setdefault(spec.name, 0)

    def _finish_file(self, state: _FileState, fsync: bool) -> None:
        counts = dict(state.counts)
        start = state.start_ns or 0
        end = state.end_ns or 0
        single = {spec.name: spec for spec in self._topics.values()}
        doc = rosbag2_metadata([(state.path.name, counts, start, end)], single, self.compression)
        state.mcap.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(doc["rosbag2_bagfile_information"], sort_keys=False)})
        state.mcap.finish()
        self._bytes_done += state.sink.tell()
        state.sink.close(fsync=fsync)
        self._done.append((state.path, counts, start, end))

    # -- public ------------------------------------------------------------------------------
    @property
    def topics(self) -> Mapping[str, TopicSpec]:
        """The topics added so far."""
        return dict(self._topics)

    @property
    def bytes_written(self) -> int:
        """Bytes on disk so far (all files; the chunk in progress is not yet on disk)."""
        return self._bytes_done + (self._file.sink.tell() if self._file is not None else 0)

    def add_topic(
        self,
        topic: str,
        msg_type: str,
        schema_text: str | None = None,
        offered_qos_profiles: str = "",
        type_description_hash: str | None = None,
    ) -> TopicSpec:
        """Declare a topic of type ``msg_type`` (schema from the installed ``.msg`` files unless given; type hash from the
        installed type description unless given, ``""`` where there is none).

        Raises ``ValueError`` for a topic added twice with another type, and
        :class:`~saccade_bag.schemas.SchemaError` when no schema can be found for the type.
        """
        self._check_open()
        if not topic.startswith("/"):
            raise ValueError(f"topic names in a bag are absolute, got {topic!r}")
        norm = normalise_type(msg_type)
        known = self._topics.get(topic)
        if known is not None:
            if known.type != norm:
                raise ValueError(f"topic {topic!r} was added as {known.type}, not {norm}")
            return known
        text = schema_text if schema_text is not None else message_definition(norm)
        digest = installed_type_hash(norm) if type_description_hash is None else type_description_hash
        if digest and not digest.startswith("RIHS01_"):
            raise ValueError(f"type_description_hash of {topic!r} must be 'RIHS01_<hex>' or '', got {digest!r}")
        spec = TopicSpec(topic, norm, text, offered_qos_profiles, digest)
        self._topics[topic] = spec
        assert self._file is not None
        self._register(self._file, spec)
        return spec

    def write(self, topic: str, data: bytes | bytearray | memoryview, log_time_ns: int, publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Append one serialised message of ``topic`` (added before) received at ``log_time_ns`` [ns]."""
        self._check_open()
        state = self._file
        assert state is not None
        if topic not in state.channel_ids:
            raise KeyError(f"topic {topic!r} was not added to the bag (known: {sorted(self._topics)})")
        log_time_ns = int(log_time_ns)
        if self._needs_split(state, log_time_ns):
            self._finish_file(state, fsync=False)
            self._open_next()
            state = self._file
            assert state is not None
        if self.chunk_interval_ns is not None and state.chunk_start_ns is not None and log_time_ns - state.chunk_start_ns >= self.chunk_interval_ns:
            state.mcap.flush()  # closes the chunk in progress
            state.chunk_start_ns = None
        state.mcap.add_message(
            state.channel_ids[topic],
            log_time=log_time_ns,
            data=bytes(data),
            publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns),
            sequence=int(sequence) & 0xFFFFFFFF,
        )
        if state.chunk_start_ns is None:
            state.chunk_start_ns = log_time_ns
        state.counts[topic] = state.counts.get(topic, 0) + 1
        state.start_ns = log_time_ns if state.start_ns is None else min(state.start_ns, log_time_ns)
        state.end_ns = log_time_ns if state.end_ns is None else max(state.end_ns, log_time_ns)

    def _needs_split(self, state: _FileState, log_time_ns: int) -> bool:
        if not sum(state.counts.values()):
            return False
        if self.split_size is not None and state.sink.tell() >= self.split_size:
            return True
        return self.split_duration_ns is not None and state.start_ns is not None and log_time_ns - state.start_ns >= self.split_duration_ns

    def flush(self) -> None:
        """Write the chunk in progress to the file now."""
        self._check_open()
        assert self._file is not None
        self._file.mcap.flush()
        self._file.chunk_start_ns = None

    def flush_if_due(self, now_ns: int) -> bool:
        """Write the chunk in progress if it is older than ``chunk_interval`` at log time ``now_ns``; whether it did."""
        state = self._file
        if self._closed or state is None or state.chunk_start_ns is None or self.chunk_interval_ns is None:
            return False
        if now_ns - state.chunk_start_ns < self.chunk_interval_ns:
            return False
        self.flush()
        return True

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.path}: bag writer is closed")

    def close(self, fsync: bool = True) -> BagSummary:
        """Finish the last file (summary, indexes, footer), write ``metadata.yaml`` in rosbag2 mode; idempotent."""
        if not self._closed:
            self._closed = True
            assert self._file is not None
            self._finish_file(self._file, fsync=fsync)
            self._file = None
            if self.rosbag2_dir:
                files = [(p.name, c, s, e) for p, c, s, e in self._done]
                doc = rosbag2_metadata(files, self._topics, self.compression)
                tmp = self.path / "metadata.yaml.tmp"
                tmp.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
                os.replace(tmp, self.path / "metadata.yaml")
        return self.summary()

    def summary(self) -> BagSummary:
        """Files, counts and time range of what was written (the file in progress included)."""
        files = list(self._done)
        if self._file is not None:
            f = self._file
            files.append((f.path, dict(f.counts), f.start_ns or 0, f.end_ns or 0))
        counts: dict[str, int] = {name: 0 for name in self._topics}
        for _, c, _, _ in files:
            for name, n in c.items():
                counts[name] = counts.get(name, 0) + n
        starts = [s for _, c, s, _ in files if sum(c.values())]
        ends = [e for _, c, _, e in files if sum(c.values())]
        return BagSummary(
            paths=tuple(p for p, _, _, _ in files),
            message_counts=counts,
            start_ns=min(starts) if starts else 0,
            end_ns=max(ends) if ends else 0,
            bytes_written=self.bytes_written,
        )

    def abort(self) -> None:
        """Close the file descriptor without finishing (for tests of recovery; the file stays truncated)."""
        if not self._closed and self._file is not None:
            self._file.sink.close()
            self._closed = True
            self._file = None

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
