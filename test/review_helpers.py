"""A match-day output bag made in the test: the bundled bag's frames with the outputs the
nodes publish (here: the ground-truth poses), some frames refused, some never processed."""
from __future__ import annotations

from pathlib import Path

BUNDLED = Path(__file__).resolve().parents[1] / "bags" / "soccer_synthetic"
IMAGE = "/camera/image/compressed"


def frame_fate(i: int) -> str:
    """What the fake nodes did with frame ``i``: trusted, refused or dropped."""
    return "dropped" if i % 7 == 3 else "refused" if i % 5 == 4 else "trusted"


def write_output_bag(path: Path, frames: int, latency_s: float = 0.04,
                     ground_truth: bool = False, passes: int = 1) -> list[int]:
    """Write the bag; returns the frame stamps (ns). Frame ``i`` is handled as
    :func:`frame_fate` says, its outputs arriving ``latency_s`` after it. ``passes`` > 1
    repeats the frames that often, each pass later by its length (a long match)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import CameraInfo, CompressedImage

    from sportscal_ros.bag.store import BagReader, BagWriter
    from sportscal_ros.conversions import (camera_from_msgs, diagnostic_array, make_status,
                                           stamp_ns)
    images, poses, infos = [], {}, {}
    with BagReader(BUNDLED) as reader:
        topics = [IMAGE, "/ground_truth/camera_pose", "/ground_truth/camera_info"]
        for m in reader.messages(topics):
            if m.topic == IMAGE and len(images) < frames:
                images.append((m.timestamp_ns, deserialize_message(m.data, CompressedImage)))
            elif m.topic.endswith("camera_pose"):
                msg = deserialize_message(m.data, PoseStamped)
                poses[stamp_ns(msg.header)] = msg
            elif m.topic.endswith("camera_info"):
                msg = deserialize_message(m.data, CameraInfo)
                infos[stamp_ns(msg.header)] = msg
    stamps = []
    span = images[-1][0] - images[0][0] + (images[1][0] - images[0][0] if frames > 1 else 0)
    with BagWriter(path) as writer:
        for i, (t0, img0) in enumerate(images * passes):
            shift = (i // len(images)) * span
            t, orig = t0 + shift, stamp_ns(img0.header)
            stamp = orig + shift
            img, pose, info = (_restamp(m, stamp) for m in (img0, poses[orig], infos[orig]))
            stamps.append(stamp)
            writer.write_msg(IMAGE, t, img)
            if ground_truth:
                writer.write_msg("/ground_truth/camera_pose", t, pose)
                writer.write_msg("/ground_truth/camera_info", t, info)
            fate = frame_fate(i)
            if fate == "dropped":
                continue
            cam = camera_from_msgs(pose, info)
            ok = fate == "trusted"
            values = {"ok": ok, "reason": "" if ok else "low confidence",
                      "confidence": 0.8 if ok else 0.3, "state": "tracking",
                      "pan_rad": cam.pan, "tilt_rad": cam.tilt,
                      "focal_length_px": cam.focal_length, "width": 1280, "height": 720,
                      "timing_ms.total": 12.5}
            status = make_status("sportscal: /camera/calibrator/frame", "camera",
                                 DiagnosticStatus.OK if ok else DiagnosticStatus.WARN,
                                 "calibrated" if ok else "low confidence", values)
            t_out = t + int(latency_s * 1e9)
            writer.write_msg("/camera/calibration_status", t_out,
                             diagnostic_array([status], header=img.header))
            if ok:
                writer.write_msg("/camera/camera_pose", t_out + 1000, pose)
                writer.write_msg("/camera/camera_info", t_out + 2000, info)
        diag = make_status("sportscal: /camera/calibrator", "/camera/calibrator",
                           DiagnosticStatus.OK, "calibrated", {"sport": "soccer"})
        writer.write_msg("/diagnostics", t + 10**8,
                         DiagnosticArray(status=[diag]))
    return stamps



def _restamp(msg, stamp: int):
    """A copy of a message with a header, stamped ``stamp`` (ns)."""
    import copy

    from builtin_interfaces.msg import Time
    out = copy.deepcopy(msg)
    out.header.stamp = Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
    return out
