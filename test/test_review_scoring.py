"""The pure half of the match-day tools: scoring a recorded collector result, drop causes,
measured rates, the camera topic of a bag, match recording topics."""
import json
from pathlib import Path

import numpy as np
import pytest

from sportscal_ros.review.recording import PoseRecord, Recording, StatusRecord
from sportscal_ros.review.scoring import (LOST_AT_CALIBRATOR, LOST_AT_DETECTOR,
                                          LOST_BEFORE_NODES, NO_STATUS, drop_cause, rate_hz,
                                          score)

DATA = Path(__file__).resolve().parent / "data"
BUNDLED = Path(__file__).resolve().parents[1] / "bags" / "soccer_synthetic"
SOCCER_RECT = (0.0, 0.0, 105.0, 68.0)


@pytest.fixture(scope="module")
def bundled():
    """Frame stamps and ground truth of the bundled soccer bag."""
    from sportscal_ros.review.input_bag import bag_image_topic, frame_stamps, ground_truth
    topic = bag_image_topic(BUNDLED)
    return frame_stamps(BUNDLED, topic), ground_truth(BUNDLED)


def test_scoring_a_recorded_collector_result(bundled):
    """A collector result recorded by the main job on the bundled bag (a loaded machine: the
    detector kept up with about one frame in six), scored again from the file."""
    stamps, truth = bundled
    rec = Recording.load(DATA / "main_job_recording.json")
    frames, rows, s = score(stamps, rec, truth, SOCCER_RECT)
    assert len(rows) == s["frames"] == 250 and s["passes"] == 1
    trusted = {p.stamp_ns for p in rec.poses}
    assert s["processed"] == len(rec.statuses) == 44
    assert s["calibrated"] == len(trusted) == 43
    assert [r["frame"] for r in rows if r["calibrated"]] == \
        [i for i, st in enumerate(stamps) if st in trusted]
    # every frame with no status had no edge image either: lost at the detector
    assert s["not_processed_causes"] == {LOST_AT_DETECTOR: 250 - 44}
    assert s["not_calibrated_reasons"] == {"low confidence": 1}
    assert sum(s["states"].values()) == 44
    # rates from arrival times, not from the bag's nominal length
    arrivals = sorted(a for a, _ in rec.images)
    assert s["rates_hz"]["input"] == pytest.approx(249 / (arrivals[-1] - arrivals[0]))
    pose_t = sorted(p.arrival_s for p in rec.poses)
    assert s["rates_hz"]["poses"] == pytest.approx(42 / (pose_t[-1] - pose_t[0]))
    # latency of frame 0: its status arrival minus its image arrival at the collector
    first = next(st for st in rec.statuses if st.stamp_ns == stamps[0])
    image0 = next(a for a, st in rec.images if st == stamps[0])
    assert float(rows[0]["latency_ms"]) == pytest.approx(1e3 * (first.arrival_s - image0),
                                                         abs=0.05)
    assert s["latency_ms"]["p95"] >= s["latency_ms"]["p50"] > 0
    assert s["calibrator_ms"]["n"] == 44 and s["detector_ms"]["n"] == 44
    # the poses were right: scored against the bag's ground truth
    assert s["ground_truth"] and s["iou_part_mean"] > 0.98 and s["iou_part_min"] > 0.9


def test_scoring_without_ground_truth_has_no_iou(bundled):
    stamps, _ = bundled
    rec = Recording.load(DATA / "main_job_recording.json")
    _, rows, s = score(stamps, rec, {}, SOCCER_RECT)
    assert not s["ground_truth"] and "iou_part_mean" not in s and "iou_part" not in rows[0]
    assert s["calibrated"] == 43


def _status(t, stamp, ok, reason=""):
    return StatusRecord(t, stamp, {"ok": "true" if ok else "false", "reason": reason,
                                   "state": "tracking", "confidence": "0.7",
                                   "timing_ms.total": "10"})


def _pose(t, stamp):
    return PoseRecord(t, stamp, 0.1, -0.2, 2500.0, tuple(np.eye(3).reshape(9)))


def test_each_unprocessed_frame_gets_where_it_was_lost():
    stamps = [1000, 2000, 3000, 4000, 5000]
    rec = Recording(images=[(0.0, 1000), (0.04, 2000), (0.08, 3000), (0.16, 5000)],
                    edges=[(0.02, 1000), (0.1, 3000), (0.18, 5000)],
                    statuses=[_status(0.05, 1000, True), _status(0.2, 5000, False, "low "
                                                                                  "confidence")],
                    poses=[_pose(0.051, 1000)])
    frames, rows, s = score(stamps, rec, {}, SOCCER_RECT)
    assert [f.cause for f in frames] == ["trusted", LOST_AT_DETECTOR, LOST_AT_CALIBRATOR,
                                         LOST_BEFORE_NODES, "refused: low confidence"]
    assert rows[4]["reason"] == "low confidence" and rows[2]["reason"] == LOST_AT_CALIBRATOR
    assert float(rows[0]["latency_ms"]) == pytest.approx(50.0)
    assert float(rows[0]["pose_latency_ms"]) == pytest.approx(51.0)
    assert float(rows[0]["detector_ms"]) == pytest.approx(20.0)
    assert s["processed"] == 2 and s["calibrated"] == 1
    assert s["rates_hz"]["input"] == pytest.approx(3 / 0.16)
    assert drop_cause(True, False, edges_watched=False) == NO_STATUS


def test_replayed_bag_counts_every_pass():
    stamps = [1000, 2000]
    rec = Recording(images=[(0.0, 1000), (0.04, 2000), (1.0, 1000), (1.04, 2000)],
                    statuses=[_status(0.05, 1000, True), _status(1.05, 1000, True),
                              _status(1.09, 2000, True)],
                    poses=[_pose(0.05, 1000), _pose(1.05, 1000), _pose(1.09, 2000)])
    _, rows, s = score(stamps, rec, {}, SOCCER_RECT)
    assert s["passes"] == 2 and s["frames"] == 4 and s["processed"] == 3
    assert s["calibrated_share"] == pytest.approx(0.75)
    assert float(rows[0]["latency_ms"]) == pytest.approx(50.0)  # the last pass


def test_rate_needs_two_arrivals():
    assert rate_hz([]) is None and rate_hz([3.0]) is None
    assert rate_hz([0.0, 0.5, 1.0]) == pytest.approx(2.0)


def test_recording_round_trips_through_json():
    rec = Recording(images=[(0.0, 1)], edges=None, statuses=[_status(0.1, 1, True)],
                    poses=[_pose(0.1, 1)], diagnostics={"a": {"message": "ok"}},
                    errors=["x"])
    again = Recording.from_json(rec.to_json())
    assert again == rec and json.loads(rec.to_json())["edges"] is None


def test_camera_topic_is_found_in_the_bag():
    from sportscal_ros.review.input_bag import find_image_topic
    c, r = "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/Image"
    t = find_image_topic({"/cam1/frames": c, "/ground_truth/camera_info": "x"})
    assert t.name == "/cam1/frames" and t.compressed
    t = find_image_topic({"/match/raw": r, "/camera/edges": r, "/camera/overlay": r})
    assert t.name == "/match/raw" and not t.compressed
    with pytest.raises(ValueError, match="no camera image topic"):
        find_image_topic({"/camera/edges": r})
    with pytest.raises(ValueError, match="--image-topic"):
        find_image_topic({"/a": c, "/b": r})
    assert find_image_topic({"/a": c, "/b": r}, "/b").name == "/b"


def test_match_recording_topics():
    from sportscal_ros.bag.record_match import match_topics
    specs = match_topics("/camera")
    names = [s.split(":")[0] for s in specs]
    assert names[0] == "/camera/image/compressed"
    for out in ("camera_pose", "camera_info", "ptz", "homography", "calibration_status"):
        assert f"/camera/{out}" in names
    assert "/diagnostics" in names and "/camera/overlay" not in names
    assert "/camera/overlay" in [s.split(":")[0] for s in match_topics("/camera", overlay=True)]
    assert match_topics("/cam2", "/cam2/raw")[0] == "/cam2/raw:sensor_msgs/msg/Image"
