"""``sportscal-bag from-video MATCH.mp4 -o DIR``: a video file -> a bag of camera frames.

Frames are read with ``cv2.VideoCapture`` and written as ``sensor_msgs/CompressedImage``
(JPEG, ``--quality``) on ``/camera/image/compressed`` (default, ``--compressed``) or as raw
``sensor_msgs/Image`` bgr8 on ``/camera/image`` (``--raw``), header frame_id ``--frame-id``.
The video's own frame rate and size are kept unless told otherwise: ``--fps F`` resamples to F
frames per second (frames are dropped for a lower rate and repeated for a higher one, so the
clip keeps its duration), ``--width W`` scales to W px wide (aspect kept). Stamps (header and
bag time) are ``--start`` (seconds since the epoch; default: now) plus ``k / F``. A video
whose rate OpenCV cannot read is taken as 25 fps (said in the log).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2

from .store import BagError, BagWriter


def from_video(video: str | Path, output: str | Path, fps: float | None = None,
               compressed: bool = True, frame_id: str = "camera", topic: str | None = None,
               quality: int = 80, start_s: float | None = None, max_frames: int | None = None,
               width: int | None = None, log=print) -> int:
    """Convert; returns the exit status (0; 1 when the video stops early with an error)."""
    from builtin_interfaces.msg import Time
    from std_msgs.msg import Header

    from sportscal_ros.image_conversion import array_to_compressed, array_to_image

    video = Path(video)
    if not video.is_file():
        raise BagError(f"no such video: {video}")
    cap = cv2.VideoCapture(str(video))
    if not cap.isOpened():
        raise BagError(f"cannot open video {video} (not a video OpenCV can read)")
    src_fps = cap.get(cv2.CAP_PROP_FPS)
    src_fps = src_fps if src_fps and src_fps > 0 and src_fps < 1000 else None
    if src_fps is None and not fps:
        log(f"from-video: warning: {video} does not say its frame rate; taking 25 fps")
    out_fps = float(fps or src_fps or 25.0)
    if not out_fps > 0:
        raise ValueError(f"--fps must be positive, got {fps}")
    step_src = 1.0 / (src_fps or out_fps)
    topic = topic or ("/camera/image/compressed" if compressed else "/camera/image")
    start_ns = int(round((time.time() if start_s is None else float(start_s)) * 1e9))
    n_in = n_out = 0
    next_t = 0.0
    frame_size = None
    try:
        with BagWriter(output, custom_data={"source": video.name}) as writer:
            writer.add_topic(topic, "sensor_msgs/msg/CompressedImage" if compressed
                             else "sensor_msgs/msg/Image")
            while max_frames is None or n_out < max_frames:
                ok, frame = cap.read()
                if not ok or frame is None:
                    break
                t_src = n_in * step_src
                n_in += 1
                # this source frame is shown from t_src to t_src + step_src: it becomes every
                # output frame whose time falls in there (none, one, or several at a higher rate)
                repeats = 0
                while next_t < t_src + step_src - 1e-9:
                    repeats += 1
                    next_t = (n_out + repeats) / out_fps
                if not repeats:
                    continue
                if width and frame.shape[1] != width:
                    h = max(1, round(frame.shape[0] * width / frame.shape[1]))
                    frame = cv2.resize(frame, (int(width), h), interpolation=cv2.INTER_AREA)
                frame_size = (frame.shape[1], frame.shape[0])
                for _ in range(repeats):
                    if max_frames is not None and n_out >= max_frames:
                        break
                    stamp = start_ns + round(n_out * 1e9 / out_fps)
                    header = Header(stamp=Time(sec=stamp // 1_000_000_000,
                                               nanosec=stamp % 1_000_000_000),
                                    frame_id=frame_id)
                    msg = array_to_compressed(frame, quality, header) if compressed \
                        else array_to_image(frame, "bgr8", header)
                    writer.write_msg(topic, stamp, msg)
                    n_out += 1
    finally:
        cap.release()
    if n_out == 0:
        log(f"from-video: error: no frame could be read from {video}")
        return 1
    size = f"{frame_size[0]}x{frame_size[1]}" if frame_size else "?"
    kept = "" if fps or width else ", as the video"
    log(f"from-video: wrote {n_out} frames ({n_in} read; {out_fps:g} fps, {size}{kept}) of "
        f"{video} to {output} on {topic}")
    return 0


def main_args(args) -> int:
    return from_video(args.video, args.output, args.fps, not args.raw, args.frame_id,
                      args.topic, args.quality, args.start, args.max_frames, args.width,
                      log=lambda s: print(s, file=sys.stderr, flush=True))
