"""Tracking a camera stream: state transitions, recovery, the fixed-centre estimate."""
import cv2
import numpy as np
import pytest

from sportscal_core.camera import PTZCamera
from sportscal_core.database import build_database
from sportscal_core.engine import render_edges
from sportscal_core.features import load_feature
from sportscal_core.fields import load_template
from sportscal_core.metrics import iou_part
from sportscal_core.pipeline import Calibrator
from sportscal_core.track import LOST, RELOCALISING, TRACKING, Tracker, TrackerConfig

SIZE = (1280, 720)
TEMPLATE = load_template("soccer")
RECT = (0.0, 0.0, TEMPLATE.length, TEMPLATE.width)
CENTER = np.array([51.0, -48.0, 17.5])


@pytest.fixture(scope="module")
def calibrator():
    db = build_database(load_feature("hog"), "worldcup", TEMPLATE, n=3000, seed=2,
                        progress=False)
    return Calibrator(db, db.load_feature(), TEMPLATE)


def operator_camera(i: int, center=CENTER, pan_deg: float = -15.0) -> PTZCamera:
    """A camera operator's smooth pan, tilt and zoom at 25 fps."""
    t = i / 25
    return PTZCamera(2600 + 600 * np.sin(0.3 * t), np.radians(pan_deg + 20 * np.sin(0.4 * t)),
                     np.radians(-11 + 1.5 * np.sin(0.7 * t)), center, SIZE)


def edges_of(cam: PTZCamera) -> np.ndarray:
    return render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)


def test_smooth_sequence_is_tracked_and_centre_converges(calibrator):
    tracker = Tracker(calibrator, TrackerConfig(center_frames=20))
    states, ious = [], []
    for i in range(40):
        cam = operator_camera(i)
        est = tracker.update(edges_of(cam))
        states.append(est.state)
        ious.append(iou_part(est.homography, cam.homography, SIZE, RECT))
    assert states[0] == RELOCALISING
    assert states[1:].count(TRACKING) >= 36
    assert np.mean(ious) > 0.98
    assert tracker.center is not None and np.linalg.norm(tracker.center - CENTER) < 1.0


def test_a_tracked_frame_counts_the_centre_sample_in_its_time(calibrator):
    """Keeping a confident frame for its camera's centre fit is part of that frame's
    ``timing_ms`` (``center_sample``, inside ``total``)."""
    tracker = Tracker(calibrator)
    for i in range(4):
        est = tracker.update(edges_of(operator_camera(i)))
    assert est.state == TRACKING and est.ok
    t = est.timing_ms
    assert t["center_sample"] > 0.0
    assert t["total"] == pytest.approx(t["observe"] + t["track"] + t["center_sample"])


def test_lost_stretch_then_recovery(calibrator):
    tracker = Tracker(calibrator)
    tracker.update(edges_of(operator_camera(0)))
    blank = np.zeros((720, 1280), np.uint8)
    for _ in range(3):
        est = tracker.update(blank)
        assert est.state == LOST and not est.ok and est.homography is None
    assert tracker.state == LOST
    cam = operator_camera(50)
    est = tracker.update(edges_of(cam))
    assert est.state == RELOCALISING and est.ok
    assert iou_part(est.homography, cam.homography, SIZE, RECT) > 0.95
    est = tracker.update(edges_of(operator_camera(51)))
    assert est.state == TRACKING


@pytest.mark.parametrize("hold, after", [(12, TRACKING), (0, RELOCALISING)])
def test_a_refused_frame_inside_a_shot_does_not_lose_the_camera(calibrator, hold, after):
    tracker = Tracker(calibrator, TrackerConfig(hold_frames=hold))
    for i in range(4):
        assert tracker.update(edges_of(operator_camera(i))).ok
    est = tracker.update(np.zeros((720, 1280), np.uint8))  # a graphics wipe, say
    assert not est.ok and est.state == LOST and tracker.state == LOST
    cam = operator_camera(5)
    est = tracker.update(edges_of(cam))
    assert est.ok and est.state == after
    assert iou_part(est.homography, cam.homography, SIZE, RECT) > 0.97


def test_a_tracked_pose_survives_clutter_that_refuses_a_single_frame(calibrator):
    """The far touchline lost against the boards and a long board edge below it: a single
    frame is refused (wrong lines?), the same frame inside a tracked shot is not."""
    from sportscal_core.trust import WRONG_LINES
    cams = [operator_camera(i) for i in range(5)]
    edges = edges_of(cams[-1])
    a, b = np.round(cams[-1].project(np.array([[0.0, TEMPLATE.width],
                                               [TEMPLATE.length, TEMPLATE.width]])))
    a, b = tuple(int(v) for v in a), tuple(int(v) for v in b)
    cv2.line(edges, a, b, 0, 16)                                    # far touchline gone
    shift = np.array([0, 45])                                       # a board edge below it
    p0, p1 = np.array(a) + shift, np.array(b) + shift
    at = [p0 + (x - p0[0]) / (p1[0] - p0[0]) * (p1 - p0) for x in (950, 1250)]
    cv2.line(edges, tuple(int(v) for v in at[0]), tuple(int(v) for v in at[1]), 255, 4)
    single = calibrator.calibrate(edges)
    assert not single.ok and single.reason == WRONG_LINES
    tracker = Tracker(calibrator)
    for cam in cams[:-1]:
        assert tracker.update(edges_of(cam)).ok
    est = tracker.update(edges)
    assert est.ok and est.state == TRACKING
    assert iou_part(est.homography, cams[-1].homography, SIZE, RECT) > 0.97


def cluttered(edges: np.ndarray, strokes: int, seed: int = 3) -> np.ndarray:
    """Edges with ``strokes`` short random strokes (players, shadows) drawn over them."""
    rng = np.random.default_rng(seed)
    out = edges.copy()
    for _ in range(strokes):
        p = rng.uniform((0, 0), SIZE)
        q = p + rng.normal(0, 25, 2)
        cv2.line(out, tuple(int(v) for v in p), tuple(int(v) for v in q), 255, 4)
    return out


@pytest.mark.parametrize("anchor, trusted", [(12, True), (0, False)])
def test_a_tracked_pose_is_trusted_on_less_confidence_in_an_anchored_shot(calibrator, anchor,
                                                                          trusted):
    """Clutter lowers a right pose's confidence below the single-frame threshold: refused on
    its own, trusted when tracked a frame after a confident pose (anchor_frames 12), not
    without the anchor."""
    from sportscal_core.trust import LOW_CONFIDENCE
    cams = [operator_camera(i) for i in range(5)]
    edges = cluttered(edges_of(cams[-1]), 80)
    single = calibrator.calibrate(edges)
    assert not single.ok and single.reason == LOW_CONFIDENCE
    tracker = Tracker(calibrator, TrackerConfig(anchor_frames=anchor))
    for cam in cams[:-1]:
        assert tracker.update(edges_of(cam)).ok
    est = tracker.update(edges)
    threshold = calibrator.trust.tracked_confidence_threshold
    assert est.ok == trusted
    if trusted:
        assert est.state == TRACKING and threshold <= est.confidence < 0.5
        assert iou_part(est.homography, cams[-1].homography, SIZE, RECT) > 0.97


def test_low_confidence_trust_needs_a_confident_pose_within_the_anchor(calibrator):
    """Cluttered frames in a row: trusted on low confidence for anchor_frames frames after
    the last confident one, then refused."""
    tracker = Tracker(calibrator, TrackerConfig(anchor_frames=3))
    for i in range(3):
        assert tracker.update(edges_of(operator_camera(i))).ok
    oks = [tracker.update(cluttered(edges_of(operator_camera(i)), 80, seed=i)).ok
           for i in range(3, 9)]
    assert oks[:3] == [True] * 3 and not any(oks[3:])


def test_cut_to_another_view_relocalises_in_the_same_frame(calibrator):
    tracker = Tracker(calibrator)
    for i in range(3):
        tracker.update(edges_of(operator_camera(i)))
    other = PTZCamera(2000.0, np.radians(25), np.radians(-12), [53.0, -42.0, 16.0], SIZE)
    est = tracker.update(edges_of(other))
    assert est.state == RELOCALISING and est.ok
    assert iou_part(est.homography, other.homography, SIZE, RECT) > 0.95


def test_calibrate_sequence_command(calibrator, tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    import cv2
    db_path = tmp_path / "db.npz"
    calibrator.database.save(db_path)
    for i in range(6):
        cv2.imwrite(str(tmp_path / f"f{i:02d}.png"), edges_of(operator_camera(i)))
    out = subprocess.run([sys.executable, "-m", "sportscal_core.cli", "calibrate", str(tmp_path),
                          "--edges", "--sequence", "--database", str(db_path)],
                         cwd=Path(__file__).resolve().parents[1], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    states = [json.loads(line)["state"] for line in out.stdout.splitlines()]
    assert states[0] == RELOCALISING and states[1:].count(TRACKING) >= 4


def test_fixed_centre_is_stored_and_restored(calibrator, tmp_path):
    path = tmp_path / "cam1_center.json"
    tracker = Tracker(calibrator, TrackerConfig(center_frames=5), center_file=path)
    for i in range(10):
        tracker.update(edges_of(operator_camera(i)))
    assert path.is_file() and tracker.center is not None
    restarted = Tracker(calibrator, center_file=path)
    np.testing.assert_allclose(restarted.center, tracker.center)
    assert np.linalg.norm(restarted.center - CENTER) < 1.5
    path.write_text("{broken")
    with pytest.raises(ValueError, match="cam1_center.json"):
        Tracker(calibrator, center_file=path)


def test_a_stored_centre_keeps_converging_and_is_stored_again(calibrator, tmp_path):
    """A centre from the file 1.3 m off (a coarse first estimate) is fitted again with the
    frames that come (every ``center_refit_frames``), the file follows, a restart reads it."""
    from sportscal_core.track import load_centers, save_centers
    path = tmp_path / "centers.json"
    start = CENTER + np.array([0.3, -1.2, 0.4])
    save_centers(path, [start])
    config = TrackerConfig(center_refit_frames=10)
    tracker = Tracker(calibrator, config, center_file=path)
    n = 2 * config.center_refit_frames + config.center_fit_lag_frames + 1
    for i in range(n):
        est = tracker.update(edges_of(operator_camera(i)))
        assert est.ok
    assert len(tracker.centers) == 1
    assert np.linalg.norm(tracker.center - CENTER) < 0.3 < np.linalg.norm(start - CENTER)
    np.testing.assert_allclose(est.camera.center, tracker.center)  # its frames use it
    np.testing.assert_allclose(load_centers(path)[0], tracker.center)
    np.testing.assert_allclose(Tracker(calibrator, center_file=path).center, tracker.center)


def test_cut_to_a_nearby_camera_keeps_its_own_centre(calibrator):
    """Two cameras 4 m apart: after the first one's centre is fixed, a cut to the second is
    not forced onto that centre (which fits such a frame almost as well, with pan and tilt
    about 1 deg off), and a cut back uses the fixed centre again."""
    other = CENTER + np.array([0.0, -3.6, -1.5])
    config = TrackerConfig(center_frames=10)
    cut = config.center_frames + config.center_fit_lag_frames + 2  # the centre is fixed by then
    tracker = Tracker(calibrator, config)
    for i in range(cut):
        tracker.update(edges_of(operator_camera(i)))
    assert len(tracker.centers) == 1
    back = 2 * cut  # the second camera's centre is fitted (not joined to the first) by then
    for i in range(cut, back):
        cam = operator_camera(i, other, pan_deg=15.0)
        est = tracker.update(edges_of(cam))
        assert est.ok and est.state == (RELOCALISING if i == cut else TRACKING)
        assert np.linalg.norm(est.camera.center - other) < 1.5
        assert np.abs(np.degrees([est.camera.pan - cam.pan, est.camera.tilt - cam.tilt])).max() \
            < 0.5
    assert len(tracker.centers) == 2 and np.linalg.norm(tracker.centers[1] - other) < 1.0
    est = tracker.update(edges_of(operator_camera(back)))
    assert est.state == RELOCALISING and est.ok
    np.testing.assert_allclose(est.camera.center, tracker.centers[0])


def test_calibrate_sequence_of_rgb_frames_times_the_detector(calibrator, tmp_path):
    """``--sequence`` on RGB frames: ``timing_ms`` has ``detect`` and ``total`` includes it."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    import cv2
    db_path = tmp_path / "db.npz"
    calibrator.database.save(db_path)
    for i in range(3):
        frame = np.zeros((SIZE[1], SIZE[0], 3), np.uint8)
        frame[:] = (40, 140, 50)  # grass green (BGR)
        frame[edges_of(operator_camera(i)) > 0] = (255, 255, 255)
        cv2.imwrite(str(tmp_path / f"f{i:02d}.png"), frame)
    out = subprocess.run([sys.executable, "-m", "sportscal_core.cli", "calibrate", str(tmp_path),
                          "--sequence", "--database", str(db_path)],
                         cwd=Path(__file__).resolve().parents[1], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    rows = [json.loads(line) for line in out.stdout.splitlines()]
    assert len(rows) == 3
    for r in rows:
        timing = r["timing_ms"]
        assert timing["detect"] > 0
        rest = sum(v for k, v in timing.items() if k not in ("detect", "total"))
        assert timing["total"] >= timing["detect"] + 0.9 * rest


def _recording_searches(calibrator):
    """A copy of ``calibrator`` with a fallback (a copy of itself) whose searches append
    their names to the returned list."""
    import copy
    cal = copy.copy(calibrator)
    cal.fallback = copy.copy(calibrator)
    ran = []

    def recorded(name, search):
        return lambda *args: (ran.append(name), search(*args))[1]
    cal._search = recorded("database", calibrator._search)
    cal.fallback._search = recorded("fallback", calibrator._search)
    cal._line_search = recorded("lines", calibrator._line_search)
    return cal, ran


def test_a_lost_stretch_takes_the_extra_searches_in_turn(calibrator):
    """Frames without the field (random strokes) fail relocalisation: the first searches the
    database and the fallback; then each frame the database and one more search in turn
    (line hypotheses, fallback); a hurried frame the database only, its turn taken by the
    next frame; a field found again is relocalised on the first frame."""
    cal, ran = _recording_searches(calibrator)
    tracker = Tracker(cal)
    blank = np.zeros((720, 1280), np.uint8)
    per_frame = []
    for i, hurry in enumerate([False, False, False, True, False, False]):
        before = len(ran)
        assert not tracker.update(cluttered(blank, 200, seed=i), hurry=hurry).ok
        per_frame.append(ran[before:])
    assert per_frame == [["database", "fallback"], ["database", "lines"],
                         ["database", "fallback"], ["database"], ["database", "lines"],
                         ["database", "fallback"]]
    cam = operator_camera(30)
    est = tracker.update(edges_of(cam), hurry=True)
    assert est.ok and est.state == RELOCALISING
    assert iou_part(est.homography, cam.homography, SIZE, RECT) > 0.95


def test_no_lost_frame_searches_more_than_three_times(calibrator, monkeypatch):
    """With a known centre as well (a camera tracked before a cut), the turns are: the free
    line hypotheses, the known centre's database and fallback, its line hypotheses, the free
    fallback; each frame also searches the main database freely."""
    import copy
    from sportscal_core.pipeline import Calibrator
    cal = copy.copy(calibrator)
    cal.fallback = copy.copy(calibrator)
    tracker = Tracker(cal, center=CENTER)
    for i in range(3):
        assert tracker.update(edges_of(operator_camera(i))).ok
    tracker.reset()
    calls = []
    relocalise = Calibrator.relocalise

    def recorded(self, edges, levels, searches=None):
        calls.append(("free" if self.mount is None else "centre", searches))
        return relocalise(self, edges, levels, searches)
    monkeypatch.setattr(Calibrator, "relocalise", recorded)
    blank = np.zeros((720, 1280), np.uint8)
    per_frame = []
    for i in range(6):
        before = len(calls)
        assert not tracker.update(cluttered(blank, 200, seed=i)).ok
        per_frame.append(calls[before:])
    db, fb, lines = "database", "fallback", "lines"
    assert per_frame == [[("free", (db, fb))],
                         [("free", (db, lines))],
                         [("free", (db,)), ("centre", (db, fb))],
                         [("free", (db,)), ("centre", (lines,))],
                         [("free", (db, fb))],
                         [("free", (db, lines))]]
    assert max(sum(len(s) for _, s in frame) for frame in per_frame) == 3


def test_the_tracked_confidence_threshold_follows_the_configured_one():
    from sportscal_core.trust import TrustRules
    assert TrustRules().tracked_confidence_threshold == pytest.approx(0.3)
    assert TrustRules(confidence_threshold=0.8).tracked_confidence_threshold == pytest.approx(0.48)


class _LooksElsewhere:
    """A candidate source proposing only one camera, far from every test view."""

    def propose(self, levels):
        from sportscal_core.camera import CameraBatch
        return CameraBatch.from_array(np.array([[3000.0, 1.0, -0.14, 0.0, 20.0, -30.0, 12.0]]),
                                      SIZE)


def _cut_back_to_a_known_camera(calibrator, search: bool):
    """(estimates of its first two frames, camera) of a shot after a cut whose free
    candidates all look elsewhere, in a stream that tracked a camera at the fixed centre
    ``CENTER`` before the cut."""
    import copy
    from dataclasses import replace
    cal = copy.copy(calibrator)
    cal.config = replace(cal.config, line_hypotheses="never")
    tracker = Tracker(cal, TrackerConfig(search_known_center=search), center=CENTER)
    for i in range(3):
        assert tracker.update(edges_of(operator_camera(i))).ok
    tracker.reset()
    cal.retrieval = _LooksElsewhere()
    cam = operator_camera(60)
    return [tracker.update(edges_of(cam)) for _ in range(2)], cam


def test_a_cut_back_to_a_known_camera_is_searched_at_its_centre(calibrator):
    """After a cut, a shot the free search misses is found by the search at the fixed
    centre of the camera trusted last, on its second frame (the first searches freely)."""
    (first, est), cam = _cut_back_to_a_known_camera(calibrator, search=True)
    assert not first.ok and first.state == LOST
    assert est.ok and est.state == RELOCALISING
    assert iou_part(est.homography, cam.homography, SIZE, RECT) > 0.95
    assert np.linalg.norm(est.camera.center - CENTER) < 1.0


def test_without_the_known_centre_search_that_shot_is_lost(calibrator):
    estimates, _ = _cut_back_to_a_known_camera(calibrator, search=False)
    assert [(e.ok, e.state) for e in estimates] == [(False, LOST)] * 2
