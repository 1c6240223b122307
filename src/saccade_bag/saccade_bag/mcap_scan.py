"""Record-by-record reading of MCAP files, for files without a usable summary (truncated by a killed writer), and
chunk-by-chunk reading through a summary's chunk indexes, both passing over damaged chunks.

:func:`iter_records` walks a file from its magic: each record's 9-byte head (opcode, length) is
checked against the bytes that remain, complete records are parsed with ``mcap``'s record classes,
chunks are decompressed and checked against their CRC, and the walk stops at the footer, at a given
offset, or at the first incomplete or damaged record, saying in a :class:`ScanState` where and why.
:func:`indexed_messages` reads the chunks a summary indexes, in log-time order across chunks, and
hands a damaged chunk to a callback instead of stopping. Pure: no ROS imports.
"""

from __future__ import annotations

import heapq
import io
import struct
import zlib
from collections.abc import Callable, Collection, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, ChunkIndex, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from saccade_bag.errors import BagError

__all__ = ["DAMAGE_ERRORS", "MAGIC", "ScanState", "has_footer", "indexed_messages", "iter_records", "last_complete_record"]

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_METADATA = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0C
_FOOTER_RECORD = _RECORD_HEAD.size + 8 + 8 + 4


def _parse(record_type: Any, body: bytes, length: int | None = None) -> Any:
    stream = ReadDataStream(io.BytesIO(body))
    return record_type.read(stream, length) if length is not None else record_type.read(stream)


@dataclass
class ScanState:
    offset: int = 0  # end of the last intact record
    finished: bool = False  # footer and closing magic seen
    reason: str = ""
    skipped: list[tuple[int, int, str]] = field(default_factory=list)  # (offset, bytes, why) of damaged records passed over


DAMAGE_ERRORS = (McapError, ValueError, struct.error, RuntimeError, UnicodeDecodeError, zlib.error, EOFError, zstandard.ZstdError)


def iter_records(path: Path, state: ScanState, stop_at: int | None = None, strict: bool = False, skip_damaged: bool = False) -> Iterator[Any]:
    """The records of ``path`` read one by one from the start; chunks are opened (decompressed, CRC-checked).

    Stops at the footer, at byte ``stop_at``, or at the first incomplete or damaged record; ``state``
    tells where and why. A damaged record raises :class:`BagError` when ``strict``; with
    ``skip_damaged`` one whose framing holds (a chunk failing its CRC, say) is passed over, noted in
    ``state.skipped``, and the walk goes on with the next record.
    """
    size = path.stat().st_size
    limit = size if stop_at is None else min(size, stop_at)
    with open(path, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{path}: not an MCAP file (does not start with the MCAP magic)")
        state.offset = len(MAGIC)
        while state.offset < limit:
            head = f.read(_RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                state.reason = f"the file ends at byte {size} inside a record header"
                return
            opcode, length = _RECORD_HEAD.unpack(head)
            remaining = size - state.offset - _RECORD_HEAD.size
            if length > remaining:
                state.reason = f"the record at byte {state.offset} (opcode 0x{opcode:02x}) needs {length} bytes, {remaining} remain"
                return
            body = f.read(length)
            try:
                records = _records_of(opcode, body, length)
            except DAMAGE_ERRORS as err:
                reason = f"damaged record at byte {state.offset} (opcode 0x{opcode:02x}): {err}"
                if skip_damaged:
                    state.skipped.append((state.offset, _RECORD_HEAD.size + length, reason))
                    state.offset += _RECORD_HEAD.size + length
                    continue
                state.reason = reason
                if strict:
                    raise BagError(f"{path}: {state.reason}") from err
                return
            yield from records
            state.offset += _RECORD_HEAD.size + length
            if opcode == _OP_FOOTER:
                state.finished = f.read(len(MAGIC)) == MAGIC
                if not state.finished:
                    state.reason = f"the footer ending at byte {state.offset} is not followed by the closing magic"
                return
        if not state.reason and stop_at is None:
            state.reason = f"the file ends at byte {size} without a footer"


def _records_of(opcode: int, body: bytes, length: int) -> list[Any]:
    if opcode == _OP_CHUNK:
        return list(breakup_chunk(_parse(Chunk, body), validate_crc=True))
    if opcode == _OP_SCHEMA:
        return [_parse(Schema, body)]
    if opcode == _OP_CHANNEL:
        return [_parse(Channel, body)]
    if opcode == _OP_MESSAGE:
        return [_parse(Message, body, length)]
    if opcode == _OP_METADATA:
        return [_parse(Metadata, body)]
    if opcode == _OP_HEADER:
        return [_parse(Header, body)]
    if opcode == _OP_FOOTER:
        return [_parse(Footer, body)]
    return []  # indexes, statistics, summary offsets, attachments, data end: not needed here


def has_footer(path: Path) -> bool:
    size = path.stat().st_size
    if size < 2 * len(MAGIC) + _FOOTER_RECORD:
        return False
    with open(path, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{path}: not an MCAP file (does not start with the MCAP magic)")
        f.seek(size - len(MAGIC) - _FOOTER_RECORD)
        tail = f.read()
    return tail[-len(MAGIC) :] == MAGIC and tail[0] == _OP_FOOTER


def last_complete_record(path: Path) -> int:
    """End offset of the last complete record of a file (walking record headers only, no decompression)."""
    size = path.stat().st_size
    offset = len(MAGIC)
    with open(path, "rb") as f:
        f.seek(offset)
        while True:
            head = f.read(_RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                return offset
            _, length = _RECORD_HEAD.unpack(head)
            if length > size - offset - _RECORD_HEAD.size:
                return offset
            f.seek(length, io.SEEK_CUR)
            offset += _RECORD_HEAD.size + length


def _chunk_wanted(chunk: ChunkIndex, channels: Collection[int] | None, start_ns: int | None, end_ns: int | None) -> bool:
    if (start_ns is not None and chunk.message_end_time < start_ns) or (end_ns is not None and chunk.message_start_time >= end_ns):
        return False
    # without message indexes the chunk's channels are unknown until it is opened
    return channels is None or not chunk.message_index_offsets or any(c in channels for c in chunk.message_index_offsets)


def indexed_messages(
    f: BinaryIO,
    chunk_indexes: Sequence[ChunkIndex],
    channels: Collection[int] | None,
    start_ns: int | None,
    end_ns: int | None,
    damaged: Callable[[ChunkIndex, str], None],
) -> Iterator[Message]:
    """The messages of the indexed chunks of ``f`` on ``channels`` (all: ``None``) with ``start_ns <= log time < end_ns``,
    in log-time order across chunks (file order within equal times). A chunk that fails its CRC or does not decompress
    goes to ``damaged(chunk_index, reason)`` and the reading goes on."""
    chunks = sorted((c for c in chunk_indexes if _chunk_wanted(c, channels, start_ns, end_ns)), key=lambda c: (c.message_start_time, c.chunk_start_offset))
    pending: list[tuple[int, int, int, Message]] = []  # (log time, chunk offset, index in chunk, message)
    opened = 0
    while opened < len(chunks) or pending:
        # open every chunk that may hold a message before the earliest one pending
        while opened < len(chunks) and (not pending or chunks[opened].message_start_time <= pending[0][0]):
            chunk = chunks[opened]
            opened += 1
            try:
                f.seek(chunk.chunk_start_offset + _RECORD_HEAD.size)
                records = list(breakup_chunk(Chunk.read(ReadDataStream(f)), validate_crc=True))
            except DAMAGE_ERRORS as err:
                damaged(chunk, f"damaged chunk: {err}")
                continue
            for index, record in enumerate(r for r in records if isinstance(r, Message)):
                heapq.heappush(pending, (record.log_time, chunk.chunk_start_offset, index, record))
        if pending:
            record = heapq.heappop(pending)[3]
            in_range = (start_ns is None or record.log_time >= start_ns) and (end_ns is None or record.log_time < end_ns)
            if in_range and (channels is None or record.channel_id in channels):
                yield record
