"""Several camera positions in one database, a known mount, and cuts between cameras."""
import numpy as np
import pytest

from sportscal_core.camera import PTZCamera
from sportscal_core.database import build_database
from sportscal_core.engine import render_edges
from sportscal_core.features import load_feature
from sportscal_core.fields import load_template
from sportscal_core.metrics import iou_part
from sportscal_core.mount import Mount
from sportscal_core.pipeline import Calibrator
from sportscal_core.prior import load_prior
from sportscal_core.track import RELOCALISING, TRACKING, Tracker, TrackerConfig

SIZE = (1280, 720)
TEMPLATE = load_template("soccer")
RECT = (0.0, 0.0, TEMPLATE.length, TEMPLATE.width)
PRIOR = load_prior("soccer")


@pytest.fixture(scope="module")
def database():
    return build_database(load_feature("hog"), PRIOR, TEMPLATE, n=12000, seed=3,
                          progress=False)


@pytest.fixture(scope="module")
def calibrator(database):
    return Calibrator(database, database.load_feature(), TEMPLATE)


def edges_of(cam: PTZCamera) -> np.ndarray:
    return render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)


def aimed_camera(center, target, focal: float) -> PTZCamera:
    """A level camera at ``center`` (m) looking at the ground point ``target`` (m)."""
    d = np.asarray(target, float) - np.asarray(center[:2], float)
    return PTZCamera(focal, float(np.arctan2(d[0], d[1])),
                     float(-np.arctan2(center[2], np.hypot(*d))), np.asarray(center, float),
                     SIZE)


BEHIND_GOAL = np.array([-33.0, 31.5, 14.5])  # 3.7 m from the position's mean
MAIN = np.array([51.0, -43.0, 16.0])


def test_behind_goal_frames_are_calibrated_and_placed_behind_the_goal(calibrator):
    """Six views of a camera behind the left goal, 3.7 m from the position's mean: most are
    right, trusted and placed behind the goal (``bench synthetic --position behind_goal``
    on 120 views: 83 % right). At most one is trusted wrong: a zoomed view of the penalty
    area from behind the goal fits a camera some metres off almost as well (the bench: 1.7 %
    of views trusted with IoU_part < 80 %), a known failure (issue 16's note)."""
    results = []
    for target, focal in (((14.0, 30.0), 2600.0), ((10.0, 40.0), 3200.0),
                          ((20.0, 25.0), 2000.0), ((16.0, 34.0), 1800.0),
                          ((30.0, 40.0), 2400.0), ((8.0, 28.0), 2200.0)):
        cam = aimed_camera(BEHIND_GOAL, target, focal)
        est = calibrator.calibrate(edges_of(cam))
        results.append((est.ok, iou_part(est.homography, cam.homography, SIZE, RECT),
                        est.position, np.linalg.norm(est.camera.center - BEHIND_GOAL)))
    good = [ok and iou > 0.95 and where == "behind_goal" and err < 5.0
            for ok, iou, where, err in results]
    assert sum(good) >= 4, results
    assert sum(ok and iou < 0.9 for ok, iou, _, _ in results) <= 1, results


def test_a_known_mount_fixes_the_centre_from_the_first_frame(database):
    """A robot head where no prior position is (a low corner camera): with its mount the
    first frame is right and placed within the mount's tolerance."""
    head = np.array([-6.0, -9.0, 7.0])
    mount = Mount(head + [0.4, -0.3, 0.2], tolerance_m=0.5, name="corner_head")
    cal = Calibrator(database, database.load_feature(), TEMPLATE, mount=mount)
    for target, focal in (((14.0, 20.0), 1800.0), ((8.0, 12.0), 1500.0)):
        cam = aimed_camera(head, target, focal)
        est = cal.calibrate(edges_of(cam))
        assert est.ok and est.position == "corner_head"
        assert iou_part(est.homography, cam.homography, SIZE, RECT) > 0.95
        assert np.linalg.norm(est.camera.center - mount.center) <= 0.5 + 1e-9
        pan_err = np.degrees(np.angle(np.exp(1j * (est.camera.pan - cam.pan))))
        assert abs(pan_err) < 1.5


def test_a_mount_on_the_far_side_gets_the_half_turned_pose(database):
    """The reverse angle looks like the main camera of the half-turned field: the mount says
    which side the camera is on."""
    reverse = np.array([53.0, 113.0, 16.0])  # 45 m behind the far touchline
    cam = aimed_camera(reverse, (60.0, 30.0), 2800.0)
    free = Calibrator(database, database.load_feature(), TEMPLATE).calibrate(edges_of(cam))
    assert free.ok and free.camera.center[1] < 0  # held as its twin on the main side
    mounted = Calibrator(database, database.load_feature(), TEMPLATE,
                         mount=Mount(reverse, 0.5)).calibrate(edges_of(cam))
    assert mounted.ok and np.linalg.norm(mounted.camera.center - reverse) <= 0.5 + 1e-9
    assert iou_part(mounted.homography, cam.homography, SIZE, RECT) > 0.95


def test_a_cut_between_two_cameras_of_one_feed_keeps_both_centres(calibrator):
    def main(i):
        t = i / 25
        return aimed_camera(MAIN, (52.0 + 20 * np.sin(0.4 * t), 34.0 + 8 * np.sin(0.3 * t)),
                            2600 + 400 * np.sin(0.5 * t))

    def behind(i):
        t = i / 25
        return aimed_camera(BEHIND_GOAL, (14.0 + 6 * np.sin(0.5 * t), 34 + 6 * np.sin(0.3 * t)),
                            2600 + 300 * np.sin(0.4 * t))

    tracker = Tracker(calibrator, TrackerConfig(center_frames=12))
    shots = [(main, range(0, 16)), (behind, range(16, 32)), (main, range(32, 40))]
    states = {}
    for camera, frames in shots:
        for i in frames:
            est = tracker.update(edges_of(camera(i)))
            states[i] = (est.ok, est.state, est.position)
    assert len(tracker.centers) == 2, states
    errs = sorted(min(np.linalg.norm(c - truth) for c in tracker.centers)
                  for truth in (MAIN, BEHIND_GOAL))
    assert errs[-1] < 2.0, errs
    assert states[16][:2] == (True, RELOCALISING) and states[32][:2] == (True, RELOCALISING)
    assert all(states[i][0] for i in range(40))
    assert sum(states[i][1] == TRACKING for i in range(40)) >= 36
    assert {states[i][2] for i in range(16, 32)} == {"behind_goal"}


def test_a_club_courts_back_fence_camera_is_calibrated_and_placed_there():
    """Tennis's ``club_end`` position: the wide-angle stream camera on a club court's back
    fence, 4-7 m behind the baseline and 3-5 m up (the dev set's club clay clip), which the
    broadcast end camera 16-24 m back does not hold. Its views are right, trusted and
    placed at ``club_end``."""
    template = load_template("tennis")
    prior = load_prior("tennis")
    db = build_database(load_feature("hog"), prior, template, n=6000, seed=5, progress=False)
    cal = Calibrator(db, db.load_feature(), template)
    rect = (0.0, 0.0, template.length, template.width)
    results = []
    for center, target, focal in (((-6.8, 5.7, 3.4), (12.0, 5.5), 760.0),
                                  ((-4.5, 4.0, 5.0), (10.0, 6.0), 650.0),
                                  ((-7.0, 7.0, 4.0), (13.0, 5.0), 900.0)):
        cam = aimed_camera(center, target, focal)
        est = cal.calibrate(render_edges(cam.homography, template, SIZE, line_width_px=4))
        results.append((est.ok, round(iou_part(est.homography, cam.homography, SIZE, rect), 3),
                        est.position))
    assert all(ok and iou > 0.95 and where == "club_end" for ok, iou, where in results), \
        results
