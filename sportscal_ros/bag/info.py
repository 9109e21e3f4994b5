"""``sportscal-bag info DIR``: topics, types, message counts, duration of a bag.

Reads the summary only (fast); ``--check`` also reads every message (decompression and CRC
checks). A bag that is damaged is described as far as it is readable, the damage is reported,
and the exit status is 1.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from .store import BagReader


def _chunk_compressions(reader: BagReader) -> set[str]:
    """Chunk compressions from rosbags' MCAP index (empty string: uncompressed)."""
    found: set[str] = set()
    storage = getattr(getattr(reader, "_reader", None), "storage", None)
    for st in getattr(storage, "storages", [storage]):
        for chunk in getattr(st, "chunks", []) or []:
            found.add(getattr(chunk, "compression", ""))
    return found


def bag_info(bag: str | Path, check: bool = False) -> dict:
    """What :func:`format_info` prints, as a dict (``error`` None for an intact bag)."""
    path = Path(bag)
    with BagReader(path) as reader:
        comp = set(reader.compression) or _chunk_compressions(reader)
        counted = None
        if check and not reader.tolerant:
            counted = {}
            for msg in reader.messages():
                counted[msg.topic] = counted.get(msg.topic, 0) + 1
        files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
        topics = [{"name": t.name, "type": t.msgtype, "count": t.count,
                   "type_hash": t.type_hash} for t in reader.topics.values()]
        error = reader.error
        if counted is not None and not error:
            short = {t["name"]: (counted.get(t["name"], 0), t["count"]) for t in topics
                     if counted.get(t["name"], 0) != t["count"]}
            if short:
                error = "message counts differ from the summary: " + ", ".join(
                    f"{k} read {a} of {b}" for k, (a, b) in short.items())
        if counted is not None:
            for t in topics:
                t["read"] = counted.get(t["name"], 0)
        return {
            "path": str(path), "storage": reader.storage, "version": reader.version,
            "compression": sorted(c or "none" for c in comp),
            "files": [{"name": f.name, "bytes": f.stat().st_size} for f in files],
            "bytes": sum(f.stat().st_size for f in files),
            "duration_s": reader.duration_s, "start_ns": reader.start_ns,
            "end_ns": reader.end_ns, "messages": reader.message_count,
            "topics": topics, "tolerant_read": reader.tolerant, "error": error,
        }


def format_info(info: dict) -> str:
    """Human-readable form of :func:`bag_info`."""
    def when(ns: int) -> str:
        sec, nsec = divmod(int(ns), 1_000_000_000)
        return time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(sec)) + \
            f".{nsec:09d} UTC ({sec}.{nsec:09d})"

    version = f"rosbag2 metadata version {info['version']}" if info["version"] else \
        "no readable metadata.yaml"
    lines = [
        f"bag:          {info['path']}",
        f"storage:      {info['storage']} ({version}); chunk compression: "
        f"{', '.join(info['compression']) or 'unknown'}",
        "files:        " + ", ".join(f"{f['name']} ({f['bytes'] / 1e6:.2f} MB)"
                                     for f in info["files"]),
        f"duration:     {info['duration_s']:.3f} s",
    ]
    if info["messages"]:
        lines += [f"start:        {when(info['start_ns'])}", f"end:          {when(info['end_ns'])}"]
    lines.append(f"messages:     {info['messages']}")
    lines.append("topics:")
    width = max([len(t["name"]) for t in info["topics"]] + [5])
    twidth = max([len(t["type"]) for t in info["topics"]] + [4])
    for t in info["topics"]:
        read = f" (read {t['read']})" if "read" in t else ""
        lines.append(f"  {t['name']:<{width}}  {t['type']:<{twidth}}  {t['count']:>6} msgs"
                     f"{read}  {t['type_hash']}".rstrip())
    if info["error"]:
        lines.append(f"error:        {info['error']}")
    return "\n".join(lines)


def main_args(args) -> int:
    info = bag_info(args.bag, check=args.check)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 1 if info["error"] else 0
