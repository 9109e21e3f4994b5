"""``sportscal-bag reindex DIR``: rewrite a bag into a complete one (summary, indexes, CRCs).

For a recording that was killed (an MCAP file without summary or footer, a metadata.yaml
snapshot marked incomplete), a bag with damaged chunks, or a bag written before sportscal
wrote CRCs. Every readable message is copied, in order and byte for byte, into a new bag
written by :class:`~.store.BagWriter` (so rosbags' readers, the ``mcap`` library and rosbag2
open it), with the topics, types, definitions, QoS and custom data of the old one; the new bag
then replaces the old folder. What could not be read (a skipped chunk, the cut of a
truncated file) is listed; those messages are lost.
"""
from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

from .metadata import INCOMPLETE_KEY
from .store import BagError, BagReader, BagWriter, ensure_type


def _qos_args(offered: list) -> dict:
    first = offered[0] if offered and isinstance(offered[0], dict) else {}
    return {"reliable": str(first.get("reliability", "reliable")).lower() != "best_effort",
            "depth": int(first.get("depth") or 10),
            "transient_local": str(first.get("durability", "")).lower() == "transient_local"}


def reindex(bag: str | Path, log=print) -> int:
    """Rewrite ``bag`` in place; returns the exit status (0; what was lost is logged)."""
    path = Path(bag)
    if not path.is_dir():
        raise BagError(f"{path} is not a bag folder (reindex rewrites rosbag2 bag folders)")
    work = Path(tempfile.mkdtemp(prefix=f".{path.name}.reindex-", dir=path.parent))
    try:
        new = work / path.name
        with BagReader(path) as reader:
            custom = {k: str(v) for k, v in
                      ((reader.metadata or {}).get("custom_data") or {}).items()
                      if k != INCOMPLETE_KEY}
            definitions = {s.name: s.data.decode("utf-8", "replace")
                           for f in reader.files for s in f.schemas.values()}
            with BagWriter(new, compress=reader.compression != {""},
                           custom_data=custom) as writer:
                for topic in reader.topics.values():
                    ensure_type(topic.msgtype, definitions.get(topic.msgtype))
                    writer.add_topic(topic.name, topic.msgtype, **_qos_args(topic.offered_qos))
                for msg in reader.messages():
                    writer.write(msg.topic, msg.timestamp_ns, msg.data)
            lost = [d.describe() for d in reader.damages]
            kept = dict(writer.counts)
        old = work / f"{path.name}.old"
        path.rename(old)
        new.rename(path)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    log(f"reindex: {path}: wrote {sum(kept.values())} messages "
        f"({', '.join(f'{t} {n}' for t, n in kept.items()) or 'none'}) with a summary, "
        "chunk indexes and CRCs")
    for problem in lost:
        log(f"reindex: not copied: {problem}")
    return 0


def main_args(args) -> int:
    return reindex(args.bag, log=lambda s: print(s, file=sys.stderr, flush=True))
