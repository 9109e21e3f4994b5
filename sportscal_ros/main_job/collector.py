"""The main job's receiver: an rclpy node recording the arrival of the camera frames, the
detector's edge images and the calibrator's outputs into a :class:`Recording`.

Images and edge images are taken raw (only their header stamp is read, from the CDR bytes),
best-effort like the nodes' own inputs; the outputs reliable. A callback that fails records
the error (it is reported and makes the job fail) instead of dropping it silently; so does
an executor that stops for any other reason than :meth:`Collector.close`.
"""
from __future__ import annotations

import threading
import time

from sportscal_ros.review.input_bag import ImageTopic, cdr_stamp_ns
from sportscal_ros.review.recording import PoseRecord, Recording, StatusRecord

MAX_ERRORS = 20
"""Distinct error messages kept (the count of all of them is kept too)."""


class Collector:
    """Subscribes the camera topic, ``<ns>/edges``, ``<ns>/camera_pose``, ``camera_info``,
    ``calibration_status`` and ``/diagnostics``; spins on its own thread until closed."""

    def __init__(self, topic: ImageTopic, namespace: str):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image

        from sportscal_ros.conversions import stamp_ns
        rclpy.init()
        self.node = Node("sportscal_main_job")
        reliable = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                              reliability=ReliabilityPolicy.RELIABLE)
        best_effort = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                                 reliability=ReliabilityPolicy.BEST_EFFORT)
        self.rec = Recording()
        self._poses: list = []           # (arrival, stamp, PoseStamped)
        self._infos: dict[int, object] = {}
        self._error_count = 0
        self._stamp = stamp_ns
        self.image_topic = topic.name
        self.edges_topic = f"{namespace}/edges"
        n = self.node
        sub = n.create_subscription
        sub(CompressedImage if topic.compressed else Image, topic.name,
            self._guard(topic.name, lambda raw: self.rec.images.append(
                (time.monotonic(), cdr_stamp_ns(raw)))), best_effort, raw=True)
        sub(Image, self.edges_topic, self._guard(self.edges_topic, lambda raw: self.rec.edges
                                                 .append((time.monotonic(), cdr_stamp_ns(raw)))),
            best_effort, raw=True)
        sub(PoseStamped, f"{namespace}/camera_pose", self._guard("camera_pose", lambda m: self
            ._poses.append((time.monotonic(), stamp_ns(m.header), m))), reliable)
        sub(CameraInfo, f"{namespace}/camera_info", self._guard("camera_info", lambda m: self
            ._infos.__setitem__(stamp_ns(m.header), m)), reliable)
        sub(DiagnosticArray, f"{namespace}/calibration_status",
            self._guard("calibration_status", self._on_status), reliable)
        sub(DiagnosticArray, "/diagnostics", self._guard("/diagnostics", self._on_diagnostics),
            reliable)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(n)
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _error(self, text: str) -> None:
        self._error_count += 1
        if len(self.rec.errors) < MAX_ERRORS and text not in self.rec.errors:
            self.rec.errors.append(text)

    def _guard(self, what: str, callback):
        def run(msg) -> None:
            try:
                callback(msg)
            except Exception as exc:  # noqa: BLE001 - recorded and reported, never dropped
                self._error(f"{what}: {exc!r}")
        return run

    def _spin(self) -> None:
        try:
            while not self._closing.is_set():
                self.executor.spin_once(timeout_sec=0.1)
        except Exception as exc:  # noqa: BLE001 - the collector stopped: report why
            self._error(f"collector stopped receiving: {exc!r}")

    def _on_status(self, msg) -> None:
        from sportscal_ros.conversions import status_values
        now = time.monotonic()
        for s in msg.status:
            self.rec.statuses.append(StatusRecord(now, self._stamp(msg.header),
                                                  status_values(s)))

    def _on_diagnostics(self, msg) -> None:
        from sportscal_ros.conversions import status_values
        for s in msg.status:
            self.rec.diagnostics[s.name] = {"message": s.message, **status_values(s)}

    @property
    def status_count(self) -> int:
        return len(self.rec.statuses)

    def subscribers(self, topic: str) -> int:
        return self.node.count_subscribers(topic)

    def close(self) -> Recording:
        """Stop receiving; the recording, poses paired with their camera_info."""
        import rclpy

        from sportscal_ros.conversions import camera_from_msgs, homography_from_pose
        self._closing.set()
        self._thread.join(5.0)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown()
        for arrival, stamp, pose in self._poses:
            info = self._infos.get(stamp)
            if info is None:
                self._error(f"camera_pose at {stamp} ns came without its camera_info")
                continue
            cam = camera_from_msgs(pose, info)
            self.rec.poses.append(PoseRecord(arrival, stamp, cam.pan, cam.tilt, cam.focal_length,
                                             tuple(homography_from_pose(pose, info)
                                                   .reshape(9).tolist())))
        if self._error_count > len(self.rec.errors):
            self.rec.errors.append(f"{self._error_count} errors in all")
        return self.rec
