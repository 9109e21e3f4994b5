"""rosbags storage plugin that writes the MCAP file through the ``mcap`` library.

rosbags' own MCAP writer stores every chunk with CRC 0 and no data-section CRC, so damage
inside a chunk cannot be told from data. :class:`McapStorage` implements rosbags'
``StorageWriter`` protocol on ``mcap.writer.Writer`` instead, with

* chunk CRCs (CRC-32 of the uncompressed records), the data-section CRC in DataEnd and the
  summary CRC in the footer, all computed by ``mcap``;
* zstd chunk compression (rosbags' ``CompressionMode.STORAGE``) or none;
* chunks closed by ``mcap`` at :data:`CHUNK_MAX_BYTES`, or earlier by :meth:`McapStorage.flush`,
  which also hands everything written to the operating system (``sportscal_ros.bag.store.
  BagWriter`` bounds chunks by time with it: ``mcap`` bounds them by bytes only).

The layout is what rosbag2's MCAP plugin writes: profile ``ros2``, one schema (``ros2msg`` or
``ros2idl``) per message type, channels with ``cdr`` encoding and ``offered_qos_profiles`` in
their metadata, and a ``rosbag2`` metadata record holding the final metadata.yaml text.
"""
from __future__ import annotations

from pathlib import Path

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Connection, MessageDefinitionFormat
from rosbags.rosbag2 import CompressionMode, StoragePlugin, Writer

CHUNK_MAX_BYTES = 1024 * 1024
"""Uncompressed chunk size (bytes) at which ``mcap`` closes a chunk by itself."""


class McapStorage:
    """Writes ``<bag>/<bag name>.mcap``; see the module docstring."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        self.path = path / f"{path.name}.mcap"
        self._file = self.path.open("xb")
        self._mcap = McapWriter(self._file, chunk_size=CHUNK_MAX_BYTES,
                                compression=CompressionType.ZSTD
                                if compression == CompressionMode.STORAGE
                                else CompressionType.NONE,
                                enable_crcs=True, enable_data_crcs=True)
        self._mcap.start(profile="ros2", library=f"sportscal {LIBRARY_IDENTIFIER}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[int, int] = {}
        self.flush()

    def add_msgtype(self, connection: Connection) -> None:
        encoding = "ros2idl" if connection.msgdef.format == MessageDefinitionFormat.IDL \
            else "ros2msg"
        self._schemas[connection.msgtype] = self._mcap.register_schema(
            connection.msgtype, encoding, connection.msgdef.data.encode())

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        self._channels[connection.id] = self._mcap.register_channel(
            connection.topic, connection.ext.serialization_format,
            self._schemas[connection.msgtype],
            {"offered_qos_profiles": offered_qos_profiles})

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        self._mcap.add_message(self._channels[connection.id], log_time=timestamp,
                               data=bytes(data), publish_time=timestamp)

    def flush(self) -> None:
        """Close the open chunk (if any) and hand everything written to the OS."""
        self._mcap.flush()

    def close(self, version: int, metadata: str) -> None:
        """Write the ``rosbag2`` metadata record, the summary and the footer."""
        del version
        self.flush()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": metadata})
        self._mcap.finish()
        self._file.close()

    def abort(self) -> None:
        """Keep what was written (a bag without summary: ``sportscal-bag reindex`` repairs it)."""
        try:
            self.flush()
        finally:
            self._file.close()


class Rosbag2Writer(Writer):
    """``rosbags.rosbag2.Writer`` (metadata.yaml, definitions, hashes) on :class:`McapStorage`."""

    STORAGE_PLUGINS = {StoragePlugin.MCAP: McapStorage}
