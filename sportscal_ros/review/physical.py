"""``sportscal-bag physical BAG``: the physical accuracy of the tracked camera on a bag with
ground truth, without the nodes.

Every camera frame of the bag goes, in order, through the sport's default marking detector
and one :class:`~sportscal_core.track.Tracker`, the calibrator node's own path, and each
trusted pose is compared with the bag's ground truth
(:class:`~sportscal_core.bench.physical.PhysicalErrors`): position, pan, tilt and focal
length error after the camera's first 25 trusted frames, median and p95, beside the poses'
own standard deviations.
"""
from __future__ import annotations

import time
from pathlib import Path

from .input_bag import bag_image_topic, decode_frame, frame_messages, ground_truth


def physical(bag: str | Path, sport: str = "soccer", detector: str | None = None,
             frames: int | None = None, image_topic: str | None = None,
             log=print) -> int:
    """Print the physical errors of the first ``frames`` frames of ``bag`` (all: None);
    exit status 1 when the bag has no ground truth."""
    from sportscal_core.bench.physical import PhysicalErrors
    from sportscal_core.calibrator_setup import CalibratorSetup
    from sportscal_core.camera import PTZCamera
    from sportscal_core.detect import default_detector
    from sportscal_core.track import Tracker
    truth = ground_truth(bag)
    if not truth:
        log(f"physical: {bag} has no ground truth (/ground_truth/camera_pose)")
        return 1
    detector = detector or default_detector(sport)
    cal = CalibratorSetup(sport, detector=detector).loaded()
    tracker, errors = Tracker(cal), PhysicalErrors()
    topic = bag_image_topic(bag, image_topic)
    t0, n = time.perf_counter(), 0
    for stamp, raw in frame_messages(bag, topic):
        if frames is not None and n >= frames:
            break
        frame, gt = decode_frame(raw, topic), truth.get(stamp)
        n += 1
        if frame is None or gt is None:
            continue
        est = tracker.update(cal.detector.detect(frame).edges, frame)
        errors.add("camera", est, PTZCamera(gt.focal_px, gt.pan_rad, gt.tilt_rad,
                                            gt.center_m, gt.image_size))
    log(f"physical: {n} frames of {bag} ({topic.name}), detector {detector}, "
        f"{time.perf_counter() - t0:.1f} s; fixed centres: "
        f"{', '.join(str(c.round(2).tolist()) for c in tracker.centers) or 'none'}")
    for line in errors.lines():
        log(f"physical: {line}")
    return 0


def main_args(args) -> int:
    return physical(args.bag, args.sport, args.detector, args.frames, args.image_topic)
