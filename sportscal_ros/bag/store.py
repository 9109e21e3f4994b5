"""Reading and writing rosbag2 bags (MCAP storage, metadata version 9) with ``rosbags`` and
``mcap``.

Writing (:class:`BagWriter`): ``rosbags.rosbag2.Writer`` (metadata.yaml version 9, each topic's
message definition and RIHS01 type hash from rosbags' ROS 2 Jazzy type store, the same hashes
the Jazzy message packages carry) with :class:`~.mcap_storage.McapStorage`, which writes the
MCAP file through the ``mcap`` library: zstd-compressed chunks with CRCs, the data-section CRC
and the summary CRC. metadata.yaml says ``compression_mode: ''`` as rosbag2's own MCAP chunk
compression does. Chunks hold at most :data:`CHUNK_MAX_S` of bag time and metadata.yaml is
written when the bag is opened and again with every chunk (:mod:`.metadata`), so a killed
recording keeps all but its last chunk and has a metadata.yaml (``sportscal-bag reindex``
then adds the missing summary). Messages are raw CDR bytes, e.g.
``rclpy.serialization.serialize_message(msg)``.

Reading (:class:`BagReader`): the ``mcap`` library, one chunk at a time (:mod:`.mcap_read`).
A chunk that is damaged (CRC, decompression, a header that disagrees with its index) is
skipped, reported with its time range, and every other chunk is still read; a file without
summary (cut short, never closed) is scanned record by record up to where it ends; a missing
or broken metadata.yaml (not YAML, not UTF-8) leaves the MCAP alone to be read.
:attr:`BagReader.problems` lists what was wrong, :attr:`BagReader.error` joins them (None for
an intact bag). Raw message bytes come out as ``bytes``:
``rclpy.serialization.deserialize_message(data, MsgClass)`` gives the rclpy message.

No rclpy at import time (``write_msg`` imports ``rclpy.serialization`` when called).
"""
from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .mcap_read import ChunkDamage, McapFile
from .metadata import INCOMPLETE_KEY, read_metadata, write_snapshot

__all__ = ["BagError", "BagMessage", "BagReader", "BagWriter", "CHUNK_MAX_S", "TopicSummary",
           "ensure_type", "type_name", "typestore"]

METADATA_VERSION = 9
CHUNK_MAX_S = 0.5
"""Longest stretch of bag time (s) one chunk holds: what a killed recording can lose."""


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


def ensure_type(msgtype: str, definition: str | None = None) -> None:
    """Register a message type the Jazzy store lacks: from ``definition`` (a bag's ``ros2msg``
    schema text) or else from its installed ``.msg`` file."""
    store = typestore()
    if msgtype in store.fielddefs:
        return
    from rosbags.typesys import get_types_from_msg
    if definition:
        store.register(get_types_from_msg(definition, msgtype))
        return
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
    """Write a new rosbag2 bag folder (MCAP, metadata v9, zstd-compressed chunks with CRCs).

    Use as a context manager or call :meth:`close`; until closed the ``.mcap`` has no summary
    and metadata.yaml is a snapshot marked incomplete. ``path`` must not exist yet.
    """

    def __init__(self, path: str | Path, compress: bool = True,
                 custom_data: dict[str, str] | None = None):
        from rosbags.rosbag2 import (CompressionFormat, CompressionMode, StoragePlugin,
                                     WriterError)

        from .mcap_storage import Rosbag2Writer
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; give a new output folder")
        try:
            self._writer = Rosbag2Writer(self.path, version=METADATA_VERSION,
                                         storage_plugin=StoragePlugin.MCAP)
            if compress:
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            for key, value in (custom_data or {}).items():
                self._writer.set_custom_data(str(key), str(value))
            self._writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(f"cannot create bag {self.path}: {exc}") from exc
        self._mcap_name = self._writer.storage.path.name
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.chunk_start_ns: int | None = None
        """Bag time of the first message of the open chunk (None: no open chunk)."""
        self._closed = False
        write_snapshot(self._writer, self._mcap_name)

    @property
    def topics(self) -> list[str]:
        return list(self._connections)

    def add_topic(self, topic: str, msgtype: str, reliable: bool = True, depth: int = 10,
                  transient_local: bool = False) -> None:
        """Declare a topic (type ``pkg/msg/Name``) with the QoS its publisher offered."""
        if topic in self._connections:
            return
        ensure_type(msgtype)
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=typestore(),
            offered_qos_profiles=[_qos(reliable, depth, transient_local)])
        self.counts[topic] = 0
        write_snapshot(self._writer, self._mcap_name)

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append raw CDR bytes of a declared topic at ``timestamp_ns`` (bag time)."""
        try:
            conn = self._connections[topic]
        except KeyError:
            raise BagError(f"topic {topic!r} not declared (add_topic first)") from None
        timestamp_ns = int(timestamp_ns)
        if self.chunk_start_ns is not None and \
                abs(timestamp_ns - self.chunk_start_ns) >= CHUNK_MAX_S * 1e9:
            self.flush()
        if self.chunk_start_ns is None:
            self.chunk_start_ns = timestamp_ns
        self._writer.write(conn, timestamp_ns, bytes(data))
        self.counts[topic] += 1

    def flush(self) -> None:
        """Close the open chunk, hand the file to the OS and update metadata.yaml."""
        if self.chunk_start_ns is not None and not self._closed:
            self._writer.storage.flush()
            self.chunk_start_ns = None
            write_snapshot(self._writer, self._mcap_name)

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
        """Write the MCAP summary and the final metadata.yaml (idempotent)."""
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


class BagReader:
    """Read a bag folder (or a single ``.mcap`` file); see the module docstring.

    Attributes after opening: ``topics`` (name -> :class:`TopicSummary`), ``start_ns``,
    ``end_ns`` (bag times of the first and last message), ``message_count``, ``version``
    (metadata version or None), ``storage`` (``mcap``), ``compression`` (chunk compressions,
    e.g. ``{'zstd'}``), ``files`` (the :class:`~.mcap_read.McapFile` of each ``.mcap``),
    ``tolerant`` (True when a file has no intact summary and was scanned), ``problems`` (what
    is wrong, in the order found; :meth:`messages` adds each chunk it skips), ``damages``
    (the skipped chunks and cuts among them, as :class:`~.mcap_read.ChunkDamage`) and
    ``error`` (the problems joined, None for an intact bag).
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"no such bag: {self.path}")
        self.problems: list[str] = []
        self.damages: list[ChunkDamage] = []
        self.metadata: dict | None = None
        if self.path.is_dir():
            self.metadata, problem = read_metadata(self.path)
            if problem:
                self._problem(f"{problem}: the MCAP alone is read")
            elif self._incomplete:
                self._problem(f"{self.path} is a recording that was not closed (killed?): "
                              "`sportscal-bag reindex` repairs it")
        self.version = _int_or_none((self.metadata or {}).get("version"))
        self.storage = str((self.metadata or {}).get("storage_identifier", "mcap"))
        paths = self._mcap_paths()
        if not paths:
            raise BagError(f"cannot read bag {self.path}: no .mcap file in it")
        self.files: list[McapFile] = []
        try:
            for p in paths:
                self.files.append(McapFile(p))
        except (ValueError, OSError) as exc:
            self.close()
            raise BagError(f"cannot read bag {self.path}: {exc}") from exc
        if self._incomplete and len(self.files) == 1:
            self.files[0].assume_channels([(name, str(meta.get("type", ""))) for name, meta
                                           in self._topic_metadata().items()])
        self.tolerant = any(f.summary is None for f in self.files)
        for f in self.files:
            if f.summary_problem:
                self._problem(f"{f.path}: {f.summary_problem}; read record by record")
        self.topics: dict[str, TopicSummary] = {}
        self.start_ns = self.end_ns = self.message_count = 0
        if self.tolerant:
            self._count_by_scanning()
        else:
            self._count_from_summaries()

    # ------------------------------------------------------------------ opening
    @property
    def _incomplete(self) -> bool:
        """metadata.yaml is the snapshot of a sportscal recording that was never closed."""
        return INCOMPLETE_KEY in ((self.metadata or {}).get("custom_data") or {})

    def _problem(self, text: str) -> None:
        if text not in self.problems:
            self.problems.append(text)

    def _mcap_paths(self) -> list[Path]:
        if self.path.is_file():
            return [self.path]
        listed = [self.path / p for p in (self.metadata or {}).get("relative_file_paths") or []
                  if isinstance(p, str)]
        if listed and all(p.is_file() for p in listed):
            return listed
        return sorted(self.path.glob("*.mcap"))

    def _topic(self, channel, schema) -> TopicSummary:
        ts = self.topics.get(channel.topic)
        if ts is None:
            msgtype = schema.name if schema is not None else ""
            meta = self._topic_metadata().get(channel.topic, {})
            qos = meta.get("offered_qos_profiles") or \
                _yaml_list(channel.metadata.get("offered_qos_profiles", ""))
            ts = self.topics[channel.topic] = TopicSummary(
                channel.topic, msgtype, 0, str(meta.get("type_description_hash") or ""),
                qos if isinstance(qos, list) else [])
        return ts

    def _topic_metadata(self) -> dict[str, dict]:
        out = {}
        for entry in (self.metadata or {}).get("topics_with_message_count") or []:
            meta = entry.get("topic_metadata") if isinstance(entry, dict) else None
            if isinstance(meta, dict) and "name" in meta:
                out[meta["name"]] = meta
        return out

    def _count_from_summaries(self) -> None:
        starts, ends = [], []
        for f in self.files:
            stats = f.summary.statistics
            counts = stats.channel_message_counts if stats else {}
            for cid, channel in f.channels.items():
                self._topic(channel, f.schemas.get(channel.schema_id)).count += \
                    int(counts.get(cid, 0))
            if stats and stats.message_count:
                self.message_count += stats.message_count
                starts.append(stats.message_start_time)
                ends.append(stats.message_end_time)
        self.start_ns, self.end_ns = (min(starts), max(ends)) if starts else (0, 0)

    def _count_by_scanning(self) -> None:
        times = []
        for msg in self.messages():
            self.topics[msg.topic].count += 1
            times.append(msg.timestamp_ns)
        for f in self.files:
            for channel in f.channels.values():
                self._topic(channel, f.schemas.get(channel.schema_id))
        self.message_count = len(times)
        self.start_ns, self.end_ns = (min(times), max(times)) if times else (0, 0)

    # ------------------------------------------------------------------ public
    @property
    def error(self) -> str | None:
        return "; ".join(self.problems) if self.problems else None

    @property
    def compression(self) -> set[str]:
        return set().union(*(f.compressions for f in self.files))

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0

    def messages(self, topics: Iterable[str] | None = None,
                 on_problem: Callable[[str], None] | None = None) -> Iterator[BagMessage]:
        """Every readable message (of the chosen topics), per chunk in bag-time order, chunks
        in the order of their first message. A damaged chunk is skipped: its description
        (file, byte offset, time range, what is wrong) is added to :attr:`problems` and, the
        first time it is found, given to ``on_problem`` at once."""
        wanted = set(topics) if topics is not None else None

        def damaged(d: ChunkDamage) -> None:
            text = d.describe()
            if text not in self.problems:
                self.problems.append(text)
                self.damages.append(d)
                if on_problem is not None:
                    on_problem(text)
        for f in self.files:
            for m in f.messages(damaged):
                if wanted is None or m.channel.topic in wanted:
                    if m.channel.topic not in self.topics:
                        self._topic(m.channel, m.schema)
                    yield BagMessage(m.channel.topic, m.schema.name if m.schema else "",
                                     m.log_time, m.data)

    def close(self) -> None:
        for f in getattr(self, "files", []):
            f.close()
        self.files = []

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _int_or_none(value) -> int | None:
    try:
        return int(value)
    except (TypeError, ValueError):
        return None


def _yaml_list(text: str) -> list:
    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []
