"""``sportscal-bag record-match -o DIR``: a match into one bag, camera input and node outputs.

Records, through :func:`.record.record`, the camera topic (``--image-topic``, default
``<ns>/image/compressed``) and everything the nodes in namespace ``--namespace`` (default
``/camera``) publish: ``camera_pose``, ``camera_info``, ``ptz``, ``homography``,
``calibration_status`` and ``/diagnostics``; ``--overlay`` adds ``overlay`` (which makes the
calibrator draw it: only when asked), ``--edges`` the detector's ``edges``. Stop with Ctrl-C
(or ``--duration``); ``sportscal-bag review DIR`` then draws and scores it without the nodes.
"""
from __future__ import annotations

import sys

from .record import parse_topic, record

OUTPUT_TYPES = {"camera_pose": "geometry_msgs/msg/PoseStamped",
                "camera_info": "sensor_msgs/msg/CameraInfo",
                "ptz": "sensor_msgs/msg/JointState",
                "homography": "std_msgs/msg/Float64MultiArray",
                "calibration_status": "diagnostic_msgs/msg/DiagnosticArray"}


def match_topics(namespace: str = "/camera", image_topic: str | None = None,
                 overlay: bool = False, edges: bool = False) -> list[str]:
    """``TOPIC:TYPE`` specs of a match recording."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    image = image_topic or f"{ns}/image/compressed:sensor_msgs/msg/CompressedImage"
    topic, kind = parse_topic(image)
    if kind is None:
        kind = "sensor_msgs/msg/CompressedImage" if topic.endswith("/compressed") \
            else "sensor_msgs/msg/Image"
    specs = [f"{topic}:{kind}"] + [f"{ns}/{name}:{t}" for name, t in OUTPUT_TYPES.items()]
    specs.append("/diagnostics:diagnostic_msgs/msg/DiagnosticArray")
    if overlay:
        specs.append(f"{ns}/overlay:sensor_msgs/msg/Image")
    if edges:
        specs.append(f"{ns}/edges:sensor_msgs/msg/Image")
    return specs


def main_args(args) -> int:
    return record(match_topics(args.namespace, args.image_topic, args.overlay, args.edges),
                  args.output, args.duration, compress=not args.no_compress,
                  log=lambda s: print(s, file=sys.stderr, flush=True))
