"""``sportscal-bag info DIR``: topics, types, message counts, duration of a bag.

Reads the summary only (fast). ``--check`` reads everything and names what is broken: the
summary CRC, the data-section CRC, every chunk (its record against its index, decompression,
CRC), every message's CDR (deserialised with rosbags as its schema's type) and the counts
against the summary. A damaged chunk is skipped and the others are still read; a damaged bag
is described as far as it is readable, its problems are listed, and the exit status is 1.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from .store import BagError, BagReader, ensure_type, typestore


def check_messages(reader: BagReader) -> tuple[dict[str, int], list[str]]:
    """Read every message: per-topic counts of the messages read, and the problems found
    (damaged chunks, CDR that does not deserialise, data-section CRC, counts)."""
    counted: dict[str, int] = {}
    bad_cdr: list[str] = []
    definitions = {s.name: s.data.decode("utf-8", "replace")
                   for f in reader.files for s in f.schemas.values()}
    store = typestore()
    for k, msg in enumerate(reader.messages()):
        counted[msg.topic] = counted.get(msg.topic, 0) + 1
        try:
            ensure_type(msg.msgtype, definitions.get(msg.msgtype))
            store.deserialize_cdr(msg.data, msg.msgtype)
        except BagError as exc:
            bad_cdr.append(f"cannot check the CDR of {msg.topic}: {exc}")
        except Exception as exc:  # noqa: BLE001 - any deserialisation failure is the finding
            sec, nsec = divmod(msg.timestamp_ns, 1_000_000_000)
            bad_cdr.append(f"message {k} on {msg.topic} at {sec}.{nsec:09d} s does not "
                           f"deserialise as {msg.msgtype}: {type(exc).__name__}: {exc}")
    problems = list(reader.problems) + list(dict.fromkeys(bad_cdr))
    for f in reader.files:
        crc = f.data_section_problem()
        if crc:
            problems.append(f"{f.path}: {crc}")
    if not reader.tolerant:
        short = [f"{t.name} read {counted.get(t.name, 0)} of {t.count}"
                 for t in reader.topics.values() if counted.get(t.name, 0) != t.count]
        if short:
            problems.append("message counts differ from the summary: " + ", ".join(short))
    return counted, problems


def bag_info(bag: str | Path, check: bool = False) -> dict:
    """What :func:`format_info` prints, as a dict (``error`` None for an intact bag)."""
    path = Path(bag)
    with BagReader(path) as reader:
        counted, problems = check_messages(reader) if check else (None, list(reader.problems))
        topics = [{"name": t.name, "type": t.msgtype, "count": t.count,
                   "type_hash": t.type_hash} for t in reader.topics.values()]
        if counted is not None:
            for t in topics:
                t["read"] = counted.get(t["name"], 0)
        crcs = [f.chunk_crcs for f in reader.files if f.chunk_crcs is not None]
        files = [f.path for f in reader.files]
        return {
            "path": str(path), "storage": reader.storage, "version": reader.version,
            "compression": sorted(c or "none" for c in reader.compression),
            "chunk_crcs": all(crcs) if crcs else None,
            "files": [{"name": f.name, "bytes": f.stat().st_size} for f in files],
            "bytes": sum(f.stat().st_size for f in files),
            "duration_s": reader.duration_s, "start_ns": reader.start_ns,
            "end_ns": reader.end_ns, "messages": reader.message_count,
            "topics": topics, "tolerant_read": reader.tolerant,
            "problems": problems, "error": "; ".join(problems) if problems else None,
        }


def format_info(info: dict) -> str:
    """Human-readable form of :func:`bag_info`."""
    def when(ns: int) -> str:
        sec, nsec = divmod(int(ns), 1_000_000_000)
        return time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(sec)) + \
            f".{nsec:09d} UTC ({sec}.{nsec:09d})"

    version = f"rosbag2 metadata version {info['version']}" if info["version"] else \
        "no readable metadata.yaml"
    crcs = {True: "", False: " (chunks without CRCs: damage inside them shows only if they "
                            "fail to decompress or deserialise)", None: ""}[info["chunk_crcs"]]
    lines = [
        f"bag:          {info['path']}",
        f"storage:      {info['storage']} ({version}); chunk compression: "
        f"{', '.join(info['compression']) or 'unknown'}{crcs}",
        "files:        " + ", ".join(f"{f['name']} ({f['bytes'] / 1e6:.2f} MB)"
                                     for f in info["files"]),
        f"duration:     {info['duration_s']:.3f} s",
    ]
    if info["messages"]:
        lines += [f"start:        {when(info['start_ns'])}",
                  f"end:          {when(info['end_ns'])}"]
    lines.append(f"messages:     {info['messages']}")
    lines.append("topics:")
    width = max([len(t["name"]) for t in info["topics"]] + [5])
    twidth = max([len(t["type"]) for t in info["topics"]] + [4])
    for t in info["topics"]:
        read = f" (read {t['read']})" if "read" in t else ""
        lines.append(f"  {t['name']:<{width}}  {t['type']:<{twidth}}  {t['count']:>6} msgs"
                     f"{read}  {t['type_hash']}".rstrip())
    lines += [f"error:        {p}" for p in info["problems"]]
    return "\n".join(lines)


def main_args(args) -> int:
    info = bag_info(args.bag, check=args.check)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 1 if info["error"] else 0
