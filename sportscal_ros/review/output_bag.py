"""A :class:`~.recording.Recording` from a bag recorded on match day (``record-match``).

Arrival times are the bag's receive timestamps. The node outputs are found by type and name:
``.../camera_pose`` (PoseStamped), ``.../camera_info`` (CameraInfo), ``.../calibration_status``
and ``/diagnostics`` (DiagnosticArray), ``.../edges`` (Image, only when it was recorded);
``/ground_truth/...`` topics are not outputs.
"""
from __future__ import annotations

from pathlib import Path

from sportscal_ros.bag.store import BagReader

from .input_bag import cdr_stamp_ns
from .recording import PoseRecord, Recording, StatusRecord

OUTPUTS = {"camera_pose": "geometry_msgs/msg/PoseStamped",
           "camera_info": "sensor_msgs/msg/CameraInfo",
           "calibration_status": "diagnostic_msgs/msg/DiagnosticArray",
           "edges": "sensor_msgs/msg/Image"}


def output_topics(topic_types: dict[str, str]) -> dict[str, str]:
    """Output name (``camera_pose`` ...) -> the bag's topic; ValueError if one bag holds two."""
    found: dict[str, str] = {}
    for topic, kind in topic_types.items():
        if topic.startswith("/ground_truth/"):
            continue
        name = topic.rsplit("/", 1)[-1]
        if OUTPUTS.get(name) == kind:
            if name in found:
                raise ValueError(f"two {name} topics in the bag ({found[name]}, {topic})")
            found[name] = topic
    if "/diagnostics" in topic_types:
        found["diagnostics"] = "/diagnostics"
    return found


def recording_from_bag(bag: str | Path, image_topic: str) -> Recording:
    """The outputs recorded in ``bag``, with ``image_topic`` as the camera input; ValueError
    when the bag holds no ``calibration_status`` (nothing to review)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import CameraInfo

    from sportscal_ros.conversions import (camera_from_msgs, homography_from_pose, stamp_ns,
                                           status_values)
    rec = Recording(edges=None)
    pending_poses: dict[int, tuple[float, object]] = {}
    infos: dict[int, object] = {}
    with BagReader(bag) as reader:
        topics = output_topics({t: s.msgtype for t, s in reader.topics.items()})
        if "calibration_status" not in topics:
            raise ValueError(f"{bag} holds no calibration_status topic: not a recording of "
                             "the nodes (record one with `sportscal-bag record-match`)")
        if "edges" in topics:
            rec.edges = []
        by_topic = {v: k for k, v in topics.items()}
        for m in reader.messages([image_topic, *topics.values()]):
            arrival = m.timestamp_ns / 1e9
            what = by_topic.get(m.topic, "image")
            if what == "image":
                rec.images.append((arrival, cdr_stamp_ns(m.data)))
            elif what == "edges":
                rec.edges.append((arrival, cdr_stamp_ns(m.data)))
            elif what == "camera_pose":
                msg = deserialize_message(m.data, PoseStamped)
                pending_poses[stamp_ns(msg.header)] = (arrival, msg)
            elif what == "camera_info":
                msg = deserialize_message(m.data, CameraInfo)
                infos[stamp_ns(msg.header)] = msg
            else:
                msg = deserialize_message(m.data, DiagnosticArray)
                for s in msg.status:
                    values = status_values(s)
                    if what == "calibration_status":
                        rec.statuses.append(StatusRecord(arrival, stamp_ns(msg.header), values))
                    else:
                        rec.diagnostics[s.name] = {"message": s.message, **values}
        if reader.error:
            rec.errors.append(reader.error)
    for stamp, (arrival, pose) in sorted(pending_poses.items(), key=lambda kv: kv[1][0]):
        info = infos.get(stamp)
        if info is None:
            rec.errors.append(f"camera_pose at {stamp} ns has no camera_info")
            continue
        cam = camera_from_msgs(pose, info)
        rec.poses.append(PoseRecord(arrival, stamp, cam.pan, cam.tilt, cam.focal_length,
                                    tuple(homography_from_pose(pose, info).reshape(9).tolist())))
    return rec
