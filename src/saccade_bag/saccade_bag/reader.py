"""Read MCAP bags (ours, rosbag2's, rosbags') and rosbag2 sqlite3 bags, with recovery of MCAP bags whose writer was killed.

:class:`BagReader` opens a bare ``.mcap`` file, several files of a split bag, or a rosbag2 bag
directory (its ``metadata.yaml`` lists the files; without one, the directory's ``*.mcap`` files are
read in natural order). It lists the topics (name, type, ``ros2msg`` schema, message count, offered
QoS) and yields the raw CDR messages in log-time order (file after file for split bags), or decodes
them (``mcap-ros2-support``'s dynamic decoder: no ROS installation needed).

sqlite3 bags. A rosbag2 directory whose ``metadata.yaml`` says ``storage_identifier: sqlite3`` (the
default storage before ROS 2 Iron, and of many public data sets) is read through ``rosbags``: the
same topics and messages, in log-time order. Such bags often carry no message definitions; the
definition is then built from the installed ``.msg`` files (:mod:`saccade_bag.schemas`), so decoding
works as for MCAP. A sqlite3 file cannot be recovered here (sqlite keeps its own journal).

Truncated bags. A finished MCAP file ends with a summary, a footer and the closing magic; a file
whose writer was killed (SIGKILL, power loss, full disk) or that was cut short has none of them.
Opening such a file raises :class:`TruncatedBagError`, a clear message naming the file, its size
and the end of the last complete record. With ``recover=True`` (command lines: ``--recover``) the
file is instead read record by record from the start: every complete record is kept, each chunk is
decompressed and checked against its CRC, and reading stops at the first incomplete or damaged
record with a :class:`TruncatedBagWarning` saying how many messages were recovered and how many
bytes were lost. Because :class:`~saccade_bag.writer.BagWriter` writes each chunk as soon as it is
full (1 MiB) or 1 s old, a killed recorder loses at most that last chunk. ``python -m
saccade_bag.reader recover BROKEN.mcap FIXED.mcap`` rewrites every intact record as a finished file,
which every MCAP tool then opens; it also passes over damage in the middle (a chunk failing its CRC)
and keeps the chunks after it. Its exit status is 0 when nothing was lost, 3 when the copy is partial
(what was lost is printed), 1 when nothing could be read. Recovered messages come in file (arrival)
order.

Damage in the middle. A record inside a file that is damaged but framed (a chunk failing its CRC, or
one that does not decompress) is passed over wherever it is met, in a finished file, a truncated one
read with ``recover=True`` and by ``recover``: the records after it are read, a
:class:`DamagedBagWarning` names the file, the byte offset, the size and the reason, and
:attr:`BagReader.skipped` lists every stretch passed over. The topics' message counts of a finished
file are its summary's, the skipped messages included. Pure: no ROS imports.
"""

from __future__ import annotations

import argparse
import os
import re
import struct
import sys
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, ChunkIndex, Message, Metadata, Schema

from saccade_bag.errors import BagError, DamagedBagWarning, TruncatedBagError, TruncatedBagWarning
from saccade_bag.mcap_scan import MAGIC, ScanState, has_footer, indexed_messages, iter_records, last_complete_record
from saccade_bag.schemas import normalise_type

__all__ = [
    "MAGIC",
    "BagError",
    "BagMessage",
    "BagReader",
    "DamagedBagWarning",
    "RecoveryReport",
    "SkippedStretch",
    "TopicInfo",
    "TruncatedBagError",
    "TruncatedBagWarning",
    "bag_files",
    "main",
    "recover_bag",
]


@dataclass(frozen=True)
class TopicInfo:
    """A topic of a bag."""

    name: str
    type: str  # "pkg/msg/Type"
    schema_encoding: str  # "ros2msg" for ROS 2 bags
    schema_text: str
    message_encoding: str  # "cdr"
    message_count: int
    offered_qos_profiles: str = ""  # rosbag2 QoS YAML of the recorded publishers ("" if unknown)
    type_description_hash: str = ""  # the type's RIHS01 hash as recorded ("" if unknown)


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: topic, type, times [ns] and the serialised (CDR) bytes."""

    topic: str
    type: str
    log_time_ns: int  # when the recorder received it
    publish_time_ns: int
    data: bytes
    sequence: int = 0


@dataclass(frozen=True)
class RecoveryReport:
    """What recovery found in a truncated (or damaged) file."""

    path: Path
    file_size: int
    intact_bytes: int  # bytes up to the end of the last intact record
    messages: int  # messages recovered
    reason: str  # why reading stopped
    skipped: tuple[tuple[int, int, str], ...] = ()  # (offset, bytes, why) of damaged records passed over (recover_bag)

    @property
    def lost_bytes(self) -> int:
        """Bytes after the last intact record, and of the damaged records passed over."""
        return self.file_size - self.intact_bytes + sum(n for _, n, _ in self.skipped)

    @property
    def complete(self) -> bool:
        """Whether nothing was lost."""
        return self.lost_bytes == 0


@dataclass(frozen=True)
class SkippedStretch:
    """A damaged record passed over in the middle of a file (its bytes and the messages in it are lost)."""

    path: Path
    offset: int  # where the record starts
    length: int  # its bytes
    reason: str

    def __str__(self) -> str:
        return f"{self.path}: passed over {self.length} damaged bytes at byte {self.offset} ({self.reason})"


@dataclass
class _FileInfo:
    path: Path
    finished: bool
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    indexed: bool = True  # summary with chunk indexes: seek by time
    intact_end: int | None = None  # scan mode: stop reading here
    report: RecoveryReport | None = None
    sqlite: bool = False  # a rosbag2 sqlite3 bag directory, read through rosbags
    skipped: dict[int, SkippedStretch] = field(default_factory=dict)  # by offset: damaged records passed over


def _natural_key(path: Path) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]


def bag_files(path: str | os.PathLike[str]) -> tuple[Path, ...]:
    """The MCAP files of a bag: a file itself, or the files of a rosbag2 directory.

    A directory's ``metadata.yaml`` (rosbag2) names its files; without one, its ``*.mcap`` files are
    taken in natural order (``bag_2`` before ``bag_10``) with a warning.
    """
    bag = Path(path)
    if bag.is_file():
        return (bag,)
    if not bag.exists():
        raise BagError(f"{bag}: no such bag (file or rosbag2 directory)")
    meta = bag / "metadata.yaml"
    if meta.is_file():
        try:
            doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
            info = doc["rosbag2_bagfile_information"]
            storage = str(info.get("storage_identifier", "mcap"))
            relative = [str(p) for p in info["relative_file_paths"]]
        except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
            raise BagError(f"{meta}: not a rosbag2 metadata file: {err}") from err
        if storage not in ("mcap", "sqlite3"):
            raise BagError(f"{bag}: storage {storage!r} is not supported, only 'mcap' and 'sqlite3' (convert the bag with `ros2 bag convert`)")
        if str(info.get("compression_mode", "") or "").lower() == "file":
            raise BagError(f"{bag}: file-compressed rosbag2 bags are not supported; decompress the files first")
        files = tuple(bag / p for p in relative)
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise BagError(f"{meta}: lists files that do not exist: {missing}")
        return (bag,) if storage == "sqlite3" else files  # rosbags reads a sqlite3 bag as a whole directory
    found = sorted(bag.glob("*.mcap"), key=_natural_key)
    if not found:
        raise BagError(f"{bag}: a directory with neither metadata.yaml nor .mcap files")
    warnings.warn(f"{bag}: no metadata.yaml; reading its {len(found)} .mcap files in name order", stacklevel=2)
    return tuple(found)


class BagReader:
    """Topics and messages of an MCAP bag (file, split files or rosbag2 directory).

    ``recover=False``: a truncated file raises :class:`TruncatedBagError`; ``recover=True``: its
    intact part is read (see the module documentation) and :attr:`recovered` reports what was lost.
    """

    def __init__(self, path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]], *, recover: bool = False) -> None:
        paths = [path] if isinstance(path, (str, os.PathLike)) else list(path)
        if not paths:
            raise BagError("no bag given")
        files: list[Path] = []
        for p in paths:
            files.extend(bag_files(p))
        self.paths = tuple(files)
        self.recover = bool(recover)
        self._files = [self._open(f) for f in self.paths]
        self._topics = self._collect_topics()
        self._decoders: dict[str, Callable[[bytes], Any]] = {}

    # -- opening -----------------------------------------------------------------------------
    def _open(self, path: Path) -> _FileInfo:
        if path.is_dir():
            return _open_sqlite(path)
        try:
            if has_footer(path):
                return self._open_finished(path)
        except BagError:
            raise
        except (McapError, struct.error, OSError, ValueError) as err:
            raise BagError(f"{path}: unreadable MCAP summary: {err}") from err
        size = path.stat().st_size
        if not self.recover:
            end = last_complete_record(path) if size >= len(MAGIC) else 0
            raise TruncatedBagError(
                f"{path}: truncated MCAP file ({size} bytes, no footer: its writer was killed or the file was cut); "
                f"the last complete record ends at byte {end}. Read the intact part with recover=True "
                f"(command lines: --recover) or repair it: python -m saccade_bag.reader recover {path} FIXED.mcap"
            )
        if size < len(MAGIC):
            raise TruncatedBagError(f"{path}: only {size} bytes: not even the MCAP magic survived, nothing to recover")
        info = _FileInfo(path=path, finished=False, indexed=False)
        state = ScanState()
        n = 0
        for record in iter_records(path, state, skip_damaged=True):
            self._collect(info, record)
            n += isinstance(record, Message)
        info.intact_end = state.offset
        self._note_skipped(info, state)
        info.report = RecoveryReport(path, size, state.offset, n, state.reason or "complete", tuple(state.skipped))
        warnings.warn(
            f"{path}: truncated MCAP file: recovered {n} messages in the first {state.offset} of {size} bytes; "
            f"{size - state.offset} bytes lost ({state.reason})",
            TruncatedBagWarning,
            stacklevel=3,
        )
        return info

    def _open_finished(self, path: Path) -> _FileInfo:
        with open(path, "rb") as f:
            reader = SeekingReader(f, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None or not summary.chunk_indexes:
                info = _FileInfo(path=path, finished=True, indexed=False)
                state = ScanState()
                for record in iter_records(path, state, skip_damaged=True):
                    self._collect(info, record)
                if not state.finished:
                    raise BagError(f"{path}: damaged MCAP file: {state.reason}")
                info.intact_end = state.offset
                self._note_skipped(info, state)
                return info
            info = _FileInfo(path=path, finished=True, schemas=dict(summary.schemas), channels=dict(summary.channels))
            stats = summary.statistics
            if stats is not None:
                info.counts = dict(stats.channel_message_counts)
                if stats.message_count:
                    info.start_ns, info.end_ns = stats.message_start_time, stats.message_end_time
            else:
                for chunk in summary.chunk_indexes:
                    info.start_ns = chunk.message_start_time if info.start_ns is None else min(info.start_ns, chunk.message_start_time)
                    info.end_ns = chunk.message_end_time if info.end_ns is None else max(info.end_ns, chunk.message_end_time)
            for record in reader.iter_metadata():
                info.metadata[record.name] = dict(record.metadata)
            return info

    @staticmethod
    def _skip(info: _FileInfo, offset: int, length: int, reason: str) -> None:
        """Note a damaged record passed over (and warn, once per record however often the file is read)."""
        if offset not in info.skipped:
            info.skipped[offset] = SkippedStretch(info.path, offset, length, reason)
            warnings.warn(str(info.skipped[offset]), DamagedBagWarning, stacklevel=4)

    def _note_skipped(self, info: _FileInfo, state: ScanState) -> None:
        for offset, length, reason in state.skipped:
            self._skip(info, offset, length, reason)

    @staticmethod
    def _collect(info: _FileInfo, record: Any) -> None:
        if isinstance(record, Schema):
            info.schemas[record.id] = record
        elif isinstance(record, Channel):
            info.channels[record.id] = record
        elif isinstance(record, Message):
            info.counts[record.channel_id] = info.counts.get(record.channel_id, 0) + 1
            t = record.log_time
            info.start_ns = t if info.start_ns is None else min(info.start_ns, t)
            info.end_ns = t if info.end_ns is None else max(info.end_ns, t)
        elif isinstance(record, Metadata):
            info.metadata[record.name] = dict(record.metadata)

    def _collect_topics(self) -> dict[str, TopicInfo]:
        topics: dict[str, TopicInfo] = {}
        for info in self._files:
            for channel_id, channel in info.channels.items():
                schema = info.schemas.get(channel.schema_id)
                name = schema.name if schema is not None else ""
                try:
                    msg_type = normalise_type(name)
                except LookupError:
                    msg_type = name  # not a ROS 2 type name: kept as it is, decoding will refuse it
                count = info.counts.get(channel_id, 0)
                known = topics.get(channel.topic)
                if known is not None:
                    if known.type != msg_type:
                        raise BagError(f"{info.path}: topic {channel.topic!r} has type {msg_type}, earlier files say {known.type}")
                    topics[channel.topic] = TopicInfo(**{**known.__dict__, "message_count": known.message_count + count})
                    continue
                topics[channel.topic] = TopicInfo(
                    name=channel.topic,
                    type=msg_type,
                    schema_encoding=schema.encoding if schema is not None else "",
                    schema_text=schema.data.decode("utf-8", "replace") if schema is not None else "",
                    message_encoding=channel.message_encoding,
                    message_count=count,
                    offered_qos_profiles=channel.metadata.get("offered_qos_profiles", ""),
                    type_description_hash=channel.metadata.get("topic_type_hash", ""),
                )
        return topics

    # -- properties --------------------------------------------------------------------------
    @property
    def topics(self) -> Mapping[str, TopicInfo]:
        """Topics by name."""
        return dict(self._topics)

    @property
    def message_count(self) -> int:
        """Messages over all topics."""
        return sum(t.message_count for t in self._topics.values())

    @property
    def start_ns(self) -> int:
        """Log time of the first message [ns] (0 for an empty bag)."""
        starts = [f.start_ns for f in self._files if f.start_ns is not None]
        return min(starts) if starts else 0

    @property
    def end_ns(self) -> int:
        """Log time of the last message [ns] (0 for an empty bag)."""
        ends = [f.end_ns for f in self._files if f.end_ns is not None]
        return max(ends) if ends else 0

    @property
    def duration_s(self) -> float:
        """Seconds from the first to the last message."""
        return max(0, self.end_ns - self.start_ns) / 1e9

    @property
    def metadata(self) -> Mapping[str, Mapping[str, str]]:
        """MCAP metadata records by name (of all files; later files win)."""
        merged: dict[str, dict[str, str]] = {}
        for info in self._files:
            merged.update(info.metadata)
        return merged

    @property
    def skipped(self) -> tuple[SkippedStretch, ...]:
        """Damaged records passed over so far, in every file (met when opening or reading: see the module docstring)."""
        return tuple(stretch for info in self._files for _, stretch in sorted(info.skipped.items()))

    @property
    def recovered(self) -> tuple[RecoveryReport, ...]:
        """One report per truncated file read with ``recover=True`` (empty when every file was finished)."""
        return tuple(f.report for f in self._files if f.report is not None)

    # -- messages ----------------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None, *, start_ns: int | None = None, end_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (all by default) with ``start_ns <= log time < end_ns``, in log-time order per file."""
        wanted = None if topics is None else set(topics)
        for info in self._files:
            if info.sqlite:
                yield from self._sqlite_messages(info, wanted, start_ns, end_ns)
            elif info.indexed:
                yield from self._indexed_messages(info, wanted, start_ns, end_ns)
            else:
                yield from self._scanned_messages(info, wanted, start_ns, end_ns)

    def _make(self, info: _FileInfo, record: Message) -> BagMessage | None:
        channel = info.channels.get(record.channel_id)
        if channel is None:
            return None
        return BagMessage(
            topic=channel.topic,
            type=self._topics[channel.topic].type,
            log_time_ns=record.log_time,
            publish_time_ns=record.publish_time,
            data=record.data,
            sequence=record.sequence,
        )

    def _indexed_messages(self, info: _FileInfo, wanted: set[str] | None, start_ns: int | None, end_ns: int | None) -> Iterator[BagMessage]:
        with open(info.path, "rb") as f:
            summary = SeekingReader(f, validate_crcs=True).get_summary()
            assert summary is not None  # an indexed file has one
            channels = None if wanted is None else {c.id for c in summary.channels.values() if c.topic in wanted}

            def damaged(chunk: ChunkIndex, reason: str) -> None:
                self._skip(info, chunk.chunk_start_offset, chunk.chunk_length, reason)

            for record in indexed_messages(f, summary.chunk_indexes, channels, start_ns, end_ns, damaged):
                message = self._make(info, record)
                if message is not None:
                    yield message

    def _sqlite_messages(self, info: _FileInfo, wanted: set[str] | None, start_ns: int | None, end_ns: int | None) -> Iterator[BagMessage]:
        from rosbags.rosbag2 import Reader, ReaderError  # imported here: only sqlite3 bags need it  # noqa: PLC0415

        try:
            with Reader(info.path) as reader:
                connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
                if not connections:
                    return
                for sequence, (connection, stamp, data) in enumerate(reader.messages(connections, start=start_ns, stop=end_ns)):
                    yield BagMessage(
                        topic=connection.topic,
                        type=self._topics[connection.topic].type,
                        log_time_ns=int(stamp),
                        publish_time_ns=int(stamp),
                        data=bytes(data),
                        sequence=sequence,
                    )
        except ReaderError as err:
            raise BagError(f"{info.path}: unreadable sqlite3 bag: {err}") from err

    def _scanned_messages(self, info: _FileInfo, wanted: set[str] | None, start_ns: int | None, end_ns: int | None) -> Iterator[BagMessage]:
        for record in iter_records(info.path, ScanState(), stop_at=info.intact_end, skip_damaged=True):
            if not isinstance(record, Message):
                continue
            if (start_ns is not None and record.log_time < start_ns) or (end_ns is not None and record.log_time >= end_ns):
                continue
            message = self._make(info, record)
            if message is not None and (wanted is None or message.topic in wanted):
                yield message

    # -- decoding ----------------------------------------------------------------------------
    def decoder(self, topic: str) -> Callable[[bytes], Any]:
        """A function decoding ``topic``'s CDR bytes into an object with the message's fields (``mcap-ros2-support``)."""
        if topic not in self._decoders:
            info = self._topics.get(topic)
            if info is None:
                raise KeyError(f"no topic {topic!r} in the bag (topics: {sorted(self._topics)})")
            if info.schema_encoding != "ros2msg" or info.message_encoding != "cdr":
                raise BagError(f"topic {topic!r}: cannot decode schema {info.schema_encoding!r} / messages {info.message_encoding!r} (need ros2msg / cdr)")
            from mcap_ros2._dynamic import generate_dynamic  # the library's public decoder is bound to reader objects  # noqa: PLC0415

            schema_name = next(s.name for f in self._files for c in f.channels.values() if c.topic == topic for s in [f.schemas[c.schema_id]])
            try:
                self._decoders[topic] = generate_dynamic(schema_name, info.schema_text)[schema_name]
            except (ValueError, KeyError, TypeError) as err:
                raise BagError(f"topic {topic!r}: cannot parse the {info.type} schema: {err}") from err
        return self._decoders[topic]

    def decode(self, message: BagMessage) -> Any:
        """The decoded form of ``message`` (see :meth:`decoder`)."""
        try:
            return self.decoder(message.topic)(message.data)
        except (ValueError, struct.error, IndexError, UnicodeDecodeError) as err:
            raise BagError(f"topic {message.topic!r}: message at log time {message.log_time_ns} ns does not decode as {message.type}: {err}") from err


def _open_sqlite(path: Path) -> _FileInfo:
    """Topics, counts and times of a rosbag2 sqlite3 bag directory (see the module documentation)."""
    from rosbags.interfaces import MessageDefinitionFormat  # noqa: PLC0415
    from rosbags.rosbag2 import Reader, ReaderError  # imported here: only sqlite3 bags need it  # noqa: PLC0415

    from saccade_bag.schemas import SchemaError, message_definition  # noqa: PLC0415

    info = _FileInfo(path=path, finished=True, indexed=False, sqlite=True)
    try:
        with Reader(path) as reader:
            for n, connection in enumerate(reader.connections, start=1):
                msg_type = normalise_type(connection.msgtype)
                msgdef = connection.msgdef
                text = msgdef.data if msgdef is not None and msgdef.format == MessageDefinitionFormat.MSG else ""
                if not text:
                    try:
                        text = message_definition(msg_type)
                    except SchemaError:
                        text = ""  # decoding this topic will say so; reading its raw messages works
                info.schemas[n] = Schema(id=n, name=msg_type, encoding="ros2msg", data=text.encode("utf-8"))
                qos = getattr(connection.ext, "offered_qos_profiles", "")
                info.channels[n] = Channel(
                    id=n,
                    schema_id=n,
                    topic=connection.topic,
                    message_encoding="cdr",
                    metadata={"offered_qos_profiles": qos if isinstance(qos, str) else "", "topic_type_hash": str(getattr(connection, "digest", "") or "")},
                )
                info.counts[n] = int(connection.msgcount)
            if reader.message_count:
                info.start_ns, info.end_ns = int(reader.start_time), int(reader.end_time) - 1
    except ReaderError as err:
        raise BagError(f"{path}: unreadable sqlite3 bag: {err}") from err
    return info


def recover_bag(source: str | os.PathLike[str], destination: str | os.PathLike[str], *, compression: str = "zstd") -> RecoveryReport:
    """Rewrite every intact record of the MCAP file ``source`` as a finished file ``destination``.

    The file is walked record by record (its summary, if any, is not trusted): a damaged record whose
    framing holds, such as a chunk failing its CRC in the middle of the file, is passed over and the walk
    goes on; it stops at the footer or where the file was cut. The report says what was kept and lost
    (:attr:`RecoveryReport.complete`: nothing).
    """
    from saccade_bag.writer import BagWriter  # noqa: PLC0415

    src = Path(source)
    # the metadata records first (rosbag2 writes them last): the writer puts them at the start of its file;
    # "rosbag2" is the writer's own, describing what it writes
    metadata = {r.name: dict(r.metadata) for r in iter_records(src, ScanState(), skip_damaged=True) if isinstance(r, Metadata) and r.name != "rosbag2"}
    state = ScanState()
    schemas: dict[int, Schema] = {}
    topics: dict[int, str] = {}
    n = 0
    writer = BagWriter(destination, compression=compression, metadata=metadata)
    try:
        for record in iter_records(src, state, skip_damaged=True):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel) and record.id not in topics:
                schema = schemas.get(record.schema_id)
                name = schema.name if schema is not None else ""
                try:
                    msg_type = normalise_type(name)
                except LookupError as err:
                    raise BagError(f"{src}: topic {record.topic!r} has type {name!r}, not a ROS 2 message type") from err
                writer.add_topic(
                    record.topic,
                    msg_type,
                    schema.data.decode("utf-8", "replace") if schema is not None else None,
                    record.metadata.get("offered_qos_profiles", ""),
                    record.metadata.get("topic_type_hash", ""),
                )
                topics[record.id] = record.topic
            elif isinstance(record, Message) and record.channel_id in topics:
                writer.write(topics[record.channel_id], record.data, record.log_time, record.publish_time, record.sequence)
                n += 1
    finally:
        writer.close()
    size = src.stat().st_size
    intact = size if state.finished else state.offset
    reason = "complete" if state.finished and not state.skipped else "; ".join([s[2] for s in state.skipped] + ([state.reason] if state.reason else []))
    return RecoveryReport(src, size, intact, n, reason, tuple(state.skipped))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m saccade_bag.reader info BAG`` / ``recover BROKEN.mcap FIXED.mcap``."""
    parser = argparse.ArgumentParser(prog="python -m saccade_bag.reader", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="topics, types, counts and duration of a bag")
    info.add_argument("bag", nargs="+")
    info.add_argument("--recover", action="store_true", help="read the intact part of a truncated file")
    rec = sub.add_parser("recover", help="rewrite the intact part of a truncated MCAP file as a finished file")
    rec.add_argument("source")
    rec.add_argument("destination")
    rec.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    args = parser.parse_args(argv)
    try:
        if args.command == "info":
            reader = BagReader(args.bag, recover=args.recover)
            print(f"files:    {', '.join(map(str, reader.paths))}")
            print(f"duration: {reader.duration_s:.3f} s, {reader.message_count} messages")
            for t in sorted(reader.topics.values(), key=lambda t: t.name):
                print(f"  {t.name:40s} {t.type:40s} {t.message_count:8d}")
            for r in reader.recovered:
                print(f"recovered {r.messages} messages from {r.path}; {r.lost_bytes} bytes lost ({r.reason})")
        else:
            report = recover_bag(args.source, args.destination, compression=args.compression)
            print(f"{args.destination}: {report.messages} messages recovered; {report.lost_bytes} bytes lost ({report.reason})")
            if not report.complete:
                return 3  # a partial copy was written
    except (BagError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
