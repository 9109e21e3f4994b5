"""The camera frames of a bag (any Image or CompressedImage topic) and its ground truth.

The camera topic is found in the bag itself: the one ``sensor_msgs/msg/CompressedImage`` or
``sensor_msgs/msg/Image`` topic that is not a node output (``edges``, ``overlay``), or the one
asked for. Ground truth is ``/ground_truth/camera_pose`` + ``/ground_truth/camera_info``
(the bundled bags); a bag without it is scored without it.
"""
from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sportscal_ros.bag.store import BagReader

COMPRESSED, RAW = "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/Image"
NODE_IMAGE_OUTPUTS = ("edges", "overlay")
GT_POSE, GT_INFO = "/ground_truth/camera_pose", "/ground_truth/camera_info"


@dataclass(frozen=True)
class ImageTopic:
    """A bag's camera topic."""

    name: str
    compressed: bool

    @property
    def msgtype(self) -> str:
        return COMPRESSED if self.compressed else RAW


@dataclass(frozen=True)
class Truth:
    """Ground truth of one frame: H_field_to_image, pan/tilt (rad), focal (px), (w, h),
    camera centre (m, field frame)."""

    homography: np.ndarray
    pan_rad: float
    tilt_rad: float
    focal_px: float
    image_size: tuple[int, int]
    center_m: np.ndarray


def find_image_topic(topic_types: dict[str, str], wanted: str | None = None) -> ImageTopic:
    """The camera topic among ``topic -> pkg/msg/Type``; ValueError naming the choices."""
    images = {t: k for t, k in topic_types.items() if k in (COMPRESSED, RAW)}
    if wanted is not None:
        if wanted not in images:
            raise ValueError(f"{wanted} is not an Image or CompressedImage topic of the bag "
                             f"(image topics: {', '.join(images) or 'none'})")
        return ImageTopic(wanted, images[wanted] == COMPRESSED)
    camera = {t: k for t, k in images.items()
              if t.rstrip("/").rsplit("/", 1)[-1] not in NODE_IMAGE_OUTPUTS
              and not t.endswith("/edges/compressed")}
    if len(camera) != 1:
        raise ValueError("no camera image topic (sensor_msgs Image or CompressedImage) in the "
                         "bag" if not camera else
                         f"several camera image topics ({', '.join(sorted(camera))}): choose "
                         "one with --image-topic")
    name, kind = next(iter(camera.items()))
    return ImageTopic(name, kind == COMPRESSED)


def cdr_stamp_ns(raw: bytes) -> int:
    """Header stamp (ns) of a serialized message that starts with a std_msgs/Header."""
    little = raw[1] == 1  # CDR encapsulation: 0x0001 little-, 0x0000 big-endian
    sec, nsec = struct.unpack_from("<iI" if little else ">iI", raw, 4)
    return sec * 1_000_000_000 + nsec


def bag_image_topic(bag: str | Path, wanted: str | None = None) -> ImageTopic:
    """The camera topic of a bag (see :func:`find_image_topic`)."""
    with BagReader(bag) as reader:
        return find_image_topic({t: s.msgtype for t, s in reader.topics.items()}, wanted)


def frame_stamps(bag: str | Path, topic: ImageTopic) -> list[int]:
    """Header stamps of the bag's camera frames, in bag order; BagError-like ValueError when
    the bag is damaged."""
    with BagReader(bag) as reader:
        stamps = [cdr_stamp_ns(m.data) for m in reader.messages([topic.name])]
        if reader.error:
            raise ValueError(reader.error)
    return stamps


def ground_truth(bag: str | Path) -> dict[int, Truth]:
    """Ground truth by frame stamp; empty when the bag has none."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import CameraInfo

    from sportscal_ros.conversions import camera_from_msgs, homography_from_pose, stamp_ns
    poses, infos = {}, {}
    with BagReader(bag) as reader:
        if not (GT_POSE in reader.topics and GT_INFO in reader.topics):
            return {}
        for m in reader.messages([GT_POSE, GT_INFO]):
            if m.topic == GT_POSE:
                msg = deserialize_message(m.data, PoseStamped)
                poses[stamp_ns(msg.header)] = msg
            else:
                msg = deserialize_message(m.data, CameraInfo)
                infos[stamp_ns(msg.header)] = msg
        if reader.error:
            raise ValueError(reader.error)
    out = {}
    for stamp in poses.keys() & infos.keys():
        cam = camera_from_msgs(poses[stamp], infos[stamp])
        out[stamp] = Truth(homography_from_pose(poses[stamp], infos[stamp]), cam.pan, cam.tilt,
                           cam.focal_length, (int(infos[stamp].width),
                                              int(infos[stamp].height)), cam.center)
    return out


def frame_messages(bag: str | Path, topic: ImageTopic) -> Iterator[tuple[int, bytes]]:
    """(stamp ns, serialized message) of each camera frame, in bag order."""
    with BagReader(bag) as reader:
        for m in reader.messages([topic.name]):
            yield cdr_stamp_ns(m.data), m.data


def decode_frame(raw: bytes, topic: ImageTopic, half: bool = False) -> np.ndarray | None:
    """BGR frame of a serialized camera message (None when it cannot be decoded); ``half``:
    at half width and height (a JPEG is then decoded at that size, several times faster)."""
    import cv2
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import CompressedImage, Image

    from sportscal_ros.image_conversion import ImageConversionError, image_to_array
    if topic.compressed:
        msg = deserialize_message(raw, CompressedImage)
        if not len(msg.data):
            return None
        return cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8),
                            cv2.IMREAD_REDUCED_COLOR_2 if half else cv2.IMREAD_COLOR)
    try:
        frame = image_to_array(deserialize_message(raw, Image))
    except ImageConversionError:
        return None
    if frame.ndim == 2:
        frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    if half:
        frame = cv2.resize(frame, (frame.shape[1] // 2, frame.shape[0] // 2),
                           interpolation=cv2.INTER_AREA)
    return frame
