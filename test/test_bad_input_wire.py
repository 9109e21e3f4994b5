"""Bad input on the wire: the nodes (real processes) skip it, count it in /diagnostics, publish
nothing for it and keep running."""
from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from ros_helpers import REPO, RosProbe, build_hog_db, start_node, values_of

FRAME = REPO / "sportscal_core" / "data" / "worldcup_train_val_16.jpg"


@pytest.fixture(scope="session")
def hog_db(tmp_path_factory):
    return build_hog_db(tmp_path_factory)


def _header(msg, k: int):
    msg.header.stamp.sec = 1000 + k
    msg.header.frame_id = "camera"
    return msg


def _image(k, width, height, encoding, step, data):
    from sensor_msgs.msg import Image
    m = _header(Image(), k)
    m.width, m.height, m.encoding, m.step = width, height, encoding, step
    m.data = bytes(data)
    return m


def _send(probe, pub, msgs, gap=0.6):
    """Publish one at a time, slower than the nodes' worst case, so none is overwritten in the
    depth-1 input queue."""
    for m in msgs:
        pub.publish(m)
        time.sleep(gap)


def _last_diag(diags, name):
    for _, d in reversed(diags):
        v = values_of(d)
        if name in v:
            return v[name]
    return {}


def test_bad_raw_images_and_noise_frames(ros_env, tmp_path, hog_db):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import Image

    from sportscal_ros.conversions import stamp_ns, status_values
    from sportscal_ros.image_conversion import array_to_image

    ns = ["-r", "__ns:=/cam", "-p", "diagnostics_period_s:=0.5"]
    det = start_node("detector", ros_env, tmp_path, *ns)
    cal = start_node("calibrator", ros_env, tmp_path, *ns, "-p", f"database:={hog_db}",
                     "-p", "tracking:=false")
    probe = RosProbe(ros_env)
    try:
        edges = probe.collect(Image, "/cam/edges", raw=True)
        poses = probe.collect(PoseStamped, "/cam/camera_pose")
        status = probe.collect(DiagnosticArray, "/cam/calibration_status")
        diags = probe.collect(DiagnosticArray, "/diagnostics")
        pub = probe.publisher(Image, "/cam/image")
        edge_pub = probe.publisher(Image, "/cam/edges")
        assert probe.wait_for(lambda: pub.get_subscription_count() >= 1
                              and edge_pub.get_subscription_count() >= 2, 60, (det, cal)), \
            det.output() + cal.output()
        time.sleep(0.5)
        frame = cv2.imread(str(FRAME))
        h, w = frame.shape[:2]
        rng = np.random.default_rng(0)
        bad = [
            _image(1, w, h, "32FC1", w * 4, np.zeros(w * h * 4, np.uint8)),   # wrong encoding
            _image(2, 0, 0, "bgr8", 0, b""),                                   # zero size
            _image(3, w, h, "bgr8", w * 2, np.zeros(w * h * 3, np.uint8)),    # step < w*3
            _image(4, w, h, "bgr8", w * 3, np.zeros(100, np.uint8)),          # short data
            _image(5, 40, 20, "mono8", 40, np.zeros(800, np.uint8)),          # too small
        ]
        crowd = [_header(array_to_image(rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
                                        "rgb8"), 10 + i) for i in range(3)]   # pure crowd noise
        good = [_header(array_to_image(frame, "bgr8"), 20)]
        _send(probe, pub, bad)
        # inputs keep only the newest frame: send each readable frame once the previous one
        # is through, or it may replace that one in a node's depth-1 queue
        for msg, k in zip(crowd + good, (10, 11, 12, 20)):
            _send(probe, pub, [msg], gap=0.0)
            assert probe.wait_for(lambda: any(stamp_ns(m.header) == (1000 + k) * 10**9
                                              for _, m in status), 30, (det, cal)), k
        # the calibrator refuses bad edge images too
        _send(probe, edge_pub, [
            _header(array_to_image(frame, "bgr8"), 30),                           # not mono8
            _header(array_to_image(np.zeros((30, 40), np.uint8), "mono8"), 31),  # too small
        ])
        time.sleep(1.2)  # one more diagnostics period
        assert det.alive() and cal.alive(), det.output() + cal.output()
        ddet = _last_diag(diags, "sportscal: /cam/detector")
        dcal = _last_diag(diags, "sportscal: /cam/calibrator")
    finally:
        rc = (det.stop(), cal.stop())
        probe.close()
    assert rc == (0, 0), det.output() + cal.output()

    from rclpy.serialization import deserialize_message
    edge_stamps = {stamp_ns(deserialize_message(m, Image).header) // 10**9 - 1000
                   for _, m in edges}
    # only the readable frames (crowd noise and the real one) gave edge images; plus the two
    # edge images this test published itself
    assert edge_stamps - {30, 31} == {10, 11, 12, 20}, edge_stamps
    for key in ("skipped.unsupported_encoding", "skipped.empty_image", "skipped.bad_step",
                "skipped.short_data", "skipped.detector_refused"):
        assert int(ddet.get(key, 0)) == 1, (key, ddet)
    assert int(ddet["skipped"]) == 5 and int(ddet["published"]) == 4
    assert "skipping" in det.output()  # logged

    frame_status = {stamp_ns(m.header) // 10**9 - 1000: status_values(m.status[0])
                    for _, m in status}
    for k in (10, 11, 12):  # crowd noise: not trusted, no pose, a reason
        assert frame_status[k]["ok"] == "false" and frame_status[k]["reason"], frame_status[k]
    pose_frames = {stamp_ns(m.header) // 10**9 - 1000 for _, m in poses}
    assert not pose_frames & {10, 11, 12, 30, 31}
    assert frame_status[20]["ok"] == "true" and pose_frames == {20}, frame_status[20]
    assert int(dcal["skipped.edges_not_mono8"]) == 1 and int(dcal["skipped.bad_edges"]) == 1
    nc = {k: v for k, v in dcal.items() if k.startswith("not_calibrated.")}
    assert sum(int(v) for v in nc.values()) == 3, dcal
    print(f"\ndetector skips: { {k: v for k, v in ddet.items() if k.startswith('skipped')} }"
          f"\ncalibrator: {nc}, skips edges_not_mono8 {dcal['skipped.edges_not_mono8']}, "
          f"bad_edges {dcal['skipped.bad_edges']}")


def test_garbage_compressed_images(ros_env, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import CompressedImage, Image

    from sportscal_ros.conversions import stamp_ns
    from sportscal_ros.image_conversion import array_to_compressed

    det = start_node("detector", ros_env, tmp_path, "-r", "__ns:=/cam", "-p",
                     "compressed:=true", "-p", "diagnostics_period_s:=0.5")
    probe = RosProbe(ros_env)
    try:
        edges = probe.collect(Image, "/cam/edges", raw=True)
        diags = probe.collect(DiagnosticArray, "/diagnostics")
        pub = probe.publisher(CompressedImage, "/cam/image/compressed")
        assert probe.wait_for(lambda: pub.get_subscription_count() >= 1, 60, (det,)), \
            det.output()
        time.sleep(0.5)
        rng = np.random.default_rng(1)
        msgs = []
        for k, (fmt, data) in enumerate([
                ("jpeg", rng.integers(0, 256, 50_000, dtype=np.uint8).tobytes()),  # garbage
                ("jpeg", b""),                                                      # empty
                ("jpeg", b"\xff\xd8\xff\xe0" + bytes(1000)),                        # bad JPEG
                ("png", b"\x89PNG\r\n\x1a\n" + bytes(200))]):                       # bad PNG
            m = _header(CompressedImage(), k)
            m.format, m.data = fmt, data
            msgs.append(m)
        good = _header(array_to_compressed(cv2.imread(str(FRAME)), 80), 9)
        _send(probe, pub, msgs + [good])
        assert probe.wait_for(lambda: len(edges) >= 1, 20, (det,)), det.output()
        time.sleep(1.2)
        assert det.alive(), det.output()
        d = _last_diag(diags, "sportscal: /cam/detector")
    finally:
        rc = det.stop()
        probe.close()
    assert rc == 0, det.output()
    from rclpy.serialization import deserialize_message
    assert [stamp_ns(deserialize_message(m, Image).header) // 10**9 - 1000
            for _, m in edges] == [9]
    assert int(d["skipped.undecodable"]) == 3 and int(d["skipped.empty_compressed"]) == 1, d
    assert int(d["published"]) == 1
