"""Bag tools: record -> info -> play round trip over real processes, damaged bags,
from-video, and the bundled bags."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import cv2
import numpy as np
import pytest
import yaml

from ros_helpers import REPO, Proc, RosProbe, console

BAGS = REPO / "bags"


def _bag_cli(*args, env=None, timeout=60):
    return subprocess.run(console("sportscal-bag") + list(args), capture_output=True, text=True,
                          timeout=timeout, env=env)


def _info(path, *extra, env=None):
    proc = _bag_cli("info", str(path), "--json", *extra, env=env)
    return proc.returncode, json.loads(proc.stdout) if proc.stdout.strip() else None, proc


def _pose(k: int):
    from geometry_msgs.msg import PoseStamped
    m = PoseStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = 100 + k, 1000 * k
    m.header.frame_id = "field"
    m.pose.position.x = float(k)
    m.pose.orientation.w = 1.0
    return m


def _jpeg(k: int, size: int = 0):
    from sensor_msgs.msg import CompressedImage
    m = CompressedImage()
    m.header.stamp.sec = 100 + k
    m.header.frame_id = "camera"
    m.format = "jpeg"
    # a given size: incompressible bytes (so a bag of them spans several MCAP chunks)
    m.data = np.random.default_rng(k).bytes(size) if size else bytes([k % 256]) * (1000 + k)
    return m


# --------------------------------------------------------------------------- round trip


def test_record_info_play_round_trip(ros_env, tmp_path):
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import CompressedImage

    bag = tmp_path / "rec"
    n = 15
    rec = Proc(console("sportscal-bag") + ["record", "/test/pose", "test/jpeg", "-o", str(bag)],
               ros_env, tmp_path / "record.log")
    probe = RosProbe(ros_env)
    try:
        pose_pub = probe.publisher(PoseStamped, "/test/pose")
        jpeg_pub = probe.publisher(CompressedImage, "/test/jpeg")
        assert probe.wait_for(lambda: pose_pub.get_subscription_count() >= 1
                              and jpeg_pub.get_subscription_count() >= 1, 30, (rec,)), \
            rec.output()
        time.sleep(0.5)
        sent = []
        for k in range(n):
            pose_pub.publish(_pose(k))
            jpeg_pub.publish(_jpeg(k))
            sent.append(time.monotonic())
            time.sleep(0.05)
        time.sleep(0.5)
    finally:
        rc = rec.stop(signal.SIGINT)  # the recording survives Ctrl-C
        probe.close()
    assert rc == 0, rec.output()
    assert (bag / "metadata.yaml").is_file(), rec.output()

    rc, info, proc = _info(bag, "--check")
    assert rc == 0, proc.stderr
    assert info["version"] == 9 and info["storage"] == "mcap"
    assert info["compression"] == ["zstd"]
    topics = {t["name"]: t for t in info["topics"]}
    assert topics["/test/pose"]["type"] == "geometry_msgs/msg/PoseStamped"
    assert topics["/test/jpeg"]["type"] == "sensor_msgs/msg/CompressedImage"
    assert topics["/test/pose"]["count"] == n and topics["/test/jpeg"]["count"] == n
    assert topics["/test/pose"]["read"] == n
    # type hashes: the ones the installed Jazzy message packages carry
    for name, pkg, msg in (("/test/pose", "geometry_msgs", "PoseStamped"),
                           ("/test/jpeg", "sensor_msgs", "CompressedImage")):
        desc = json.loads((REPO / ".venv" / "share" / pkg / "msg" / f"{msg}.json").read_text()) \
            if (REPO / ".venv" / "share" / pkg / "msg" / f"{msg}.json").is_file() else None
        assert topics[name]["type_hash"].startswith("RIHS01_")
        if desc:
            want = next(h["hash_string"] for h in desc["type_hashes"]
                        if h["type_name"] == f"{pkg}/msg/{msg}")
            assert topics[name]["type_hash"] == want
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    text = _bag_cli("info", str(bag)).stdout
    assert "/test/pose" in text and "15 msgs" in text and "duration" in text

    # play it back: same messages, original timing
    probe = RosProbe(ros_env)
    try:
        poses = probe.collect(PoseStamped, "/test/pose")
        jpegs = probe.collect(CompressedImage, "/test/jpeg")
        play = Proc(console("sportscal-bag") + ["play", str(bag), "--wait-subscribers", "20"],
                    ros_env, tmp_path / "play.log")
        assert play.wait(60) == 0, play.output()
        probe.wait_for(lambda: len(poses) >= n and len(jpegs) >= n, 5)
    finally:
        probe.close()
    assert [serialize_message(m) for _, m in poses] == [serialize_message(_pose(k))
                                                        for k in range(n)]
    assert [bytes(m.data) for _, m in jpegs] == [bytes(_jpeg(k).data) for k in range(n)]
    gaps = np.diff([t for t, _ in poses])
    sent_gaps = np.diff(sent)
    assert abs(np.median(gaps) - np.median(sent_gaps)) < 0.03, (gaps, sent_gaps)
    assert abs((poses[-1][0] - poses[0][0]) - (sent[-1] - sent[0])) < 0.3


# --------------------------------------------------------------------------- damaged bags


def _write_bag(path, n=30, size=100_000):
    from sportscal_ros.bag.store import BagWriter
    with BagWriter(path) as w:
        for k in range(n):
            t = 1_000_000_000 + k * 40_000_000
            w.write_msg("/camera/image/compressed", t, _jpeg(k, size))
            w.write_msg("/p", t, _pose(k))
    return path


def test_truncated_bag_reports_and_keeps_what_is_readable(ros_env, tmp_path):
    from geometry_msgs.msg import PoseStamped

    bag = _write_bag(tmp_path / "bag", n=30, size=100_000)  # ~3 MB: several 1 MB chunks
    rc, info, _ = _info(bag)
    assert rc == 0 and info["messages"] == 60 and info["error"] is None
    mcap = next(bag.glob("*.mcap"))
    full = mcap.stat().st_size
    with open(mcap, "r+b") as f:
        f.truncate(int(full * 0.6))
    rc, info, proc = _info(bag)
    assert rc == 1, proc.stdout
    assert "truncated" in info["error"] and info["tolerant_read"]
    kept = info["messages"]
    assert 0 < kept < 60
    text = _bag_cli("info", str(bag))
    assert text.returncode == 1 and "error:" in text.stdout and "truncated" in text.stdout

    # play publishes the readable messages, then reports the damage (status 1)
    probe = RosProbe(ros_env)
    try:
        got = probe.collect(PoseStamped, "/p")
        play = Proc(console("sportscal-bag") + ["play", str(bag), "--rate", "4",
                                                "--topics", "/p", "--wait-subscribers", "20"],
                    ros_env, tmp_path / "play.log")
        assert play.wait(60) == 1, play.output()
        probe.wait_for(lambda: len(got) >= kept // 2, 5)
    finally:
        probe.close()
    assert "truncated" in play.output()
    assert [m.pose.position.x for _, m in got] == [float(k) for k in range(kept // 2)]

    # a broken metadata.yaml: the MCAP is still read
    (bag / "metadata.yaml").write_text("{{{ not yaml")
    rc, info, _ = _info(bag)
    assert info["messages"] == kept and rc == 1


def test_play_waits_for_the_number_of_subscribers_asked(ros_env, tmp_path):
    """One subscriber is not enough when two are asked for (the main job's collector matches
    before the detector): play waits the whole time, says so, then plays anyway."""
    from geometry_msgs.msg import PoseStamped
    bag = tmp_path / "small"
    _write_bag(bag, n=5, size=10)
    probe = RosProbe(ros_env)
    try:
        got = probe.collect(PoseStamped, "/p")
        play = Proc(console("sportscal-bag") + ["play", str(bag), "--topics", "/p",
                                                "--wait-subscribers", "3",
                                                "--min-subscribers", "2"],
                    ros_env, tmp_path / "play.log")
        t0 = time.monotonic()
        assert play.wait(60) == 0, play.output()
        assert time.monotonic() - t0 > 3.0
        probe.wait_for(lambda: len(got) >= 5, 5)
    finally:
        probe.close()
    assert "fewer than 2 subscriber(s) after 3 s on /p; playing anyway" in play.output()
    assert _bag_cli("play", str(bag), "--min-subscribers", "0").returncode != 0


def test_not_a_bag(tmp_path):
    (tmp_path / "empty").mkdir()
    proc = _bag_cli("info", str(tmp_path / "empty"))
    assert proc.returncode == 2 and "cannot read bag" in proc.stderr
    proc = _bag_cli("info", str(tmp_path / "missing"))
    assert proc.returncode == 2 and "no such bag" in proc.stderr
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(5000))
    proc = _bag_cli("info", str(junk))
    assert proc.returncode in (1, 2) and "error" in (proc.stdout + proc.stderr)
    proc = _bag_cli("record", "/x", "-o", str(tmp_path / "empty"))
    assert proc.returncode == 2 and "exists already" in proc.stderr


# --------------------------------------------------------------------------- from-video


def test_from_video(tmp_path):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import CompressedImage, Image

    from sportscal_ros.bag.store import BagReader
    video = tmp_path / "match.mp4"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10, (160, 96))
    assert w.isOpened()
    for i in range(12):
        w.write(np.full((96, 160, 3), 20 * i, np.uint8))
    w.release()
    out = tmp_path / "bag"
    proc = _bag_cli("from-video", str(video), "-o", str(out), "--fps", "5", "--start", "100")
    assert proc.returncode == 0, proc.stderr
    with BagReader(out) as r:
        msgs = list(r.messages())
    assert [m.topic for m in msgs] == ["/camera/image/compressed"] * 6
    imgs = [deserialize_message(m.data, CompressedImage) for m in msgs]
    assert [m.timestamp_ns for m in msgs] == [100 * 10**9 + k * 200_000_000 for k in range(6)]
    assert all(im.header.frame_id == "camera" and im.format == "jpeg" for im in imgs)
    first = cv2.imdecode(np.frombuffer(bytes(imgs[1].data), np.uint8), cv2.IMREAD_COLOR)
    assert first.shape == (96, 160, 3) and abs(float(first.mean()) - 40) < 8  # source frame 2
    raw = tmp_path / "raw"
    proc = _bag_cli("from-video", str(video), "-o", str(raw), "--raw", "--frame-id", "cam1",
                    "--max-frames", "3")
    assert proc.returncode == 0, proc.stderr
    with BagReader(raw) as r:
        msgs = list(r.messages())
    im = deserialize_message(msgs[0].data, Image)
    assert len(msgs) == 3 and msgs[0].topic == "/camera/image"
    assert (im.encoding, im.width, im.height, im.header.frame_id) == ("bgr8", 160, 96, "cam1")
    proc = _bag_cli("from-video", str(tmp_path / "nope.mp4"), "-o", str(tmp_path / "x"))
    assert proc.returncode == 2 and "no such video" in proc.stderr


# --------------------------------------------------------------------------- bundled bags


@pytest.mark.skipif(not (BAGS / "soccer_synthetic").is_dir(), reason="bundled bags missing")
def test_bundled_bags():
    from sportscal_ros.bag.store import BagReader
    total = sum(f.stat().st_size for f in BAGS.rglob("*") if f.is_file())
    assert total < 20e6, f"bundled bags take {total / 1e6:.1f} MB"
    readme = (BAGS / "README.md").read_text()
    assert "sportscal-bag make-bundled" in readme
    for name, seconds in (("soccer_synthetic", 10.0), ("volleyball_synthetic", 4.0)):
        rc, info, proc = _info(BAGS / name)
        assert rc == 0, proc.stdout + proc.stderr
        assert info["version"] == 9 and info["storage"] == "mcap"
        topics = {t["name"]: t for t in info["topics"]}
        assert topics["/camera/image/compressed"]["type"] == "sensor_msgs/msg/CompressedImage"
        assert topics["/ground_truth/camera_pose"]["type"] == "geometry_msgs/msg/PoseStamped"
        assert topics["/ground_truth/camera_info"]["type"] == "sensor_msgs/msg/CameraInfo"
        n = topics["/camera/image/compressed"]["count"]
        assert n == topics["/ground_truth/camera_pose"]["count"]
        assert n == topics["/ground_truth/camera_info"]["count"]
        assert info["duration_s"] == pytest.approx(seconds - 1 / 25, abs=0.05)
        with BagReader(BAGS / name) as r:
            first = next(iter(r.messages(["/camera/image/compressed"])))
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import CompressedImage
        img = deserialize_message(first.data, CompressedImage)
        frame = cv2.imdecode(np.frombuffer(bytes(img.data), np.uint8), cv2.IMREAD_COLOR)
        if name == "soccer_synthetic":
            assert frame.shape == (720, 1280, 3) and n == 250
        assert img.header.frame_id == "camera"
