"""Reading one MCAP file chunk by chunk with the ``mcap`` library, surviving damage.

``mcap``'s readers stop at the first bad chunk (``SeekingReader.iter_messages`` raises from
inside its loop) and do not check the footer's summary CRC. :class:`McapFile` therefore drives
the library one chunk at a time:

* an intact file (footer, summary, chunk indexes) is read through its chunk indexes: each
  chunk's record is read at the offset the index gives, compared with the index (length,
  times, sizes, compression), decompressed and CRC-checked by ``mcap.stream_reader.
  breakup_chunk``; a chunk that fails is skipped and reported as a :class:`ChunkDamage`
  (with its time range from the index), and the next chunk is read;
* a file without a usable summary (cut short by a crash, never closed) is scanned record by
  record from the start. ``mcap``'s ``StreamReader`` does not report where a record starts or
  that the end of the file cut one short (its stream returns short reads), so the record
  framing (opcode, length) is read here and the bodies are parsed by ``mcap``'s record classes.
  A damaged chunk is skipped as above; the scan ends at the data section's end or at the first
  record the file cuts short.

Messages come out per chunk in log-time order, chunks in order of their first message.
"""
from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Message, Schema
from mcap.stream_reader import MAGIC_SIZE, breakup_chunk
from mcap.summary import Summary
from mcap.writer import MCAP0_MAGIC

RECORD_HEADER = 9
"""Opcode (1 byte) + record length (8 bytes)."""
FOOTER_BYTES = RECORD_HEADER + 20
MAX_CHUNK_BYTES = 1 << 30
"""Largest (un)compressed chunk this reader accepts (sportscal writes ~1 MiB chunks)."""


@dataclass(frozen=True)
class ChunkDamage:
    """A chunk that could not be read (skipped), or the point where a cut-short file ends."""

    path: Path
    offset: int
    """Byte offset of the chunk record (or of the cut) in the file."""
    start_ns: int | None
    end_ns: int | None
    """Log times (ns) of the chunk's first and last message, None when unknown."""
    reason: str
    truncated: bool = False

    def describe(self) -> str:
        if self.truncated:
            return f"{self.path}: {self.reason}"
        span = "time range unknown" if self.start_ns is None else \
            f"messages {_ns(self.start_ns)} .. {_ns(self.end_ns)}"
        return f"{self.path}: chunk at byte {self.offset} ({span}) skipped: {self.reason}"


@dataclass(frozen=True)
class McapMessage:
    """One message with its channel (topic, encoding, metadata) and schema (type name)."""

    channel: Channel
    schema: Schema | None
    log_time: int
    data: bytes


def _ns(ns: int | None) -> str:
    sec, nsec = divmod(int(ns or 0), 1_000_000_000)
    return f"{sec}.{nsec:09d} s"


def _describe(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class McapFile:
    """One ``.mcap`` file; :attr:`summary` is None when the file has no intact summary, and
    :attr:`summary_problem` then says why."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.size = self.path.stat().st_size
        self._file = self.path.open("rb")
        if self._file.read(MAGIC_SIZE) != MCAP0_MAGIC:
            self._file.close()
            raise ValueError(f"{self.path} is not an MCAP file (bad magic)")
        self.summary: Summary | None = None
        self.summary_problem: str | None = None
        self._read_summary()
        self.schemas: dict[int, Schema] = dict(self.summary.schemas) if self.summary else {}
        self.channels: dict[int, Channel] = dict(self.summary.channels) if self.summary else {}
        self._assumed: dict[int, tuple[Channel, Schema]] = {}
        self.chunk_crcs: bool | None = None
        """After :meth:`messages`: whether every chunk read carries a CRC (None: no chunk)."""
        self.compressions: set[str] = {c.compression for c in self.summary.chunk_indexes} \
            if self.summary else set()
        """Chunk compressions ('' = none): from the index, or those scanned so far."""

    # ------------------------------------------------------------------ summary
    def _read_summary(self) -> None:
        self._file.seek(max(0, self.size - MAGIC_SIZE))
        if self.size < 2 * MAGIC_SIZE + FOOTER_BYTES or self._file.read() != MCAP0_MAGIC:
            self.summary_problem = ("no MCAP footer (the file ends without its summary: "
                                    "cut short or never closed)")
            return
        try:
            self._file.seek(0)
            summary = SeekingReader(self._file).get_summary()
        except Exception as exc:  # noqa: BLE001 - any unreadable footer: scan instead
            self.summary_problem = f"unreadable MCAP footer/summary: {_describe(exc)}"
            return
        if summary is None:
            self.summary_problem = "the MCAP file has no summary section"
            return
        bad_crc = self._summary_crc_problem()
        if bad_crc:
            self.summary_problem = bad_crc
            return
        stats = summary.statistics
        if stats is not None and stats.message_count and not summary.chunk_indexes:
            self.summary_problem = "the summary has no chunk index (messages outside chunks)"
            return
        self.summary = summary

    def _footer(self) -> tuple[int, int, int, bytes]:
        self._file.seek(self.size - MAGIC_SIZE - FOOTER_BYTES)
        raw = self._file.read(FOOTER_BYTES)
        start, offsets, crc = struct.unpack_from("<QQI", raw, RECORD_HEADER)
        return start, offsets, crc, raw

    def _summary_crc_problem(self) -> str | None:
        """The footer's summary CRC (``mcap`` writes it but its readers never check it)."""
        start, _offsets, crc, raw = self._footer()
        if crc == 0:
            return None
        end = self.size - MAGIC_SIZE - FOOTER_BYTES
        self._file.seek(start)
        got = zlib.crc32(raw[:-4], zlib.crc32(self._file.read(end - start)))
        if got != crc:
            return f"summary CRC mismatch (footer says {crc:08x}, summary gives {got:08x})"
        return None

    def data_section_problem(self) -> str | None:
        """Check the data-section CRC of DataEnd (None: intact or no CRC written)."""
        if self.summary is None:
            return None
        start = self._footer()[0]
        data_end = start - RECORD_HEADER - 4
        self._file.seek(data_end)
        head = self._file.read(RECORD_HEADER + 4)
        if len(head) != RECORD_HEADER + 4 or head[0] != Opcode.DATA_END:
            return f"no DataEnd record before the summary (byte {data_end})"
        want = DataEnd.read(ReadDataStream(io.BytesIO(head[RECORD_HEADER:]))).data_section_crc
        if want == 0:
            return None
        self._file.seek(0)
        crc, left = 0, data_end
        while left:
            block = self._file.read(min(left, 1 << 22))
            crc, left = zlib.crc32(block, crc), left - len(block)
        if crc != want:
            return f"data-section CRC mismatch (DataEnd says {want:08x}, data gives {crc:08x})"
        return None

    def assume_channels(self, topics: list[tuple[str, str]]) -> None:
        """Definitions for channels the file no longer defines (MCAP writes a channel's
        definition into the chunk of its first message, so a damaged first chunk of a file
        without summary takes them along): ``(topic, type)`` in the order the writer declared
        them, numbered as :class:`~.mcap_storage.McapStorage` numbers channels (1, 2, ...) and
        schemas (by first use of each type). Only for files that storage wrote, e.g. listed
        by a sportscal recording's metadata.yaml snapshot."""
        schema_ids: dict[str, int] = {}
        for cid, (topic, msgtype) in enumerate(topics, 1):
            sid = schema_ids.setdefault(msgtype, len(schema_ids) + 1)
            self._assumed[cid] = (
                Channel(id=cid, topic=topic, message_encoding="cdr", schema_id=sid, metadata={}),
                Schema(id=sid, name=msgtype, encoding="ros2msg", data=b""))

    # ------------------------------------------------------------------ messages
    def messages(self, on_damage: Callable[[ChunkDamage], None]) -> Iterator[McapMessage]:
        """Every readable message; each skipped chunk (or the cut) goes to ``on_damage``."""
        if self.summary is not None:
            yield from self._indexed(on_damage)
        else:
            yield from self._scan(on_damage)

    def _indexed(self, on_damage) -> Iterator[McapMessage]:
        """Chunk by chunk through the summary's chunk indexes."""
        crcs = []
        for index in sorted(self.summary.chunk_indexes,
                            key=lambda c: (c.message_start_time, c.chunk_start_offset)):
            try:
                chunk = self._indexed_chunk(index)
                crcs.append(chunk.uncompressed_crc != 0)
                records = breakup_chunk(chunk, validate_crc=True)
                msgs = self._chunk_messages(records, index.message_start_time,
                                            index.message_end_time)
            except Exception as exc:  # noqa: BLE001 - a damaged chunk: skip it
                on_damage(ChunkDamage(self.path, index.chunk_start_offset,
                                      index.message_start_time, index.message_end_time,
                                      _describe(exc)))
                continue
            yield from msgs
        self.chunk_crcs = all(crcs) if crcs else None

    def _indexed_chunk(self, index: ChunkIndex) -> Chunk:
        """The chunk record at ``index``'s offset, checked against the index."""
        if index.chunk_length > MAX_CHUNK_BYTES or \
                index.chunk_start_offset + index.chunk_length > self.size:
            raise ValueError(f"chunk index points outside the file ({index.chunk_length} "
                             f"bytes at {index.chunk_start_offset})")
        self._file.seek(index.chunk_start_offset)
        raw = self._file.read(index.chunk_length)
        opcode, length = struct.unpack_from("<BQ", raw)
        if opcode != Opcode.CHUNK or length != index.chunk_length - RECORD_HEADER:
            raise ValueError(f"record header (opcode 0x{opcode:02x}, {length} bytes) does not "
                             f"match the chunk index ({index.chunk_length - RECORD_HEADER} bytes)")
        chunk = Chunk.read(ReadDataStream(io.BytesIO(raw[RECORD_HEADER:])))
        header = (chunk.message_start_time, chunk.message_end_time, chunk.compression,
                  len(chunk.data), chunk.uncompressed_size)
        indexed = (index.message_start_time, index.message_end_time, index.compression,
                   index.compressed_size, index.uncompressed_size)
        if header != indexed:
            raise ValueError(f"chunk header {header} differs from its index {indexed}")
        return chunk

    def _chunk_messages(self, records, start_ns: int, end_ns: int) -> list[McapMessage]:
        """The chunk's messages (log-time order); its schemas and channels are taken in."""
        out = []
        for rec in records:
            if isinstance(rec, Schema):
                self.schemas.setdefault(rec.id, rec)
            elif isinstance(rec, Channel):
                self.channels.setdefault(rec.id, rec)
            elif isinstance(rec, Message):
                channel = self.channels.get(rec.channel_id)
                if channel is None and rec.channel_id in self._assumed:
                    channel, schema = self._assumed[rec.channel_id]
                    self.channels[channel.id] = channel
                    self.schemas.setdefault(schema.id, schema)
                if channel is None:
                    raise ValueError(f"message on unknown channel {rec.channel_id}")
                if not start_ns <= rec.log_time <= end_ns:
                    raise ValueError(f"message time {rec.log_time} outside the chunk's "
                                     f"{start_ns}..{end_ns}")
                out.append(McapMessage(channel, self.schemas.get(channel.schema_id),
                                       rec.log_time, rec.data))
        out.sort(key=lambda m: m.log_time)
        return out

    def _scan(self, on_damage) -> Iterator[McapMessage]:
        """Record by record from the start, to the data section's end or where the file ends."""
        pos = MAGIC_SIZE
        crcs = []
        while True:
            self._file.seek(pos)
            head = self._file.read(RECORD_HEADER)
            if len(head) < RECORD_HEADER:
                on_damage(ChunkDamage(self.path, pos, None, None,
                                      f"the file ends at byte {self.size} before its data "
                                      "section's end (truncated)", truncated=True))
                break
            opcode, length = struct.unpack("<BQ", head)
            body_at = pos + RECORD_HEADER
            if length > self.size - body_at:
                on_damage(ChunkDamage(self.path, pos, None, None,
                                      f"truncated at byte {pos}: record 0x{opcode:02x} of "
                                      f"{length} bytes, {self.size - body_at} left",
                                      truncated=True))
                break
            if opcode in (Opcode.DATA_END, Opcode.FOOTER):
                break
            if opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.CHUNK):
                body = self._file.read(length)
                yield from self._scanned_record(opcode, body, pos, on_damage, crcs)
            pos = body_at + length
        self.chunk_crcs = all(crcs) if crcs else None

    def _scanned_record(self, opcode: int, body: bytes, pos: int, on_damage,
                        crcs: list[bool]) -> Iterator[McapMessage]:
        """The messages of one record met by the scan (a chunk, or a message, schema or
        channel outside chunks); a record that fails is reported and yields nothing."""
        stream = ReadDataStream(io.BytesIO(body))
        start = end = None
        try:
            if opcode == Opcode.CHUNK:
                start, end = struct.unpack_from("<QQ", body)
                chunk = Chunk.read(stream)
                if chunk.uncompressed_size > MAX_CHUNK_BYTES:
                    raise ValueError(f"implausible uncompressed size {chunk.uncompressed_size}")
                crcs.append(chunk.uncompressed_crc != 0)
                self.compressions.add(chunk.compression)
                yield from self._chunk_messages(breakup_chunk(chunk, validate_crc=True),
                                                start, end)
            elif opcode == Opcode.MESSAGE:
                msg = Message.read(stream, len(body))
                yield from self._chunk_messages([msg], msg.log_time, msg.log_time)
            elif opcode == Opcode.SCHEMA:
                schema = Schema.read(stream)
                self.schemas.setdefault(schema.id, schema)
            else:
                channel = Channel.read(stream)
                self.channels.setdefault(channel.id, channel)
        except Exception as exc:  # noqa: BLE001 - a damaged record: skip it
            on_damage(ChunkDamage(self.path, pos, start, end, _describe(exc)))

    def close(self) -> None:
        self._file.close()
