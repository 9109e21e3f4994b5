"""The ``calibrator`` node: edge images in, the broadcast camera out.

Subscribes ``edges`` (sensor_msgs/Image mono8, keep-last ``input_queue_depth`` (4),
best-effort). Every frame is calibrated by ``sportscal_core.track.Tracker`` (refined from the
previous frame, relocalised by database retrieval when that fails; ``tracking: false``:
``Calibrator.calibrate`` every frame).
For every frame it processes it publishes, reliable depth 10, with the edge image's stamp:

* ``calibration_status`` (diagnostic_msgs/DiagnosticArray): one status per processed frame,
  trusted or not (ok, reason, confidence, state, pan/tilt/focal and their sigmas, timings);

and, only when the frame is trusted (``ok``):

* ``camera_pose`` (geometry_msgs/PoseStamped, frame ``field``), ``camera_pose_covariance``
  (geometry_msgs/PoseWithCovarianceStamped, the same pose with its covariance),
  ``camera_info`` (sensor_msgs/CameraInfo), ``ptz`` (sensor_msgs/JointState ``pan``,
  ``tilt``, rad) and ``homography`` (std_msgs/Float64MultiArray, H_field_to_image row-major
  3x3);

``overlay`` (sensor_msgs/Image bgr8, the template drawn on the frame) only while something
subscribes to it (the node then subscribes ``image`` or ``image/compressed`` to get the
frames), and ``/diagnostics`` every ``diagnostics_period_s``. The database and feature are
loaded once at start-up; a node that cannot load them exits with status 1. Conventions:
msg_docs/calibrator.md and msg_docs/frames.md.
"""
from __future__ import annotations

import time
import traceback
from collections import Counter, deque
from dataclasses import replace

import cv2
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, JointState
from std_msgs.msg import Float64MultiArray

from sportscal_core.calibrator_setup import CalibratorSetup
from sportscal_core.features import default_feature
from sportscal_core.mount import DEFAULT_TOLERANCE_M, Mount
from sportscal_core.pipeline import CalibratorConfig
from sportscal_core.track import Tracker
from sportscal_ros.conversions import (camera_info_msg, copy_header, diagnostic_array,
                                       homography_msg, joint_state_msg, make_status,
                                       pose_covariance_msg, pose_msg, stamp_ns)
from sportscal_ros.dds_profile import largest_message_bytes, user_profile
from sportscal_ros.image_conversion import (ImageConversionError, array_to_image,
                                            compressed_to_array, image_to_array)
from sportscal_ros.node_common import (OUTPUT_QOS, FrameStats, StartupError,
                                       classify_image_error, declare, diagnostics_timer,
                                       input_qos, process_age_s, publish_node_status,
                                       run_node)

LOG_THROTTLE_S = 5.0
INPUT_QUEUE_DEPTH = 4
"""Default ``input_queue_depth``: a full relocalisation after a lost camera takes 100-150 ms
(Japan qualifier dev clip, this 2-core machine) while the frames between (tracked, or the
main database only) take 5-15 ms, so four waiting frames (160 ms at 25 fps) let the node
catch up instead of dropping one to three frames at each such search."""
HURRY_WAIT_MS = 20.0
"""Default ``hurry_wait_ms``: half a frame period at 25 fps."""
OVERLAY_CACHE = 32
"""Frames kept to pair with edge images for the overlay (about 1 s at 30 fps)."""
OVERLAY_OUTCOMES = ("overlay_without_frame", "overlay_too_large")
"""Counts of overlays not published (not frames: left out of ``processed``)."""
SHM_SEGMENT_BYTES = 32 * 1024 * 1024
"""This process's Fast DDS shared-memory segment (the packaged profile's is 128 MiB): the
calibrator publishes poses and, while subscribed, the overlay (a 3840x2160 bgr8 frame is
24.9 MB); the edge images and frames it receives lie in their publishers' segments. Fast
DDS zero-fills a participant's whole segment at start, so this is ~98 MB less RSS."""


def mount_from_parameters(center: list[float], tolerance_m: float,
                          survey_file: str) -> Mount | None:
    """The mount of the node's parameters: ``mount_file``, else ``mount_center_m`` (3 numbers;
    [0.0]: none); ValueError for both or a bad one."""
    given = center != [0.0]
    if given and survey_file:
        raise ValueError("give mount_center_m or mount_file, not both")
    if survey_file:
        return Mount.from_file(survey_file)
    if not given:
        return None
    if len(center) != 3:
        raise ValueError(f"mount_center_m must be [x, y, z] (m), got {center}")
    return Mount(center, tolerance_m)


class CalibratorNode(Node):
    """Thin wrapper of ``sportscal_core.pipeline.Calibrator``."""

    def __init__(self, node_name: str = "calibrator", **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        t0, age0 = time.perf_counter(), process_age_s()
        self.sport = declare(self, "sport", "soccer",
                             "field template / sport (soccer, volleyball, basketball, "
                             "ice_hockey, tennis)", read_only=True)
        self.prior = declare(self, "prior", "",
                             "venue prior name or YAML path, used when the default database "
                             "is built (empty: the sport's bundled prior)", read_only=True)
        self.database = declare(self, "database", "",
                                "feature-pose database (.npz); empty: the sport's cached "
                                "default, built on first use (minutes)", read_only=True)
        self.feature = declare(self, "feature", "",
                               "edge feature of the default database (deep, hog, hog-pca or "
                               "a weights path; empty: the sport's, deep for soccer and "
                               "basketball, hog-pca for the others; a given "
                               "database records its own)", read_only=True)
        self.fallback = declare(self, "fallback_feature", "default",
                                "feature of a second database searched when a relocalised "
                                "answer is not trusted: default (the sport's: hog-pca for "
                                "soccer; with a given database only if fallback_database is "
                                "given), a feature name, or none", read_only=True)
        self.fallback_database = declare(self, "fallback_database", "",
                                         "database file of the fallback; empty: its cached "
                                         "default, built on first use (minutes)",
                                         read_only=True)
        threshold = declare(self, "confidence_threshold", 0.5,
                            "frames whose alignment confidence is below this are not "
                            "calibrated (no pose published)", low=0.0, high=1.0)
        top_k = declare(self, "top_k", 16, "database neighbours refined per frame",
                        low=1, high=256)
        self.tracking = declare(self, "tracking", True,
                                "refine each frame from the previous one (sportscal_core.track)"
                                " and retrieve only when that fails; false: every frame by "
                                "retrieval", read_only=True)
        self.center_file = declare(self, "center_file", "",
                                   "JSON file of this camera's fixed centre: written once "
                                   "estimated from the tracked frames, read at start-up so a "
                                   "restart starts from it ('' = not stored)", read_only=True)
        mount_center = declare(self, "mount_center_m", [0.0],
                               "surveyed camera position [x, y, z] (m, field frame) of a "
                               "robotic head: candidates are moved there and the centre is held "
                               "within mount_tolerance_m ([0.0]: unknown, every prior position "
                               "is searched)", read_only=True)
        mount_tolerance = declare(self, "mount_tolerance_m", DEFAULT_TOLERANCE_M,
                                  "how far (m) the true centre may be from mount_center_m",
                                  low=0.0, high=50.0, read_only=True)
        mount_file = declare(self, "mount_file", "",
                             "survey file (YAML: center_m, tolerance_m, name) instead of "
                             "mount_center_m", read_only=True)
        self.compressed = declare(self, "compressed", False,
                                  "for the overlay: subscribe image/compressed instead of image",
                                  read_only=True)
        depth = declare(self, "input_queue_depth", INPUT_QUEUE_DEPTH,
                        "edge images that wait while an earlier one is calibrated (keep-last, "
                        "best-effort; taken in order): 1 keeps only the newest and drops a "
                        "frame at every slow relocalisation; N adds at most N frame periods "
                        "of lag", low=1, high=50, read_only=True)
        self.input_qos = input_qos(depth)
        self.hurry_wait_ms = declare(self, "hurry_wait_ms", HURRY_WAIT_MS,
                                     "an edge image that waited longer than this (ms) in the "
                                     "input queue is calibrated in a hurry: in a lost stretch "
                                     "it searches the main database only, so the node catches "
                                     "up (0: never)", low=0.0, high=10000.0)
        self.timer = diagnostics_timer(self, self._publish_diagnostics)  # runs once spinning

        try:
            mount = mount_from_parameters(list(mount_center), mount_tolerance, mount_file)
        except ValueError as exc:
            raise StartupError(str(exc)) from exc
        setup = CalibratorSetup(sport=self.sport, prior=self.prior or None,
                                database=self.database or None, feature=self.feature or None,
                                detector=None,
                                config=CalibratorConfig(top_k=top_k,
                                                        confidence_threshold=threshold),
                                fallback=self.fallback or "none",
                                fallback_database=self.fallback_database or None,
                                mount=mount)
        what = self.database or (f"the default {self.sport} database "
                                 f"({self.feature or default_feature(self.sport)})")
        self.get_logger().info(f"loading {what} ...")
        timings: dict[str, float] = {}
        try:
            setup.check()
            self.calibrator = setup.loaded(timings)
        except (OSError, ValueError, KeyError, RuntimeError) as exc:
            raise StartupError(f"cannot load {what}: {exc}") from exc
        self.template = self.calibrator.template
        try:
            self.tracker = Tracker(self.calibrator, center_file=self.center_file or None) \
                if self.tracking else None
        except ValueError as exc:
            raise StartupError(str(exc)) from exc
        self._last_stamp = None
        db = self.calibrator.database

        self.stats = FrameStats()
        self.outcomes: Counter = Counter()
        self.hurried = 0  # frames calibrated in a hurry (``hurry_wait_ms``)
        self._confidences: deque = deque(maxlen=100)
        self._last = None  # last CameraEstimate
        self._frames: deque = deque(maxlen=OVERLAY_CACHE)
        self._largest_message = largest_message_bytes(user_profile())

        self.pose_pub = self.create_publisher(PoseStamped, "camera_pose", OUTPUT_QOS)
        self.pose_cov_pub = self.create_publisher(PoseWithCovarianceStamped,
                                                  "camera_pose_covariance", OUTPUT_QOS)
        self.info_pub = self.create_publisher(CameraInfo, "camera_info", OUTPUT_QOS)
        self.ptz_pub = self.create_publisher(JointState, "ptz", OUTPUT_QOS)
        self.h_pub = self.create_publisher(Float64MultiArray, "homography", OUTPUT_QOS)
        self.overlay_pub = self.create_publisher(Image, "overlay", OUTPUT_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, "calibration_status",
                                                OUTPUT_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", OUTPUT_QOS)
        self.image_sub = None
        self.sub = self.create_subscription(Image, "edges", self._on_edges, self.input_qos)
        self.overlay_timer = self.create_timer(0.5, self._update_image_subscription)
        self.add_post_set_parameters_callback(self._apply_parameters)
        fb = self.calibrator.fallback
        self.db_info = (f"{self.database or 'default'} ({len(db)} poses, feature "
                        f"{db.feature_info.get('name', db.feature_info.get('kind', '?'))})"
                        + ("" if fb is None else f", fallback {len(fb.database)} poses "
                                                 f"({fb.feature.name})"))
        self.get_logger().info(
            f"calibrator ready in {time.perf_counter() - t0:.2f} s ({_startup_times(age0, timings)})"
            f": sport {self.sport}, "
            f"database {self.db_info}, top_k {top_k}, confidence_threshold {threshold}, "
            f"tracking {'on' if self.tracking else 'off'}; "
            f"input {self.sub.topic_name}")

    # ------------------------------------------------------------------ parameters
    def _apply_parameters(self, params) -> None:
        """Accepted run-time values of ``confidence_threshold``, ``top_k`` and
        ``hurry_wait_ms`` (ranges and read-only parameters are checked by rclpy before)."""
        config = self.calibrator.config
        for p in params:
            if p.name == "hurry_wait_ms":
                self.hurry_wait_ms = float(p.value)
            elif p.name == "confidence_threshold":
                config = replace(config, confidence_threshold=float(p.value))
            elif p.name == "top_k":
                config = replace(config, top_k=int(p.value))
        self.calibrator.config = config
        if self.calibrator.fallback is not None:
            self.calibrator.fallback.config = config

    # ------------------------------------------------------------------ overlay input
    def _update_image_subscription(self) -> None:
        wanted = self.overlay_pub.get_subscription_count() > 0
        if wanted and self.image_sub is None:
            if self.compressed:
                self.image_sub = self.create_subscription(
                    CompressedImage, "image/compressed", self._on_frame, self.input_qos)
            else:
                self.image_sub = self.create_subscription(Image, "image", self._on_frame,
                                                          self.input_qos)
            self.get_logger().info(f"overlay subscribed: reading {self.image_sub.topic_name}")
        elif not wanted and self.image_sub is not None:
            self.destroy_subscription(self.image_sub)
            self.image_sub = None
            self._frames.clear()

    def _on_frame(self, msg) -> None:
        self._frames.append((stamp_ns(msg.header), msg))

    def _frame_for(self, stamp: int):
        for s, msg in reversed(self._frames):
            if s == stamp:
                return msg
        return None

    def _publish_overlay(self, header, estimate) -> None:
        msg = self._frame_for(stamp_ns(header))
        if msg is None:
            self.outcomes["overlay_without_frame"] += 1
            return
        try:
            frame = compressed_to_array(msg) if isinstance(msg, CompressedImage) \
                else image_to_array(msg)
        except ImageConversionError:
            return
        h, w = frame.shape[:2]
        if self._largest_message is not None and 3 * h * w > self._largest_message:
            self.outcomes["overlay_too_large"] += 1
            self.get_logger().warning(
                f"overlay not published: {w}x{h} bgr8 is {3 * h * w} bytes, over the "
                f"{self._largest_message} this process's shared-memory transport carries",
                throttle_duration_sec=LOG_THROTTLE_S)
            return
        if frame.ndim == 2:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        from sportscal_core.overlay import draw_overlay
        if estimate is not None and estimate.ok:
            out = draw_overlay(frame, estimate.homography, self.template)
        else:
            out = frame.copy()
            reason = estimate.reason if estimate is not None else "not calibrated"
            cv2.putText(out, f"not calibrated: {reason}", (20, 40), cv2.FONT_HERSHEY_SIMPLEX,
                        1.0, (0, 0, 255), 2, cv2.LINE_AA)
        self.overlay_pub.publish(array_to_image(out, "bgr8", header=copy_header(header)))

    # ------------------------------------------------------------------ frames
    def _skip(self, reason: str, text: str) -> None:
        self.stats.skipped(reason)
        self.get_logger().warning(f"skipping edge image ({reason}): {text}",
                                  throttle_duration_sec=LOG_THROTTLE_S)

    def _on_edges(self, msg: Image, info: dict) -> None:
        t = self.stats.arrived()
        waited_ms = queue_wait_ms(info)
        if msg.encoding != "mono8":
            self._skip("edges_not_mono8", f"edge images must be mono8, got '{msg.encoding}'")
            return
        try:
            edges = image_to_array(msg)
        except ImageConversionError as exc:
            self._skip(classify_image_error(str(exc)), str(exc))
            return
        stamp = stamp_ns(msg.header)
        if self.tracker is not None and self._last_stamp is not None \
                and stamp < self._last_stamp:
            self.tracker.reset()  # time went backwards (a replayed bag): a new sequence
        self._last_stamp = stamp
        try:
            if self.tracker is not None:
                hurry = 0 < self.hurry_wait_ms < waited_ms
                self.hurried += hurry
                est = self.tracker.update(edges, hurry=hurry)
            else:
                est = self.calibrator.calibrate(edges)
        except ValueError as exc:  # e.g. another aspect ratio than the database
            self._skip("bad_edges", str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - one bad frame must not stop the node
            self._skip("internal_error", f"{exc!r}\n{traceback.format_exc(limit=3)}")
            return
        header = msg.header
        self._last = est
        self._confidences.append(est.confidence)
        h, w = edges.shape
        trusted = bool(est.ok and est.camera is not None and est.homography is not None)
        if trusted:
            camera = est.camera if tuple(est.camera.image_size) == (w, h) \
                else est.camera.scaled((w, h))
            try:
                outputs = (pose_msg(camera, header),
                           camera_info_msg(camera.focal_length, w, h, header),
                           joint_state_msg(camera.pan, camera.tilt, header),
                           homography_msg(est.homography),
                           pose_covariance_msg(camera, est.covariance, header))
            except ValueError as exc:
                trusted, est = False, replace(est, ok=False, reason=f"invalid result ({exc})")
        self.outcomes["calibrated" if trusted else est.reason or "not calibrated"] += 1
        self.status_pub.publish(self._frame_status(header, est, trusted, w, h, waited_ms))
        if trusted:
            for pub, out in zip((self.pose_pub, self.info_pub, self.ptz_pub, self.h_pub,
                                 self.pose_cov_pub), outputs):
                pub.publish(out)
            self.stats.output(t)
        else:
            self.stats.processed(t)
        if self.image_sub is not None and self.overlay_pub.get_subscription_count() > 0:
            self._publish_overlay(header, est)

    def _frame_status(self, header, est, trusted: bool, w: int, h: int,
                      waited_ms: float) -> DiagnosticArray:
        values = {"ok": trusted, "reason": est.reason, "confidence": est.confidence,
                  "state": est.state, "position": est.position,
                  "precision": est.precision, "recall": est.recall,
                  "width": w, "height": h, "queue_wait_ms": waited_ms}
        if est.camera is not None:
            cam = est.camera if tuple(est.camera.image_size) == (w, h) \
                else est.camera.scaled((w, h))
            values.update({"pan_rad": cam.pan, "tilt_rad": cam.tilt,
                           "focal_length_px": cam.focal_length})
            if est.covariance is not None:
                pan, tilt, focal = est.ptz_sigma
                values.update({"pan_sigma_rad": pan, "tilt_sigma_rad": tilt,
                               "focal_length_sigma_rel": focal,
                               "focal_length_sigma_px": focal * cam.focal_length})
        values.update({f"timing_ms.{k}": v for k, v in est.timing_ms.items()})
        level = DiagnosticStatus.OK if trusted else DiagnosticStatus.WARN
        status = make_status(f"sportscal: {self.get_fully_qualified_name()}/frame",
                             header.frame_id, level, "calibrated" if trusted else est.reason,
                             values)
        return diagnostic_array([status], header=header)

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        values = self.stats.values()
        processed = sum(self.outcomes[k] for k in self.outcomes if k not in OVERLAY_OUTCOMES)
        calibrated = self.outcomes["calibrated"]
        values["processed"] = processed
        values["calibrated"] = calibrated
        values["calibrated_share"] = calibrated / processed if processed else 0.0
        for reason, n in sorted(self.outcomes.items()):
            if reason != "calibrated" and reason not in OVERLAY_OUTCOMES:
                values[f"not_calibrated.{reason}"] = n
        values.update({k: self.outcomes[k] for k in OVERLAY_OUTCOMES})
        values["hurried"] = self.hurried
        values["pose_rate_hz"] = values.pop("output_rate_hz")
        last = self._last
        values["confidence_last"] = last.confidence if last is not None else 0.0
        values["confidence_mean"] = float(np.mean(self._confidences)) if self._confidences \
            else 0.0
        values["state"] = last.state if last is not None else "waiting"
        values["last_reason"] = last.reason if last is not None else ""
        values["database"] = self.db_info
        values["sport"] = self.sport
        values["overlay_active"] = self.image_sub is not None
        idle = self.stats.last_input is None or time.monotonic() - self.stats.last_input > 5.0
        if idle:
            level, text = DiagnosticStatus.OK, "waiting for edge images"
        elif last is not None and last.ok:
            level, text = DiagnosticStatus.OK, "calibrated"
        else:
            level = DiagnosticStatus.WARN
            text = f"not calibrated: {last.reason}" if last is not None \
                else f"skipping frames ({self.stats.last_skip})"
        publish_node_status(self, self.diag_pub, level, text, values)

    def close(self) -> str:
        """One-line summary for the shutdown log."""
        return (f"received {self.stats.counts['received']}, calibrated "
                f"{self.outcomes['calibrated']}, skipped {sum(self.stats.skips.values())}")


def queue_wait_ms(info: dict) -> float:
    """How long (ms) a message waited after the middleware received it (its MessageInfo's
    ``received_timestamp``, ns of the system clock); 0 where the middleware gives none."""
    received = int(info.get("received_timestamp", 0) or 0)
    return max(0.0, (time.time_ns() - received) / 1e6) if received > 0 else 0.0


def _startup_times(age0: float | None, timings: dict[str, float]) -> str:
    """Where start-up time went: the process's imports before the node, then each loading
    step of :meth:`CalibratorSetup.loaded`."""
    parts = [] if age0 is None else [f"{age0:.2f} s of imports before it"]
    parts += [f"{k.replace('_', '-')} {v:.2f} s" for k, v in timings.items()]
    return ", ".join(parts)


def main(args=None) -> int:
    """Console script ``calibrator`` (``ros2 run sportscal_ros calibrator``)."""
    return run_node(CalibratorNode, args, SHM_SEGMENT_BYTES)


if __name__ == "__main__":
    raise SystemExit(main())
