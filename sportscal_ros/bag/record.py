"""``sportscal-bag record TOPIC... -o DIR``: record topics into a new bag (rclpy).

Each topic gets a raw (serialized) subscription as soon as a publisher of it is seen, with the
publishers' reliability and durability (reliable only when every publisher is reliable, as
``ros2 bag record`` does), and its type from the graph, or from ``TOPIC:TYPE``
(``sensor_msgs/msg/Image`` or ``sensor_msgs/Image``). Messages are written as they arrive,
stamped with their receive time. SIGINT/SIGTERM, ``--duration`` or ``--max-messages`` stop the
recording; the bag is then closed properly (summary, metadata.yaml), so everything received is
kept. A recorder that is killed (SIGKILL, a crash, power loss of the process) keeps every chunk
but the open one: a chunk is closed when it spans ``CHUNK_MAX_S`` (0.5 s) of bag time or, on a
timer, when its first message is that old, and metadata.yaml is rewritten with every chunk.
``sportscal-bag reindex DIR`` then gives the bag back its summary.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .store import CHUNK_MAX_S, BagWriter, ensure_type

DISCOVERY_PERIOD_S = 0.2
FLUSH_PERIOD_S = 0.1
"""How often the recorder looks for an open chunk older than ``CHUNK_MAX_S``."""


def parse_topic(spec: str) -> tuple[str, str | None]:
    """``TOPIC`` or ``TOPIC:TYPE`` -> (absolute topic, ``pkg/msg/Name`` or None)."""
    topic, _, msgtype = spec.partition(":")
    topic = topic.strip()
    if not topic:
        raise ValueError(f"empty topic name in {spec!r}")
    if not topic.startswith("/"):
        topic = "/" + topic
    msgtype = msgtype.strip() or None
    if msgtype is not None and "/msg/" not in msgtype:
        pkg, _, name = msgtype.partition("/")
        if not pkg or not name:
            raise ValueError(f"message type must be pkg/msg/Name, got {msgtype!r}")
        msgtype = f"{pkg}/msg/{name}"
    return topic, msgtype


def message_class(msgtype: str):
    """The rclpy message class of ``pkg/msg/Name``."""
    import importlib
    pkg, sub, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{sub}"), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"message type {msgtype!r} is not installed: {exc}") from exc


def record(topics: list[str], output: str | Path, duration: float | None = None,
           max_messages: int | None = None, compress: bool = True,
           log=print) -> int:
    """Record until stopped; returns the exit status (0, also after SIGINT/SIGTERM)."""
    wanted = dict(parse_topic(t) for t in topics)
    if not wanted:
        raise ValueError("give at least one topic")
    from sportscal_ros.dds_profile import ensure_fastdds_profile
    ensure_fastdds_profile()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    writer = BagWriter(output, compress=compress)
    rclpy.init()
    node = Node("sportscal_bag_record")
    subs = {}
    total = {"n": 0}
    started = time.monotonic()
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def make_callback(topic):
        def on_message(raw: bytes) -> None:
            writer.write(topic, time.time_ns(), raw)
            total["n"] += 1
            if max_messages is not None and total["n"] >= max_messages:
                raise _Done()
        return on_message

    def discover() -> None:
        for topic, msgtype in wanted.items():
            if topic in subs:
                continue
            infos = node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            kind = msgtype or infos[0].topic_type
            try:
                ensure_type(kind)
                cls = message_class(kind)
            except Exception as exc:  # noqa: BLE001 - report and never record this topic
                log(f"record: cannot record {topic} ({kind}): {exc}")
                subs[topic] = None
                continue
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                           for i in infos)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for i in infos)
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                             reliability=ReliabilityPolicy.RELIABLE if reliable
                             else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                             else DurabilityPolicy.VOLATILE)
            writer.add_topic(topic, kind, reliable=reliable, depth=10, transient_local=latched)
            subs[topic] = node.create_subscription(cls, topic, make_callback(topic), qos,
                                                   raw=True)
            log(f"record: subscribed {topic} ({kind}, "
                f"{'reliable' if reliable else 'best-effort'})")

    def flush_old_chunk() -> None:
        start = writer.chunk_start_ns
        if start is not None and time.time_ns() - start >= CHUNK_MAX_S * 1e9:
            writer.flush()

    node.create_timer(DISCOVERY_PERIOD_S, discover)
    node.create_timer(FLUSH_PERIOD_S, flush_old_chunk)
    log(f"record: recording {', '.join(wanted)} into {writer.path} (Ctrl-C to stop)")
    try:
        while rclpy.ok():
            if duration is not None and time.monotonic() - started >= duration:
                break
            executor.spin_once(timeout_sec=0.1)
    except (_Done, KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        writer.close()
        node.destroy_node()
        rclpy.try_shutdown()
    counts = ", ".join(f"{t} {n}" for t, n in writer.counts.items()) or "nothing"
    missing = [t for t in wanted if t not in writer.counts]
    log(f"record: wrote {sum(writer.counts.values())} messages to {writer.path} ({counts})"
        + (f"; never saw a publisher of {', '.join(missing)}" if missing else ""))
    return 0


class _Done(Exception):
    """--max-messages reached."""


def main_args(args) -> int:
    return record(args.topics, args.output, args.duration, args.max_messages,
                  compress=not args.no_compress,
                  log=lambda s: print(s, file=sys.stderr, flush=True))
