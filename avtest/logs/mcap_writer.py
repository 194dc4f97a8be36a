"""A small MCAP writer: the bytes of ``mcap.writer.Writer`` with ZSTD chunks, at less cost per message.

The run logs write about six messages per discrete step; ``mcap.writer.Writer`` spends several
microseconds of Python on each (a record object, a dozen small buffer writes). This writer
appends each message record to one buffer with one ``struct.pack`` and keeps the same indexes,
statistics and summary, so its output is byte for byte what ``mcap.writer.Writer(stream,
compression=CompressionType.ZSTD)`` writes for the same calls, with the chunks compressed at
ZSTD's level :data:`LEVEL` (the library: 3; tests/logs/test_mcap_writer.py checks both). It
covers what the run logs use: schemas, channels without metadata, messages.
"""

from __future__ import annotations

import struct
import threading
import zlib
from typing import BinaryIO

import zstandard

__all__ = ["McapWriter", "MAGIC", "LEVEL"]

MAGIC = b"\x89MCAP0\r\n"

# opcodes of the MCAP records written here
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_MESSAGE_INDEX, _CHUNK_INDEX, _ATTACHMENT_INDEX, _STATISTICS = 0x07, 0x08, 0x0A, 0x0B
_METADATA_INDEX, _SUMMARY_OFFSET, _DATA_END = 0x0D, 0x0E, 0x0F

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, times
_MESSAGE_HEAD_SIZE = 22  # the message fields before its data


#: ZSTD's level for the chunks. Level 1 against ``zstandard.compress``'s 3 (the mcap library's):
#: on a run log's chunk (160 kB of JSON) it is half the time after a run (350 against 680 µs;
#: the compressor's tables are cold then) and a slightly smaller chunk (13.4 against 13.7 kB).
LEVEL = 1

_local = threading.local()


def _compress(data: bytes | bytearray, level: int) -> bytes:
    """``zstandard.ZstdCompressor(level=level).compress(data)`` with the compressors kept per
    thread: making one costs more than compressing a run's chunk."""
    compressors = getattr(_local, "compressors", None)
    if compressors is None:
        compressors = _local.compressors = {}
    compressor = compressors.get(level)
    if compressor is None:
        compressor = compressors[level] = zstandard.ZstdCompressor(level=level)
    return compressor.compress(data)


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def _string(text: str) -> bytes:
    data = text.encode()
    return struct.pack("<I", len(data)) + data


class McapWriter:
    """Writes an MCAP file to a binary stream: :meth:`start`, registrations and messages, then
    :meth:`finish` (which does not close the stream). ``level``: ZSTD's (the mcap library's
    Writer compresses at 3; its bytes are this writer's at ``level=3``)."""

    def __init__(self, stream: BinaryIO, chunk_size: int = 1024 * 1024, level: int = LEVEL):
        self._stream = stream
        self._chunk_size = chunk_size
        self._level = level
        self._schemas: list[bytes] = []  # records, in id order
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._chunk_count = 0
        self._counts: dict[int, int] = {}  # channel -> messages, in order of first message
        self._message_count = 0
        self._start_time = self._end_time = 0
        self._new_chunk()

    def _new_chunk(self) -> None:
        # the chunk's records (one buffer: cheaper than pieces joined when it is written)
        self._buffer = bytearray()
        # channel -> its messages in the chunk as flat [time, offset, ...]: the message index,
        # and the source of the chunk's and the file's counts and time range
        self._indexes: dict[int, list[int]] = {}

    def _add_record(self, record: bytes) -> None:
        self._buffer += record
        if len(self._buffer) > self._chunk_size:
            self._finish_chunk()

    def start(self, profile: str = "", library: str = "") -> None:
        """The magic and the header record."""
        self._stream.write(MAGIC + _record(_HEADER, _string(profile) + _string(library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A new schema's id (1, 2, …); its record goes into the current chunk."""
        schema_id = len(self._schemas) + 1
        body = struct.pack("<H", schema_id) + _string(name) + _string(encoding)
        record = _record(_SCHEMA, body + struct.pack("<I", len(data)) + data)
        self._schemas.append(record)
        self._add_record(record)
        return schema_id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        """A new channel's id (1, 2, …); its record goes into the current chunk."""
        channel_id = len(self._channels) + 1
        body = struct.pack("<HH", channel_id, schema_id) + _string(topic)
        record = _record(_CHANNEL, body + _string(message_encoding) + struct.pack("<I", 0))
        self._channels.append(record)
        self._add_record(record)
        return channel_id

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        """Append one message record to the current chunk."""
        index = self._indexes.get(channel_id)
        if index is None:
            index = self._indexes[channel_id] = []
        buffer = self._buffer
        index += (log_time, len(buffer))
        size = _MESSAGE_HEAD_SIZE + len(data)
        buffer += _MESSAGE_HEAD.pack(_MESSAGE, size, channel_id, sequence, log_time, publish_time)
        buffer += data
        if len(buffer) > self._chunk_size:
            self._finish_chunk()

    def add_messages(self, channels: list[list[int]], log_time: int, payloads: list[bytes]) -> None:
        """:meth:`add_message` for each ``[channel id, sequence]`` and payload, all at
        ``log_time`` (publish time too), each channel's sequence counted on: the same bytes,
        one call (a chunk that grows past its size is written after that message, as there)."""
        pack, limit, buffer = _MESSAGE_HEAD.pack, self._chunk_size, self._buffer
        for channel, data in zip(channels, payloads):
            channel_id = channel[0]
            index = self._indexes.get(channel_id)
            if index is None:
                index = self._indexes[channel_id] = []
            index += (log_time, len(buffer))
            size = _MESSAGE_HEAD_SIZE + len(data)  # with the opcode and length: 9 + size
            buffer += pack(_MESSAGE, size, channel_id, channel[1], log_time, log_time)
            buffer += data
            channel[1] += 1
            if len(buffer) > limit:
                self._finish_chunk()
                buffer = self._buffer

    def _finish_chunk(self) -> None:
        """Write the chunk (compressed) and its message indexes; a chunk without messages waits."""
        if not self._indexes:
            return
        self._chunk_count += 1
        start = min(min(entries[::2]) for entries in self._indexes.values())
        end = max(max(entries[::2]) for entries in self._indexes.values())
        for channel_id, entries in self._indexes.items():
            self._counts[channel_id] = self._counts.get(channel_id, 0) + len(entries) // 2
            self._message_count += len(entries) // 2
        if self._chunk_count == 1:
            self._start_time, self._end_time = start, end
        else:
            self._start_time = min(self._start_time, start)
            self._end_time = max(self._end_time, end)
        data = self._buffer
        compressed = _compress(data, self._level)
        times = struct.pack("<QQ", start, end)
        body = times + struct.pack("<QI", len(data), zlib.crc32(data)) + _string("zstd")
        chunk = _record(_CHUNK, body + struct.pack("<Q", len(compressed)) + compressed)
        chunk_offset = self._stream.tell()
        self._stream.write(chunk)
        index_start = chunk_offset + len(chunk)
        indexes = bytearray()
        offsets = bytearray()
        for channel_id, entries in self._indexes.items():
            offsets += struct.pack("<HQ", channel_id, index_start + len(indexes))
            head = struct.pack("<HI", channel_id, len(entries) * 8)
            indexes += _record(_MESSAGE_INDEX, head + struct.pack(f"<{len(entries)}Q", *entries))
        self._stream.write(indexes)
        self._chunk_indexes.append(
            _record(
                _CHUNK_INDEX,
                times
                + struct.pack("<QQI", chunk_offset, len(chunk), len(offsets))
                + offsets
                + struct.pack("<Q", len(indexes))
                + _string("zstd")
                + struct.pack("<QQ", len(compressed), len(data)),
            )
        )
        self._new_chunk()

    def finish(self) -> None:
        """The last chunk, the data end, the summary (schemas, channels, statistics, chunk
        indexes, empty attachment and metadata indexes), summary offsets, footer and magic."""
        self._finish_chunk()
        self._stream.write(_record(_DATA_END, struct.pack("<I", 0)))
        summary_start = self._stream.tell()
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in self._counts.items())
        statistics = _record(
            _STATISTICS,
            struct.pack(
                "<QHIIIIQQI",
                self._message_count,
                len(self._schemas),
                len(self._channels),
                0,  # attachments
                0,  # metadata records
                self._chunk_count,
                self._start_time,
                self._end_time,
                len(counts),
            )
            + counts,
        )
        groups = [
            (_SCHEMA, b"".join(self._schemas)),
            (_CHANNEL, b"".join(self._channels)),
            (_STATISTICS, statistics),
            (_CHUNK_INDEX, b"".join(self._chunk_indexes)),
            (_ATTACHMENT_INDEX, b""),
            (_METADATA_INDEX, b""),
        ]
        summary = bytearray()
        offsets = bytearray()
        for opcode, group in groups:
            offsets += _record(
                _SUMMARY_OFFSET,
                struct.pack("<BQQ", opcode, summary_start + len(summary), len(group)),
            )
            summary += group
        offset_start = summary_start + len(summary)
        summary += offsets
        footer = struct.pack("<QQ", summary_start, offset_start)
        crc = zlib.crc32(struct.pack("<BQ", _FOOTER, 20) + footer, zlib.crc32(summary))
        self._stream.write(bytes(summary) + _record(_FOOTER, footer + struct.pack("<I", crc)))
        self._stream.write(MAGIC)
