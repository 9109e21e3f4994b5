"""Candidate sources: straight lines found in edge images, exact camera hypotheses from two
line matches, and line hypotheses answering where database retrieval alone fails."""
import numpy as np
import pytest

from sportscal_core.bench.noise import noise_model
from sportscal_core.camera import PTZCamera
from sportscal_core.candidates import (CandidateSource, ImageLines, LineHypothesisSource,
                                       RetrievalSource, find_lines)
from sportscal_core.database import build_database
from sportscal_core.engine import render_edges
from sportscal_core.features import load_feature
from sportscal_core.fields import load_template
from sportscal_core.metrics import iou_part
from sportscal_core.pipeline import Calibrator, CalibratorConfig
from sportscal_core.prior import load_prior
from sportscal_core.refine import observe, visible_structure

SIZE = (1280, 720)
TEMPLATE = load_template("soccer")
RECT = (0.0, 0.0, TEMPLATE.length, TEMPLATE.width)
PRIOR = load_prior("worldcup").main


def near_mean_cameras(n: int, seed: int) -> list[PTZCamera]:
    """Prior cameras within about a metre of the prior's mean centre that see plenty of
    markings."""
    rng = np.random.default_rng(seed)
    cams = PRIOR.sample(40 * n, seed=seed,
                        center=lambda r, k: PRIOR.center_mean + r.normal(size=(k, 3)) * 0.7)
    out = [cams[i] for i in range(len(cams))
           if visible_structure(TEMPLATE, cams[i].homography, SIZE) >= 5]
    rng.shuffle(out)
    return out[:n]


def projected_lines(cam: PTZCamera, src: LineHypothesisSource, which) -> ImageLines:
    """The image lines (and segment ends) of template straight markings ``which``."""
    h = cam.homography
    lines, ends = [], []
    for p0, d in zip(src.p0[which, :2], src.d[which, :2]):
        a, b = (h @ np.r_[p, 1.0] for p in (p0 + 0.2 * d, p0 + 0.8 * d))
        line = np.cross(a, b)
        lines.append(line / np.hypot(*line[:2]))
        ends.append([a[:2] / a[2], b[:2] / b[2]])
    return ImageLines(np.array(lines), np.array(ends), np.arange(len(which), 0, -1.0))


def test_sources_share_one_protocol():
    db = build_database(load_feature("hog"), "worldcup", TEMPLATE, n=3, seed=2, progress=False)
    assert isinstance(RetrievalSource(db, db.load_feature(), 2), CandidateSource)
    assert isinstance(LineHypothesisSource(TEMPLATE, PRIOR), CandidateSource)


def test_two_exact_line_matches_give_the_camera():
    """Touchline, halfway line and a penalty-box side seen by a camera at the prior's mean
    centre: among the hypotheses is that camera (focal, pan, tilt, roll)."""
    src = LineHypothesisSource(TEMPLATE, PRIOR)
    cam = PTZCamera(2400.0, np.radians(8.0), np.radians(-11.0), src.centers[1], SIZE,
                    np.radians(0.1))
    cams = src.hypotheses(projected_lines(cam, src, [1, 4, 6]), SIZE)
    truth = np.array([cam.focal_length, cam.pan, cam.tilt, cam.roll])
    err = np.abs(cams[:, :4] - truth) / np.array([cam.focal_length, 1e-3, 1e-3, 1e-3])
    assert err.max(1).min() < 1e-6


def test_finds_the_straight_markings_through_clutter():
    """Edges with the measured real-detection noise (gaps, clutter, position noise): over
    several views, a good share of the lines found lie on template lines (harsh noise: about
    40 %; one view alone depends on where the noise falls)."""
    src = LineHypothesisSource(TEMPLATE, PRIOR)
    rng = np.random.default_rng(0)
    matched = found_n = 0
    for cam in near_mean_cameras(6, seed=5):
        edges = noise_model("harsh").render(cam.homography, TEMPLATE, SIZE, rng)
        found = find_lines(observe(edges), max_lines=10)
        assert np.all(np.abs(np.hypot(found.lines[:, 0], found.lines[:, 1]) - 1) < 1e-9)
        truth = projected_lines(cam, src, list(range(len(src.p0))))
        for line, ends in zip(found.lines, found.ends):
            angle = np.degrees(np.arccos(np.clip(np.abs(truth.lines[:, :2] @ line[:2]), 0, 1)))
            offset = np.abs(truth.lines[:, :2] @ ends.T + truth.lines[:, 2:]).max(1)
            matched += bool(((angle < 1.0) & (offset < 6.0)).any())
        found_n += len(found.lines)
    assert found_n >= 12 and matched >= 0.25 * found_n, (matched, found_n)


def test_line_hypotheses_answer_where_retrieval_alone_fails():
    """A 3-pose database retrieves nothing near these views: alone its best answer is wrong;
    with the line hypotheses (edges with the measured real-detection noise) it is right on
    several more (a third to two thirds of such frames, by where the noise falls), and no
    answer is trusted wrong."""
    tiny = build_database(load_feature("hog"), "worldcup", TEMPLATE, n=3, seed=2,
                          progress=False)
    alone = Calibrator(tiny, tiny.load_feature(), TEMPLATE,
                       CalibratorConfig(line_hypotheses="never"))
    lines = Calibrator(tiny, tiny.load_feature(), TEMPLATE)
    rng = np.random.default_rng(4)
    rows = []
    for cam in near_mean_cameras(12, seed=7):
        edges = noise_model("real").render(cam.homography, TEMPLATE, SIZE, rng)
        a, b = alone.calibrate(edges), lines.calibrate(edges)
        rows.append((iou_part(a.homography, cam.homography, SIZE, RECT), b.ok,
                     iou_part(b.homography, cam.homography, SIZE, RECT)))
    alone_right = sum(iou > 0.95 for iou, _, _ in rows)
    assert alone_right <= 2, rows
    assert sum(iou > 0.95 for _, _, iou in rows) >= max(4, alone_right + 3), rows
    assert sum(ok for _, ok, _ in rows) >= 3, rows
    assert all(iou > 0.9 for _, ok, iou in rows if ok), rows


def test_line_hypotheses_setting_is_checked():
    with pytest.raises(ValueError, match="line_hypotheses"):
        CalibratorConfig(line_hypotheses="sometimes")


def test_hypotheses_follow_the_frame_size():
    """The same view at half the size gives the same angles at half the focal length."""
    src = LineHypothesisSource(TEMPLATE, PRIOR)
    cam = PTZCamera(2400.0, np.radians(8.0), np.radians(-11.0), src.centers[1], SIZE,
                    np.radians(0.1))
    full = src.hypotheses(projected_lines(cam, src, [1, 4, 6]), SIZE)
    half = src.hypotheses(projected_lines(cam.scaled((640, 360)), src, [1, 4, 6]), (640, 360))
    assert len(full) == len(half) > 0
    np.testing.assert_allclose(half[:, 0], full[:, 0] / 2, rtol=1e-6)
    np.testing.assert_allclose(half[:, 1:], full[:, 1:], atol=1e-6)


def test_changed_settings_reach_the_sources():
    db = build_database(load_feature("hog"), "worldcup", TEMPLATE, n=20, seed=2,
                        progress=False)
    cal = Calibrator(db, db.load_feature(), TEMPLATE, CalibratorConfig(line_hypotheses="never"))
    edges = render_edges(db.camera_batch()[0].homography, TEMPLATE, SIZE, line_width_px=4)
    assert len(cal.candidates(edges, SIZE)) == 16 and cal.lines is None
    cal.config = CalibratorConfig(top_k=5)
    assert len(cal.candidates(edges, SIZE)) == 5 and cal.lines is not None
