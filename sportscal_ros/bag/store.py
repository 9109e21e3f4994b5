"""Reading and writing rosbag2 bags (MCAP storage, metadata version 9) with ``rosbags``.

Writing (:class:`BagWriter`): ``rosbags.rosbag2.Writer`` with the MCAP storage plugin,
metadata.yaml version 9, each topic's message definition and RIHS01 type hash from rosbags'
ROS 2 Jazzy type store (the same hashes the Jazzy message packages carry), and zstd
compression of the MCAP chunks (``CompressionMode.STORAGE``: the file stays a plain ``.mcap``
that ``ros2 bag``, Foxglove and the ``mcap`` tools read; metadata.yaml then says
``compression_mode: ''`` as rosbag2's own MCAP chunk compression does). Messages are raw CDR
bytes, e.g. ``rclpy.serialization.serialize_message(msg)``.

Reading (:class:`BagReader`): ``rosbags.rosbag2.Reader`` for intact bags. A bag it refuses
(a truncated ``.mcap`` after a crash or a cut copy, a missing or broken metadata.yaml) is read
by a tolerant record-by-record MCAP scan instead, which keeps every message up to the first
damaged record and then stops; a bag that opens but fails while its messages are read (a
corrupt chunk) stops there too. Either way :attr:`BagReader.error` then says what is wrong and
where, after the readable messages were yielded. Raw message bytes come out as ``bytes``:
``rclpy.serialization.deserialize_message(data, MsgClass)`` gives the rclpy message.

No rclpy at import time (``write_msg`` imports ``rclpy.serialization`` when called).
"""
from __future__ import annotations

import struct
import sys
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml

__all__ = ["BagError", "BagMessage", "BagReader", "BagWriter", "TopicSummary", "MCAP_MAGIC",
           "typestore"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
METADATA_VERSION = 9


class BagError(Exception):
    """A bag that cannot be written or read at all; the message names the path and why."""


@dataclass(frozen=True)
class BagMessage:
    """One message: topic, type name (``pkg/msg/Name``), bag timestamp (ns), raw CDR bytes."""

    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


@dataclass
class TopicSummary:
    """A topic of a bag."""

    name: str
    msgtype: str
    count: int
    type_hash: str = ""
    offered_qos: list = field(default_factory=list)


_TYPESTORE = None


def typestore():
    """rosbags' ROS 2 Jazzy type store (message definitions and RIHS01 hashes)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def _ensure_type(msgtype: str) -> None:
    """Register a message type the Jazzy store lacks from its installed ``.msg`` file."""
    store = typestore()
    if msgtype in store.fielddefs:
        return
    from rosbags.typesys import get_types_from_msg
    pkg, _, name = msgtype.partition("/msg/")
    for prefix in [Path(sys.prefix)] + [Path(p) for p in _ament_prefixes()]:
        path = prefix / "share" / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            store.register(get_types_from_msg(path.read_text(), msgtype))
            return
    raise BagError(f"unknown message type {msgtype!r}: not in the ROS 2 Jazzy type store and "
                   f"no share/{pkg}/msg/{name}.msg found")


def _ament_prefixes() -> list[str]:
    import os
    return [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]


def _qos(reliable: bool, depth: int, transient_local: bool):
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    zero = QosTime(0, 0)  # 0 = RMW_DURATION_UNSPECIFIED (the default)
    return Qos(QosHistory.KEEP_LAST, int(depth),
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)


class BagWriter:
    """Write a new rosbag2 bag folder (MCAP, metadata v9, zstd-compressed chunks).

    Use as a context manager or call :meth:`close`; until closed the ``.mcap`` has no summary
    and metadata.yaml does not exist. ``path`` must not exist yet.
    """

    def __init__(self, path: str | Path, compress: bool = True,
                 custom_data: dict[str, str] | None = None):
        from rosbags.rosbag2 import (CompressionFormat, CompressionMode, StoragePlugin, Writer,
                                     WriterError)
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; give a new output folder")
        try:
            self._writer = Writer(self.path, version=METADATA_VERSION,
                                  storage_plugin=StoragePlugin.MCAP)
            if compress:
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            for key, value in (custom_data or {}).items():
                self._writer.set_custom_data(str(key), str(value))
            self._writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(f"cannot create bag {self.path}: {exc}") from exc
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self._closed = False

    @property
    def topics(self) -> list[str]:
        return list(self._connections)

    def add_topic(self, topic: str, msgtype: str, reliable: bool = True, depth: int = 10,
                  transient_local: bool = False) -> None:
        """Declare a topic (type ``pkg/msg/Name``) with the QoS its publisher offered."""
        if topic in self._connections:
            return
        _ensure_type(msgtype)
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=typestore(),
            offered_qos_profiles=[_qos(reliable, depth, transient_local)])
        self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append raw CDR bytes of a declared topic at ``timestamp_ns`` (bag time)."""
        try:
            conn = self._connections[topic]
        except KeyError:
            raise BagError(f"topic {topic!r} not declared (add_topic first)") from None
        self._writer.write(conn, int(timestamp_ns), bytes(data))
        self.counts[topic] += 1

    def write_msg(self, topic: str, timestamp_ns: int, msg) -> None:
        """Serialize an rclpy message and append it (the topic is declared on first use).

        The CDR bytes are normalised through rosbags (rclpy leaves alignment padding
        uninitialised), so the same messages always give the same file."""
        from rclpy.serialization import serialize_message
        kind = type_name(msg)
        if topic not in self._connections:
            self.add_topic(topic, kind)
        store = typestore()
        raw = serialize_message(msg)
        self.write(topic, timestamp_ns, store.serialize_cdr(store.deserialize_cdr(raw, kind), kind))

    def close(self) -> None:
        """Write the MCAP summary and metadata.yaml (idempotent)."""
        if not self._closed:
            self._closed = True
            self._writer.close()

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def type_name(msg_or_class) -> str:
    """``pkg/msg/Name`` of an rclpy message instance or class."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    pkg = cls.__module__.split(".")[0]
    return f"{pkg}/msg/{cls.__name__}"


# --------------------------------------------------------------------------- reading


def _mcap_files(path: Path) -> list[Path]:
    """The .mcap files of a bag folder (metadata order if readable, else sorted) or file."""
    if path.is_file():
        return [path]
    meta = path / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            files = [path / p for p in info["relative_file_paths"]]
            if files and all(f.is_file() for f in files):
                return files
        except (yaml.YAMLError, KeyError, TypeError, OSError):
            pass
    return sorted(path.glob("*.mcap"))


class BagReader:
    """Read a bag folder (or a single ``.mcap`` file); see the module docstring.

    Attributes after opening: ``topics`` (name -> :class:`TopicSummary`), ``start_ns``,
    ``end_ns`` (bag times of the first and last message), ``message_count``, ``version``
    (metadata version or None), ``storage`` (``mcap``), ``compression`` (chunk compressions
    seen, e.g. ``{'zstd'}``; only known after a scan), ``error`` (None, or what is wrong: set
    at opening for a bag only the tolerant scan can read, and by :meth:`messages` when it
    stops early), ``tolerant`` (True when the tolerant scan is used).
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"no such bag: {self.path}")
        self.error: str | None = None
        self.tolerant = False
        self.version: int | None = None
        self.storage = "mcap"
        self.compression: set[str] = set()
        self.topics: dict[str, TopicSummary] = {}
        self.start_ns = 0
        self.end_ns = 0
        self.message_count = 0
        self._read_metadata_version()
        try:
            self._open_rosbags()
        except Exception as exc:  # noqa: BLE001 - any refusal: try the tolerant scan
            reason = _describe(exc)
            self._reader = None
            files = _mcap_files(self.path)
            if not files:
                raise BagError(f"cannot read bag {self.path}: {reason}") from exc
            self.tolerant = True
            self._scan_summary(files)
            problem = self.error
            self.error = (f"rosbags cannot open {self.path} ({reason})"
                          + (f"; {problem}" if problem else ""))

    # ------------------------------------------------------------------ rosbags (intact bags)
    def _read_metadata_version(self) -> None:
        meta = self.path / "metadata.yaml" if self.path.is_dir() else None
        if meta is not None and meta.is_file():
            try:
                info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
                self.version = int(info["version"])
                self.storage = str(info.get("storage_identifier", "mcap"))
            except (yaml.YAMLError, KeyError, TypeError, ValueError, OSError):
                self.version = None

    def _open_rosbags(self) -> None:
        from rosbags.rosbag2 import Reader
        reader = Reader(self.path)
        reader.open()
        self._reader = reader
        self.message_count = int(reader.message_count)
        self.start_ns = int(reader.start_time) if self.message_count else 0
        self.end_ns = int(reader.end_time) - 1 if self.message_count else 0
        for conn in reader.connections:
            ts = self.topics.get(conn.topic)
            if ts is None:
                qos = [_plain_qos(q) for q in getattr(conn.ext, "offered_qos_profiles", [])]
                self.topics[conn.topic] = TopicSummary(conn.topic, conn.msgtype, conn.msgcount,
                                                       conn.digest or "", qos)
            else:
                ts.count += conn.msgcount

    # ------------------------------------------------------------------ tolerant MCAP scan
    def _scan_summary(self, files: list[Path]) -> None:
        counts: dict[str, int] = {}
        types: dict[str, str] = {}
        start, end, n = None, None, 0
        scan = _McapScan(files)
        for msg in scan.messages(with_data=False):
            counts[msg.topic] = counts.get(msg.topic, 0) + 1
            types[msg.topic] = msg.msgtype
            start = msg.timestamp_ns if start is None else min(start, msg.timestamp_ns)
            end = msg.timestamp_ns if end is None else max(end, msg.timestamp_ns)
            n += 1
        for topic, msgtype in scan.channel_types().items():
            types.setdefault(topic, msgtype)
        self.topics = {t: TopicSummary(t, types[t], counts.get(t, 0)) for t in types}
        self.message_count = n
        self.start_ns, self.end_ns = (start or 0), (end or 0)
        self.compression = scan.compressions
        self.error = scan.error

    # ------------------------------------------------------------------ public
    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Messages in bag-time order (of the chosen topics), until the end or the first
        damage; after an early stop :attr:`error` says why."""
        wanted = set(topics) if topics is not None else None
        if self._reader is None:
            scan = _McapScan(_mcap_files(self.path))
            for msg in scan.messages():
                if wanted is None or msg.topic in wanted:
                    yield msg
            self.compression |= scan.compressions
            if scan.error:
                self.error = scan.error
            return
        conns = [c for c in self._reader.connections if wanted is None or c.topic in wanted]
        if not conns:
            return
        n = 0
        try:
            for conn, timestamp, data in self._reader.messages(connections=conns):
                n += 1
                yield BagMessage(conn.topic, conn.msgtype, int(timestamp), bytes(data))
        except Exception as exc:  # noqa: BLE001 - damaged data: report and stop
            self.error = f"bag {self.path} is damaged after {n} messages: {_describe(exc)}"

    def close(self) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _plain_qos(qos) -> dict:
    out = {}
    for key, value in qos._asdict().items():
        if hasattr(value, "name"):
            value = value.name.lower()
        elif hasattr(value, "_asdict"):
            value = dict(value._asdict())
        out[key] = value
    return out


def _describe(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text if type(exc).__name__ in text else f"{type(exc).__name__}: {text}"


class _Truncated(Exception):
    pass


class _McapScan:
    """Record-by-record reader of MCAP files that stops at the first damaged record."""

    def __init__(self, files: list[Path]):
        self.files = files
        self.error: str | None = None
        self.compressions: set[str] = set()
        self._schemas: dict[tuple[int, int], str] = {}
        self._channels: dict[tuple[int, int], tuple[str, int]] = {}

    def channel_types(self) -> dict[str, str]:
        return {topic: self._schemas.get((f, sid), "") for (f, _), (topic, sid)
                in self._channels.items()}

    def messages(self, with_data: bool = True) -> Iterator[BagMessage]:
        n = 0
        for fi, path in enumerate(self.files):
            try:
                data = path.read_bytes()
            except OSError as exc:
                self.error = f"cannot read {path}: {exc.strerror}"
                return
            if not data.startswith(MCAP_MAGIC):
                self.error = f"{path} is not an MCAP file (bad magic)"
                return
            try:
                for msg in self._records(fi, data, len(MCAP_MAGIC), len(data), with_data):
                    n += 1
                    yield msg
            except _Truncated as exc:
                self.error = f"{path}: {exc}; kept the {n} messages before it"
                return

    def _records(self, fi: int, buf: bytes, pos: int, end: int, with_data: bool,
                 in_chunk: bool = False) -> Iterator[BagMessage]:
        while pos < end:
            if end - pos < 9:
                raise _Truncated(f"truncated at byte {pos} (partial record header)")
            op = buf[pos]
            (length,) = struct.unpack_from("<Q", buf, pos + 1)
            body = pos + 9
            if length > end - body:
                raise _Truncated(f"truncated at byte {pos}: record 0x{op:02x} of {length} bytes, "
                                 f"{end - body} left")
            rec_end = body + length
            try:
                if op == 0x03:    # Schema
                    (sid,) = struct.unpack_from("<H", buf, body)
                    name, _ = _string(buf, body + 2)
                    self._schemas[(fi, sid)] = name
                elif op == 0x04:  # Channel
                    cid, sid = struct.unpack_from("<HH", buf, body)
                    topic, _ = _string(buf, body + 4)
                    self._channels[(fi, cid)] = (topic, sid)
                elif op == 0x05:  # Message
                    cid, _seq, log_time = struct.unpack_from("<HIQ", buf, body)
                    topic, sid = self._channels.get((fi, cid), (None, None))
                    if topic is None:
                        raise _Truncated(f"message at byte {pos} on unknown channel {cid}")
                    payload = bytes(buf[body + 22:rec_end]) if with_data else b""
                    yield BagMessage(topic, self._schemas.get((fi, sid), ""), log_time, payload)
                elif op == 0x06:  # Chunk
                    if in_chunk:
                        raise _Truncated(f"nested chunk at byte {pos}")
                    _s, _e, usize, crc = struct.unpack_from("<QQQI", buf, body)
                    comp, p = _string(buf, body + 28)
                    (csize,) = struct.unpack_from("<Q", buf, p)
                    if p + 8 + csize > rec_end:
                        raise _Truncated(f"chunk at byte {pos} overruns its record")
                    inner = _decompress(bytes(buf[p + 8:p + 8 + csize]), comp, usize)
                    if comp:
                        self.compressions.add(comp)
                    if len(inner) != usize or (crc and zlib.crc32(inner) != crc):
                        raise _Truncated(f"chunk at byte {pos} fails its size/CRC check")
                    yield from self._records(fi, inner, 0, len(inner), with_data, True)
                elif op in (0x0F, 0x02) and not in_chunk:  # DataEnd, Footer: data section over
                    return
            except (struct.error, UnicodeDecodeError, ValueError) as exc:
                raise _Truncated(f"damaged record 0x{op:02x} at byte {pos}: {exc}") from exc
            pos = rec_end
        if not in_chunk:
            raise _Truncated(f"file ends at byte {end} without its summary/footer (truncated)")


def _string(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    if pos + 4 + n > len(buf):
        raise ValueError("string overruns the record")
    return bytes(buf[pos + 4:pos + 4 + n]).decode(), pos + 4 + n


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    try:
        if compression == "":
            return data
        if compression == "zstd":
            if sys.version_info >= (3, 14):
                from compression import zstd
            else:
                from backports import zstd
            return zstd.decompress(data)
        if compression == "lz4":
            from lz4.frame import decompress
            return decompress(data)
    except Exception as exc:  # noqa: BLE001 - corrupt compressed data
        raise ValueError(f"cannot decompress {compression} chunk: {exc}") from exc
    raise ValueError(f"unsupported chunk compression {compression!r}")
