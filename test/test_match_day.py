"""The match-day path end to end: a bag without ground truth through the main job (report,
overlay video, recorded output bag), that bag reviewed without the nodes, from-video's rate
and size, and the live publisher."""
import json
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from review_helpers import BUNDLED, IMAGE, frame_fate, write_output_bag
from ros_helpers import REPO, Proc, RosProbe, build_hog_db, console

FRAMES = 40


def _video_frames(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def _camera_only_bag(path: Path, topic: str, frames: int) -> None:
    """The bundled bag's first frames on another topic, no ground truth."""
    from sportscal_ros.bag.store import BagReader, BagWriter
    with BagReader(BUNDLED) as reader, BagWriter(path) as writer:
        writer.add_topic(topic, "sensor_msgs/msg/CompressedImage", reliable=False)
        for k, m in enumerate(reader.messages([IMAGE])):
            if k == frames:
                break
            writer.write(topic, m.timestamp_ns, m.data)


def _review(bag: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run(console("sportscal-bag") + ["review", str(bag), "-o", str(out)],
                          capture_output=True, text=True, timeout=300, cwd=REPO)


def test_main_job_on_a_bag_without_ground_truth(ros_env, tmp_path, tmp_path_factory):
    """Any camera topic name, no ground truth: a report, an overlay video, and the recorded
    match bag reviewed afterwards without the nodes gives the same outcomes."""
    db = build_hog_db(tmp_path_factory)
    bag, out, recorded = tmp_path / "match", tmp_path / "out", tmp_path / "recorded"
    _camera_only_bag(bag, "/stadium/cam3/compressed", FRAMES)
    proc = subprocess.run(console("sportscal-main-job") + [
        "--bag", str(bag), "--output", str(out), "--database", str(db), "--detector",
        "classical", "--record", str(recorded), "--rate", "0.25"],  # room on a loaded machine
        env=ros_env, capture_output=True, text=True, timeout=400, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "no ground truth in the bag" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["frames"] == FRAMES and not s["ground_truth"] and s["errors"] == []
    assert s["image_topic"] == "/stadium/cam3/compressed" and s["detector"] == "classical"
    assert s["processed"] >= 0.5 * FRAMES and s["calibrated"] >= 0.25 * FRAMES
    assert 0.7 * 6.25 < s["rates_hz"]["input"] < 1.3 * 6.25  # 25 fps played at 0.25
    assert s["latency_ms"]["p50"] > 0 and s["calibrator_ms"]["n"] == s["processed"]
    assert sum(s["not_processed_causes"].values()) == FRAMES - s["processed"]
    assert set(s["rss_mb"]) == {"detector", "calibrator"}
    rows = (out / "frames.csv").read_text().splitlines()
    assert len(rows) == FRAMES + 1 and "iou_part" not in rows[0]
    assert _video_frames(out / "overlay.mp4") == FRAMES
    for name in ("contact_sheet.jpg", "ptz.png", "recording.json"):
        assert (out / name).is_file(), name
    assert not (out / "overlay_strip.jpg").exists()  # only with ground truth

    review = _review(recorded, tmp_path / "review")
    assert review.returncode == 0, review.stderr[-3000:]
    r = json.loads((tmp_path / "review" / "summary.json").read_text())
    assert r["frames"] == FRAMES and r["image_topic"] == "/stadium/cam3/compressed"
    # the recorder matched the outputs before playback: it kept every one of them
    assert (r["processed"], r["calibrated"]) == (s["processed"], s["calibrated"])
    assert _video_frames(tmp_path / "review" / "overlay.mp4") == FRAMES


def test_review_of_a_recorded_match_bag_without_the_nodes(tmp_path):
    bag, out = tmp_path / "recorded", tmp_path / "review"
    stamps = write_output_bag(bag, FRAMES, latency_s=0.04, ground_truth=True)
    proc = _review(bag, out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    s = json.loads((out / "summary.json").read_text())
    fates = [frame_fate(i) for i in range(FRAMES)]
    assert s["frames"] == len(stamps) == FRAMES
    assert s["calibrated"] == fates.count("trusted")
    assert s["processed"] == FRAMES - fates.count("dropped")
    assert s["not_calibrated_reasons"] == {"low confidence": fates.count("refused")}
    assert s["latency_ms"]["p50"] == pytest.approx(40.0, abs=0.5)
    assert s["rates_hz"]["input"] == pytest.approx(25.0, rel=0.01)
    assert s["iou_part_min"] > 0.999  # the recorded poses were the ground truth
    rows = (out / "frames.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[3]) for r in rows] == [int(f == "trusted") for f in fates]
    assert _video_frames(out / "overlay.mp4") == FRAMES
    sheet = cv2.imread(str(out / "contact_sheet.jpg"))
    plot = cv2.imread(str(out / "ptz.png"))
    assert sheet is not None and sheet.shape[1] == 1600 and plot is not None


def test_review_refuses_a_bag_without_node_outputs(tmp_path):
    proc = _review(BUNDLED, tmp_path / "out")
    assert proc.returncode == 2 and "calibration_status" in proc.stderr
    assert "Traceback" not in proc.stderr


def _write_video(path: Path, frames: int, fps: float, size=(160, 96)) -> None:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    for i in range(frames):
        img = np.full((size[1], size[0], 3), 40, np.uint8)
        cv2.putText(img, str(i), (10, 60), cv2.FONT_HERSHEY_SIMPLEX, 1.5, (255, 255, 255), 2)
        w.write(img)
    w.release()


def test_from_video_keeps_rate_and_size_and_resamples_when_told(tmp_path):
    from sportscal_ros.bag.store import BagReader
    video = tmp_path / "clip.avi"
    _write_video(video, 10, 10.0)

    def convert(name, *extra):
        out = tmp_path / name
        proc = subprocess.run(console("sportscal-bag") + ["from-video", str(video), "-o",
                                                          str(out), "--start", "100", *extra],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        with BagReader(out) as r:
            msgs = list(r.messages())
        return proc.stderr, msgs

    log, msgs = convert("native")
    assert len(msgs) == 10 and "as the video" in log and "160x96" in log
    assert np.allclose(np.diff([m.timestamp_ns for m in msgs]), 1e8)
    _, msgs = convert("double", "--fps", "20")
    assert len(msgs) == 20  # every frame twice: the clip keeps its 1 s
    assert np.allclose(np.diff([m.timestamp_ns for m in msgs]), 5e7)
    _, msgs = convert("half", "--fps", "5", "--width", "80")
    assert len(msgs) == 5


def test_live_source_publishes_a_stream(ros_env, tmp_path):
    from sensor_msgs.msg import CompressedImage

    from sportscal_ros.image_conversion import compressed_to_array
    video = tmp_path / "feed.avi"
    _write_video(video, 600, 20.0)  # 30 s: long enough for discovery on a loaded machine
    probe = RosProbe(ros_env)
    try:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        got = probe.collect(CompressedImage, "/camera/image/compressed",
                            QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                                       reliability=ReliabilityPolicy.BEST_EFFORT))
        src = Proc(console("sportscal-live-source") + [str(video), "--frame-id", "cam9"],
                   ros_env, tmp_path / "live.log")
        received = probe.wait_for(lambda: len(got) >= 20, 25.0, procs=[src])
        assert src.stop() == 0, src.output()  # Ctrl-C: a clean stop
        assert received, (len(got), src.output())
    finally:
        probe.close()
    times = [t for t, _ in got]
    # paced at the file's 20 fps (the median gap: the first frames after discovery may
    # arrive bunched)
    assert np.median(np.diff(times)) > 1 / 30
    msg = got[-1][1]
    assert msg.header.frame_id == "cam9" and compressed_to_array(msg).shape == (96, 160, 3)
    assert "published" in src.output() and "Traceback" not in src.output()


def test_live_source_that_cannot_open_is_one_line(tmp_path):
    proc = subprocess.run(console("sportscal-live-source") + [str(tmp_path / "nope.mp4")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "cannot open" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_set_up_precedence(tmp_path, monkeypatch):
    """--detector > a given parameter file's detector > the sport's default detector."""
    from sportscal_core.detect import default_detector
    from sportscal_ros.main_job.job_setup import resolve
    monkeypatch.delenv("SPORTSCAL_DATABASE", raising=False)
    db = tmp_path / "db.npz"
    db.write_bytes(b"")  # only its existence is checked here; the calibrator loads it
    assert default_detector("soccer") == "classical"
    assert default_detector("volleyball") == "classical"
    assert default_detector("tennis") == "classical"
    assert default_detector("basketball") == "classical"
    s = resolve(None, None, None, str(db), None)  # config/sportscal.yaml: soccer
    assert (s.sport, s.detector, s.database) == ("soccer", "classical", str(db.resolve()))
    assert resolve(None, "tennis", "network-tennis", str(db), None).detector == "network-tennis"
    assert resolve(None, None, "classical", str(db), None).detector == "classical"
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    detector: network\n    sport: tennis\n")
    s = resolve(str(params), None, None, str(db), None)
    assert (s.sport, s.detector) == ("tennis", "network")
    assert resolve(str(params), None, "classical", str(db), None).detector == "classical"
    assert "sport:=tennis" in " ".join(s.calibrator_args())
    with pytest.raises(SystemExit, match="no such database"):
        resolve(None, None, None, str(tmp_path / "nope.npz"), None)
