"""``sportscal-bag play DIR``: republish a bag's messages with their original timing (rclpy).

Each message's raw CDR bytes are deserialized into the rclpy message class of its type
(``rclpy.serialization.deserialize_message``) and published; the gaps between bag timestamps
are kept (divided by ``--rate``). Header stamps are not rewritten. ``--loop`` repeats forever,
``--loops N`` N times. Publishers use the QoS the bag recorded (reliable, depth 10 when it
recorded none). ``--wait-subscribers S`` waits up to S seconds until every played topic has a
subscriber, ``--min-subscribers N`` until it has N (otherwise the first frames go out before
discovery finishes: a recorder that matched first does not mean the node under test has).
A damaged bag plays everything readable: a corrupt chunk is skipped with a warning that names
its time range, the chunks after it are played, a bag cut short plays up to the cut; the
problems are printed again at the end and the exit status is 1. A message larger than the
shared-memory transport carries (``sportscal_ros.dds_profile.largest_message_bytes``) is
published with a warning and counted in the closing line.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .record import message_class
from .store import BagReader

SETTLE_S = 0.5
"""Extra wait after the subscribers showed up (discovery has to finish on their side too)."""


def _qos_for(summary):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    offered = summary.offered_qos[0] if summary.offered_qos else {}
    reliable = str(offered.get("reliability", "reliable")).lower() != "best_effort"
    latched = str(offered.get("durability", "volatile")).lower() == "transient_local"
    depth = int(offered.get("depth") or 10) or 10
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(depth, 10),
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def play(bag: str | Path, rate: float = 1.0, loop: bool = False, loops: int = 1,
         topics: list[str] | None = None, wait_subscribers: float = 0.0,
         min_subscribers: int = 1, log=print) -> int:
    """Play a bag; returns the exit status (1 when the bag is damaged or unknown types)."""
    if not rate > 0:
        raise ValueError(f"--rate must be positive, got {rate}")
    if min_subscribers < 1:
        raise ValueError(f"--min-subscribers must be at least 1, got {min_subscribers}")
    reader = BagReader(bag)
    for problem in reader.problems:
        log(f"play: warning: {problem}")
    chosen = list(reader.topics) if not topics else \
        [t if t.startswith("/") else "/" + t for t in topics]
    unknown = [t for t in chosen if t not in reader.topics]
    if unknown:
        raise ValueError(f"topics not in {bag}: {', '.join(unknown)} "
                         f"(it has {', '.join(reader.topics) or 'none'})")

    from rclpy.serialization import deserialize_message

    from sportscal_ros.dds_profile import ensure_fastdds_profile, largest_message_bytes
    limit = largest_message_bytes(ensure_fastdds_profile())
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    node = Node("sportscal_bag_play")
    pubs, classes = {}, {}
    status = 0
    try:
        for t in chosen:
            summary = reader.topics[t]
            try:
                classes[t] = message_class(summary.msgtype)
            except ValueError as exc:
                log(f"play: skipping {t}: {exc}")
                status = 1
                continue
            pubs[t] = node.create_publisher(classes[t], t, _qos_for(summary))
        if not pubs:
            log("play: nothing to play")
            return 1
        if wait_subscribers > 0:
            deadline = time.monotonic() + wait_subscribers
            while time.monotonic() < deadline and rclpy.ok():
                if all(p.get_subscription_count() >= min_subscribers for p in pubs.values()):
                    break
                time.sleep(0.05)
            lonely = [t for t, p in pubs.items() if p.get_subscription_count() < min_subscribers]
            if lonely:
                log(f"play: fewer than {min_subscribers} subscriber(s) after "
                    f"{wait_subscribers:g} s on {', '.join(lonely)}; playing anyway")
            time.sleep(SETTLE_S)
        sent, bad, oversize = 0, 0, {}
        t_start = time.monotonic()
        passes = 0
        while rclpy.ok():
            passes += 1
            wall0, bag0 = time.monotonic(), None
            for msg in reader.messages(pubs, on_problem=lambda p: log(f"play: warning: {p}")):
                if bag0 is None:
                    bag0 = msg.timestamp_ns
                target = wall0 + (msg.timestamp_ns - bag0) / 1e9 / rate
                while rclpy.ok():
                    left = target - time.monotonic()
                    if left <= 0:
                        break
                    time.sleep(min(left, 0.1))
                if not rclpy.ok():
                    break
                try:
                    ros_msg = deserialize_message(msg.data, classes[msg.topic])
                except Exception as exc:  # noqa: BLE001 - a damaged message: skip it
                    bad += 1
                    log(f"play: cannot deserialize a {msg.msgtype} on {msg.topic} at "
                        f"{msg.timestamp_ns}: {exc}")
                    continue
                if limit is not None and len(msg.data) > limit:
                    if msg.topic not in oversize:
                        log(f"play: warning: {msg.topic}: a {len(msg.data) / 2**20:.1f} MiB "
                            f"message, more than the {limit / 2**20:.1f} MiB the shared-memory "
                            "transport carries: subscribers on this host will not get it "
                            "(they count it as lost); send frames this large compressed")
                    oversize[msg.topic] = oversize.get(msg.topic, 0) + 1
                pubs[msg.topic].publish(ros_msg)
                sent += 1
            if not (loop or passes < loops):
                break
        log(f"play: published {sent} messages from {bag} in "
            f"{time.monotonic() - t_start:.1f} s ({passes} pass{'es' if passes > 1 else ''})"
            + (f", {bad} undecodable" if bad else "")
            + "".join(f", {n} on {t} too large for the transport" for t, n in oversize.items()))
        if reader.problems:
            for problem in reader.problems:
                log(f"play: error: {problem}")
            status = 1
        elif bad:
            status = 1
        time.sleep(0.2)  # let reliable writers hand over the last messages
    except KeyboardInterrupt:
        pass
    finally:
        reader.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return status


def main_args(args) -> int:
    return play(args.bag, args.rate, args.loop, args.loops, args.topics or None,
                args.wait_subscribers, args.min_subscribers,
                log=lambda s: print(s, file=sys.stderr, flush=True))
