"""``sportscal-live-source SOURCE``: publish a live camera or stream as the detector's input.

SOURCE is what OpenCV opens: a V4L2 device (``/dev/video0`` or its number ``0``), an
RTSP/HTTP URL (``rtsp://...``, ``http://.../stream.mjpg``) or a video file (played at its own
rate, once). Each frame is published as it is read, stamped with the time it was read, on
``--topic`` (default ``/camera/image/compressed``, JPEG ``sensor_msgs/CompressedImage``;
``--raw``: ``/camera/image``, bgr8 ``sensor_msgs/Image``), best-effort keep-last 5, header
frame_id ``--frame-id``. ``--fps F`` publishes at most F frames a second (the newest frame
wins), ``--width W`` scales to W px wide. A stream that stops is reopened (``--reconnect``
tries, 1 s apart, logged) before the command gives up with exit status 1; a file that ends
exits 0. Ctrl-C stops it cleanly.

With the nodes: ``sportscal-bringup -p detector:=network`` (namespace /camera) in one
terminal, ``sportscal-live-source /dev/video0`` in another (msg_docs/match_day.md).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2

RECONNECT_WAIT_S = 1.0


def open_source(source: str) -> cv2.VideoCapture:
    """A VideoCapture of a device number or path, URL or file; OSError when it does not open."""
    if source.isdigit():
        cap = cv2.VideoCapture(int(source), cv2.CAP_V4L2)
    elif source.startswith("/dev/video"):
        cap = cv2.VideoCapture(source, cv2.CAP_V4L2)
    else:
        cap = cv2.VideoCapture(source)
    if not cap.isOpened():
        raise OSError(f"OpenCV cannot open {source!r} (a V4L2 device, RTSP/HTTP URL or video "
                      "file)")
    return cap


def is_file(source: str) -> bool:
    return "://" not in source and not source.isdigit() and not source.startswith("/dev/") \
        and Path(source).is_file()


def publish(source: str, topic: str, compressed: bool = True, fps: float | None = None,
            width: int | None = None, quality: int = 85, frame_id: str = "camera",
            max_frames: int | None = None, reconnect: int = 5, log=print) -> int:
    """Publish until the source ends, Ctrl-C or ``max_frames``; returns the exit status."""
    if fps is not None and not fps > 0:
        raise ValueError(f"--fps must be positive, got {fps}")
    cap = open_source(source)
    from sportscal_ros.dds_profile import ensure_fastdds_profile
    ensure_fastdds_profile()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CompressedImage, Image
    from std_msgs.msg import Header

    from sportscal_ros.image_conversion import array_to_compressed, array_to_image
    file_rate = cap.get(cv2.CAP_PROP_FPS) if is_file(source) else 0.0
    file_period = 1.0 / file_rate if file_rate and 0 < file_rate < 1000 else None
    min_gap = 1.0 / fps if fps else 0.0
    rclpy.init()
    node = rclpy.create_node("sportscal_live_source")
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                     reliability=ReliabilityPolicy.BEST_EFFORT)
    pub = node.create_publisher(CompressedImage if compressed else Image, topic, qos)
    log(f"live-source: {source} -> {pub.topic_name} "
        f"({'CompressedImage JPEG' if compressed else 'Image bgr8'}); Ctrl-C to stop")
    sent, failures, status = 0, 0, 0
    last_sent, t_next = 0.0, time.monotonic()
    try:
        while rclpy.ok() and (max_frames is None or sent < max_frames):
            ok, frame = cap.read()
            if not ok or frame is None:
                if file_period is not None:
                    break  # a file that ended
                failures += 1
                if failures > reconnect:
                    log(f"live-source: error: {source} stopped delivering frames; gave up "
                        f"after {reconnect} reconnects")
                    status = 1
                    break
                log(f"live-source: {source} delivered no frame; reopening ({failures} of "
                    f"{reconnect})")
                cap.release()
                time.sleep(RECONNECT_WAIT_S)
                try:
                    cap = open_source(source)
                except OSError as exc:
                    log(f"live-source: {exc}")
                continue
            failures = 0
            now = time.monotonic()
            if file_period is not None:  # a file: at its own rate
                t_next += file_period
                time.sleep(max(0.0, t_next - now))
                now = time.monotonic()
            if now - last_sent < min_gap:
                continue
            if width and frame.shape[1] != width:
                h = max(1, round(frame.shape[0] * width / frame.shape[1]))
                frame = cv2.resize(frame, (int(width), h), interpolation=cv2.INTER_AREA)
            header = Header(stamp=node.get_clock().now().to_msg(), frame_id=frame_id)
            pub.publish(array_to_compressed(frame, quality, header) if compressed
                        else array_to_image(frame, "bgr8", header))
            sent += 1
            last_sent = now
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        cap.release()
        log(f"live-source: published {sent} frames from {source}")
        node.destroy_node()
        rclpy.try_shutdown()
    return status


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="sportscal-live-source",
                                description="Publish a V4L2 camera, RTSP/HTTP stream or video "
                                            "file as the detector's image input.")
    p.add_argument("source", help="/dev/videoN or N, rtsp://... or http://... URL, or a file")
    p.add_argument("--topic", default=None,
                   help="topic (default /camera/image/compressed, with --raw /camera/image)")
    p.add_argument("--raw", action="store_true", help="sensor_msgs/Image bgr8, not JPEG")
    p.add_argument("--fps", type=float, default=None, help="publish at most F frames/s")
    p.add_argument("--width", type=int, default=None, help="scale frames to this width (px)")
    p.add_argument("--quality", type=int, default=85, help="JPEG quality (default 85)")
    p.add_argument("--frame-id", default="camera", help="header frame_id (default camera)")
    p.add_argument("--max-frames", type=int, default=None, help="stop after N frames")
    p.add_argument("--reconnect", type=int, default=5,
                   help="reopen a stream that stops this many times (default 5)")
    args = p.parse_args(argv)
    topic = args.topic or ("/camera/image" if args.raw else "/camera/image/compressed")
    try:
        return publish(args.source, topic, not args.raw, args.fps, args.width, args.quality,
                       args.frame_id, args.max_frames, args.reconnect,
                       log=lambda s: print(s, file=sys.stderr, flush=True))
    except (OSError, ValueError) as exc:
        print(f"sportscal-live-source: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
