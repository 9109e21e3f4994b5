"""The ``detector`` node: broadcast frames in, field-marking edge images out.

Subscribes ``image`` (sensor_msgs/Image: rgb8, bgr8, mono8, rgba8, bgra8) or, with
``compressed: true``, ``image/compressed`` (sensor_msgs/CompressedImage, JPEG/PNG); inputs are
keep-last 1, best-effort. Publishes ``edges`` (sensor_msgs/Image mono8, white markings on
black, the input's header) reliable depth 10, and ``/diagnostics`` every
``diagnostics_period_s``. A frame that cannot be read (wrong encoding, zero size, a ``step``
that does not fit, data that does not decode ...) is logged (throttled), counted by reason in
the diagnostics and dropped; nothing is published for it. All the work is
``sportscal_core.detect``; see msg_docs/detector.md.
"""
from __future__ import annotations

import time
import traceback

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import CompressedImage, Image

from sportscal_core.detect import available_detectors, load_detector
from sportscal_ros.conversions import copy_header
from sportscal_ros.dds_profile import transport_loss_callbacks
from sportscal_ros.image_conversion import (ImageConversionError, array_to_image,
                                            compressed_to_array, image_to_array)
from sportscal_ros.node_common import (INPUT_QOS, OUTPUT_QOS, FrameStats, StartupError,
                                       classify_image_error, declare, diagnostics_timer,
                                       publish_node_status, run_node)

LOG_THROTTLE_S = 5.0


class DetectorNode(Node):
    """Thin wrapper of a ``sportscal_core`` marking detector."""

    def __init__(self, node_name: str = "detector", **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        t0 = time.perf_counter()
        self.detector_name = declare(
            self, "detector", "classical",
            f"marking detector (registry name; available: {', '.join(available_detectors())})",
            read_only=True)
        self.compressed = declare(
            self, "compressed", False,
            "subscribe image/compressed (sensor_msgs/CompressedImage) instead of image",
            read_only=True)
        self.timer = diagnostics_timer(self, self._publish_diagnostics)  # runs once spinning
        try:
            self.detector = load_detector(self.detector_name)
        except (ValueError, TypeError, OSError, RuntimeError) as exc:
            raise StartupError(f"detector {self.detector_name!r}: {exc}") from exc
        self.stats = FrameStats()
        self.edges_pub = self.create_publisher(Image, "edges", OUTPUT_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", OUTPUT_QOS)
        lost = transport_loss_callbacks(self._on_lost)
        if self.compressed:
            self.sub = self.create_subscription(CompressedImage, "image/compressed",
                                                self._on_compressed, INPUT_QOS,
                                                event_callbacks=lost)
        else:
            self.sub = self.create_subscription(Image, "image", self._on_image, INPUT_QOS,
                                                event_callbacks=lost)
        self.get_logger().info(
            f"detector '{self.detector_name}' ready in {time.perf_counter() - t0:.2f} s; "
            f"input {self.sub.topic_name} ({'CompressedImage' if self.compressed else 'Image'})"
            f", output {self.edges_pub.topic_name}")

    # ------------------------------------------------------------------ frames
    def _on_image(self, msg: Image) -> None:
        self._handle(msg, image_to_array)

    def _on_compressed(self, msg: CompressedImage) -> None:
        self._handle(msg, compressed_to_array)

    def _on_lost(self, count: int) -> None:
        for _ in range(count):
            self.stats.skipped("lost_in_transport")
        self.get_logger().warning(
            f"{count} frame(s) lost by the middleware before they arrived (e.g. larger than "
            "the transport carries: msg_docs/detector.md, Limits)",
            throttle_duration_sec=LOG_THROTTLE_S)

    def _skip(self, reason: str, text: str) -> None:
        self.stats.skipped(reason)
        self.get_logger().warning(f"skipping frame ({reason}): {text}",
                                  throttle_duration_sec=LOG_THROTTLE_S)

    def _handle(self, msg, decode) -> None:
        t = self.stats.arrived()
        try:
            frame = decode(msg)
        except ImageConversionError as exc:
            self._skip(classify_image_error(str(exc)), str(exc))
            return
        try:
            detection = self.detector.detect(frame)
            out = array_to_image(detection.edges, "mono8", header=copy_header(msg.header))
        except (ValueError, ImageConversionError) as exc:
            self._skip("detector_refused", str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - one bad frame must not stop the node
            self._skip("internal_error", f"{exc!r}\n{traceback.format_exc(limit=3)}")
            return
        self.edges_pub.publish(out)
        self.stats.output(t)

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        values = self.stats.values()
        values["detector"] = self.detector_name
        values["input_topic"] = self.sub.topic_name
        idle = self.stats.last_input is None or time.monotonic() - self.stats.last_input > 5.0
        recent_skip = values["skipped"] > getattr(self, "_skips_reported", 0)
        self._skips_reported = values["skipped"]
        quiet = time.monotonic() - (self.stats.last_input or self.stats.started) > 5.0
        publishers = self.count_publishers(self.sub.topic_name) if quiet else 0
        if publishers:  # frames too large for the transport vanish without a trace
            level = DiagnosticStatus.WARN
            text = (f"no frame arrived for 5 s from {publishers} publisher(s) of "
                    f"{self.sub.topic_name} (frames larger than the transport carries never "
                    "arrive: msg_docs/detector.md, Limits)")
            self.get_logger().warning(text, throttle_duration_sec=LOG_THROTTLE_S)
        elif idle:
            level, text = DiagnosticStatus.OK, "waiting for images"
        elif recent_skip:
            level, text = DiagnosticStatus.WARN, f"skipping frames ({self.stats.last_skip})"
        else:
            level, text = DiagnosticStatus.OK, "ok"
        publish_node_status(self, self.diag_pub, level, text, values)

    def close(self) -> str:
        """One-line summary for the shutdown log."""
        return (f"received {self.stats.counts['received']}, published "
                f"{self.stats.counts['published']}, skipped {sum(self.stats.skips.values())}")


def main(args=None) -> int:
    """Console script ``detector`` (``ros2 run sportscal_ros detector``)."""
    return run_node(DetectorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
