"""A bag's ``metadata.yaml`` (rosbag2 version 9): tolerant reading, and the snapshot a
recording keeps up to date while it runs.

rosbags writes the final metadata.yaml when a bag is closed. A recording that is killed never
gets there, so :func:`write_snapshot` writes one when the bag is opened and again whenever a
chunk reaches the file: the same keys, with the counts and times of what is in the file so
far and ``custom_data.sportscal_recording: incomplete`` until the bag is closed properly.
"""
from __future__ import annotations

from pathlib import Path

import yaml

FILENAME = "metadata.yaml"
INCOMPLETE_KEY = "sportscal_recording"


def read_metadata(folder: Path) -> tuple[dict | None, str | None]:
    """``rosbag2_bagfile_information`` of ``folder/metadata.yaml`` and None, or None and what is
    wrong with it (missing, not UTF-8 text, not YAML, not a rosbag2 metadata file)."""
    path = folder / FILENAME
    if not path.is_file():
        return None, f"no {FILENAME}"
    try:
        info = yaml.safe_load(path.read_bytes().decode("utf-8"))["rosbag2_bagfile_information"]
    except UnicodeDecodeError as exc:
        return None, f"{path} is not UTF-8 text (byte {exc.start})"
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        return None, f"{path} is not a rosbag2 metadata file ({type(exc).__name__})"
    except OSError as exc:
        return None, f"cannot read {path}: {exc.strerror}"
    if not isinstance(info, dict):
        return None, f"{path} is not a rosbag2 metadata file"
    return info, None


def write_snapshot(writer, mcap_name: str) -> None:
    """Write metadata.yaml for the bag ``writer`` (a ``rosbags.rosbag2.Writer``) is writing.

    Counts are those of the messages handed to the writer so far (those of a killed process's
    open chunk are lost with it); written to a temporary file and renamed, so a reader never
    sees half a file."""
    from rosbags.rosbag2.metadata import dump_qos_v9
    count = sum(writer.counts.values())
    start = writer.min_timestamp if count else 0
    duration = max(0, writer.max_timestamp - writer.min_timestamp) if count else 0
    info = {
        "version": writer.version,
        "storage_identifier": "mcap",
        "relative_file_paths": [mcap_name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": c.topic, "type": c.msgtype,
                                "serialization_format": c.ext.serialization_format,
                                "offered_qos_profiles": dump_qos_v9(c.ext.offered_qos_profiles),
                                "type_description_hash": c.digest},
             "message_count": writer.counts[c.id]}
            for c in writer.connections],
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": mcap_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": {**writer.custom_data,
                        INCOMPLETE_KEY: "incomplete: no MCAP summary yet"},
        "ros_distro": "rosbags",
    }
    path = Path(writer.path) / FILENAME
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
    tmp.replace(path)
