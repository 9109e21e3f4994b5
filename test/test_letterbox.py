"""Frames of another aspect ratio than the database's are calibrated inside black bars."""
from __future__ import annotations

import numpy as np
import pytest

from sportscal_core.camera import PTZCamera
from sportscal_core.database import build_database
from sportscal_core.engine import render_edges
from sportscal_core.features import load_feature
from sportscal_core.fields import load_template
from sportscal_core.letterbox import Letterbox
from sportscal_core.metrics import iou_part
from sportscal_core.pipeline import Calibrator
from sportscal_core.track import Tracker

T = load_template("soccer")
RECT = (0.0, 0.0, T.length, T.width)


@pytest.fixture(scope="module")
def calibrator():
    db = build_database(load_feature("hog"), "worldcup", T, n=3000, seed=1, progress=False)
    return Calibrator(db, db.load_feature(), T)


def test_bars_are_symmetric_and_whole():
    assert Letterbox.fit((1280, 720), 16 / 9) is None
    box = Letterbox.fit((1280, 574), 16 / 9)
    assert box.padded == (1280, 720) and box.offset == (0, 73)
    box = Letterbox.fit((500, 313), 16 / 9)
    assert box.padded[1] == 313 and (box.padded[0] - 500) % 2 == 0
    assert abs(box.padded[0] / 313 - 16 / 9) < 0.01 * 16 / 9


@pytest.mark.parametrize("size", [(1280, 574), (1920, 800), (500, 313)])
def test_other_aspect_is_calibrated_in_its_own_pixels(calibrator, size):
    w, h = size
    cam = PTZCamera(2600.0 * w / 1280, np.radians(-10.0), np.radians(-11.0),
                    np.array([52.4, -45.0, 17.0]), size)
    edges = render_edges(cam.homography, T, size, line_width_px=4 * w / 1280)
    for est in (calibrator.calibrate(edges), Tracker(calibrator).update(edges)):
        assert est.ok, est.reason
        assert iou_part(est.homography, cam.homography, size, RECT) > 0.97
        assert est.camera.image_size == size
        assert iou_part(est.camera.homography, cam.homography, size, RECT) > 0.97


def test_no_edge_image_is_still_refused(calibrator):
    for bad in (np.zeros((20, 30), np.uint8), np.zeros((720, 1280), np.float32),
                np.zeros((10, 9000), np.uint8), np.zeros((720, 960), np.uint8)):  # 4:3
        with pytest.raises(ValueError):
            calibrator.calibrate(bad)
