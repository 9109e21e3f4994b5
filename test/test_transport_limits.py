"""The transport's limit is the one stated (config/fastdds_shm.xml, msg_docs/detector.md), and
a frame it cannot carry is counted and logged by the detector, never silently gone."""
from __future__ import annotations

import time

from ros_helpers import RosProbe, start_node
from sportscal_ros.dds_profile import largest_message_bytes, packaged_profile_path

CDR_IMAGE_OVERHEAD = 64  # header, encoding, sizes of a sensor_msgs/Image


def test_the_profile_carries_what_the_docs_promise(repo_root):
    limit = largest_message_bytes(packaged_profile_path())
    assert limit >= 7680 * 4320 * 3 + CDR_IMAGE_OVERHEAD   # raw bgr8 8K UHD frames
    assert limit >= 8192 * 8192 + CDR_IMAGE_OVERHEAD       # mono8 edges of 8192x8192 frames
    assert limit < 8192 * 8192 * 3                          # raw bgr8 8192x8192: not carried
    doc = (repo_root / "msg_docs" / "detector.md").read_text()
    assert "7680 x 4320" in doc and "lost_in_transport" in doc
    assert largest_message_bytes(None) is None


def test_every_frame_arrives_or_is_counted_lost(ros_env, tmp_path):
    """Frames over the segment size between frames that arrive: each one is either received
    (Fast DDS may still get it through) or counted as skipped.lost_in_transport; and a
    publisher whose frames never arrive makes the diagnostics warn."""
    import numpy as np
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Image

    from sportscal_ros.image_conversion import array_to_image
    det = start_node("detector", ros_env, tmp_path, "-r", "__ns:=/cam", "-p",
                     "diagnostics_period_s:=0.5")
    probe = RosProbe(ros_env)
    try:
        edges = probe.collect(Image, "/cam/edges", raw=True)
        diags = probe.collect(DiagnosticArray, "/diagnostics")
        camera_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        pub = probe.publisher(Image, "/cam/image", camera_qos)
        assert probe.wait_for(lambda: pub.get_subscription_count() >= 1, 60, (det,)), \
            det.output()

        def status():
            for _, d in reversed(diags):
                for st in d.status:
                    if st.name == "sportscal: /cam/detector":
                        return st.message, {kv.key: kv.value for kv in st.values}
            return "", {}
        # a publisher that sends nothing that arrives: the diagnostics say so
        assert probe.wait_for(lambda: "no frame arrived for 5 s from 1 publisher"
                              in status()[0], 20, (det,)), (status(), det.output())
        big = Image()  # wider than the detector takes, so one that arrives is refused at once
        big.width, big.height, big.encoding, big.step = 9000, 5500, "bgr8", 27000
        big.data = bytes(27000 * 5500)  # 148.5 MB, over the 128 MiB segment
        small = array_to_image(np.zeros((360, 640, 3), np.uint8), "bgr8")
        frames = [small, big, small, big, small]
        for msg in frames:
            pub.publish(msg)
            time.sleep(1.0)
        assert probe.wait_for(lambda: len(edges) >= 3, 30, (det,)), det.output()

        def accounted():
            v = status()[1]
            return int(v.get("received", 0)) + int(v.get("skipped.lost_in_transport", 0))
        assert probe.wait_for(lambda: accounted() == len(frames), 10, (det,)), \
            (status(), det.output())
        values = status()[1]
    finally:
        rc = det.stop()
        probe.close()
    assert rc == 0, det.output()
    assert "no frame arrived for 5 s" in det.output()
    lost = int(values.get("skipped.lost_in_transport", 0))
    if lost:
        assert "lost by the middleware" in det.output()
    print(f"\n2 raw frames of 148.5 MB (over the 128 MiB segment) between 3 that fit: "
          f"{lost} counted lost_in_transport, {2 - lost} arrived (refused: "
          f"{values.get('skipped.detector_refused', 0)}); a publisher whose frames never "
          "arrive: diagnostics WARN 'no frame arrived for 5 s from 1 publisher(s)'")
