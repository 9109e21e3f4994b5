"""The classical detector on playing surfaces of any colour and under broadcast graphics.

Synthetic frames painted here (independent of sportscal_core.synth): a tennis court seen by
the tennis prior's end camera, the court one colour (clay, purple, blue, grass) and its
surround another, white 5 cm lines, a textured crowd above; and a soccer frame with a score
bug and a semi-transparent watermark over the grass.
"""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from sportscal_core.camera import PTZCamera
from sportscal_core.detect import ClassicalDetector
from sportscal_core.detect.surface_colours import fit_surface_colours
from sportscal_core.engine import render_edges, render_surface_mask
from sportscal_core.fields import load_template

SIZE = (1280, 720)
TOL_PX = 3.0

# court BGR, surround BGR (None: the court colour all round)
SURFACES = {
    "clay": ((60, 95, 190), None),
    "purple court on green": ((120, 50, 95), (70, 135, 60)),
    "blue court on green": ((150, 85, 40), (80, 140, 70)),
    "grass": ((60, 150, 80), None),
}


def _crowd(rng: np.random.Generator) -> np.ndarray:
    blocks = rng.integers(0, 256, (SIZE[1] // 6, SIZE[0] // 6, 3)).astype(np.float32)
    return cv2.resize(blocks, SIZE, interpolation=cv2.INTER_NEAREST)


def tennis_frame(court_bgr, surround_bgr, seed: int = 0, paint_bgr=(235, 238, 240)):
    """(BGR frame, true marking mask, surface mask) of the tennis prior's mean end camera,
    the lines painted ``paint_bgr`` (default white)."""
    rng = np.random.default_rng(seed)
    t = load_template("tennis")
    cam = PTZCamera(2200.0, np.radians(90.0), np.radians(-24.0), np.array([-18.0, 5.485, 12.0]),
                    SIZE)
    h = cam.homography
    surface = render_surface_mask(h, t, SIZE) >= 128
    court = np.zeros(SIZE[::-1], np.uint8)
    corners = np.c_[t.rectangle, np.ones(4)] @ h.T
    cv2.fillPoly(court, [np.round(corners[:, :2] / corners[:, 2:]).astype(np.int32)], 255)
    img = _crowd(rng)
    img[surface] = surround_bgr or court_bgr
    img[court > 0] = court_bgr
    img += rng.normal(0, 3, img.shape)
    paint = render_edges(h, t, SIZE, physical_width=True)
    alpha = paint.astype(np.float32)[..., None] / 255.0
    img = img * (1 - alpha) + np.float32(paint_bgr) * alpha
    return np.clip(img, 0, 255).astype(np.uint8), paint, surface


def scores(edges: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(precision, recall) of detected marking pixels within 3 px of the true ones."""
    det, tru = edges >= 128, truth >= 128
    d_true = cv2.distanceTransform((~tru).view(np.uint8), cv2.DIST_L2, 3)
    d_det = cv2.distanceTransform((~det).view(np.uint8), cv2.DIST_L2, 3)
    precision = float((d_true[det] <= TOL_PX).mean()) if det.any() else 0.0
    return precision, float((d_det[tru] <= TOL_PX).mean())


@pytest.mark.parametrize("name", SURFACES)
def test_markings_found_on_any_surface_colour(name):
    court, surround = SURFACES[name]
    img, truth, _ = tennis_frame(court, surround)
    p, r = scores(ClassicalDetector().detect(img).edges, truth)
    assert p >= 0.9 and r >= 0.8, f"{name}: precision {p:.2f} recall {r:.2f}"


# light surface BGR, line paint BGR: markings darker than the surface
DARK_LINES = {"red lines on white ice": ((232, 235, 236), (45, 40, 190)),
              "blue lines on white ice": ((232, 235, 236), (150, 60, 20)),
              "navy lines on light wood": ((125, 175, 215), (75, 45, 35))}


@pytest.mark.parametrize("name", DARK_LINES)
def test_the_indoor_detector_finds_markings_darker_than_the_surface(name):
    """Coloured lines on white ice and dark lines on a light wooden floor are narrow and
    darker than the surface: ``classical-indoor`` finds them, the white-line detector not."""
    from sportscal_core.detect import load_detector
    surface, paint = DARK_LINES[name]
    img, truth, _ = tennis_frame(surface, None, paint_bgr=paint)
    p, r = scores(load_detector("classical-indoor").detect(img).edges, truth)
    assert p >= 0.9 and r >= 0.8, f"{name}: precision {p:.2f} recall {r:.2f}"
    _, r_white = scores(ClassicalDetector().detect(img).edges, truth)
    assert r_white < 0.2, f"{name}: the white-line detector's recall {r_white:.2f}"


@pytest.mark.parametrize("name", ["clay", "grass"])
def test_the_indoor_detector_keeps_to_white_lines_on_darker_surfaces(name):
    from sportscal_core.detect import load_detector
    img, _, _ = tennis_frame(*SURFACES[name])
    np.testing.assert_array_equal(load_detector("classical-indoor").detect(img).edges,
                                  ClassicalDetector().detect(img).edges)


def test_surface_colours_are_the_frames_own():
    """A purple court with a green surround: both are surface colours; the surface found is
    the court and its surround, not the crowd."""
    img, _, surface = tennis_frame(*SURFACES["purple court on green"])
    small = cv2.resize(img, (320, 180), interpolation=cv2.INTER_AREA)
    colours = fit_surface_colours(cv2.cvtColor(small, cv2.COLOR_BGR2LAB))
    assert colours is not None and len(colours.centres) >= 2
    member = colours.member(cv2.cvtColor(img, cv2.COLOR_BGR2LAB))
    purple = cv2.cvtColor(np.uint8([[SURFACES["purple court on green"][0]]]), cv2.COLOR_BGR2LAB)
    green = cv2.cvtColor(np.uint8([[SURFACES["purple court on green"][1]]]), cv2.COLOR_BGR2LAB)
    assert colours.member(purple)[0, 0] == 255 and colours.member(green)[0, 0] == 255
    assert (member[surface] > 0).mean() > 0.9
    found = ClassicalDetector().detect(img).surface >= 128
    assert (found & surface).sum() / (found | surface).sum() > 0.9


def test_no_surface_colour_without_a_surface():
    rng = np.random.default_rng(3)
    crowd = np.clip(_crowd(rng), 0, 255).astype(np.uint8)
    lab = cv2.cvtColor(cv2.resize(crowd, (320, 180)), cv2.COLOR_BGR2LAB)
    assert fit_surface_colours(lab) is None
    assert not ClassicalDetector().detect(crowd).edges.any()


def soccer_frame_with_graphics(seed: int = 0):
    """(frame, true marking mask, score-bug box): a main-camera soccer view with a score bug
    (dark box, white text and border) over the grass."""
    rng = np.random.default_rng(seed)
    t = load_template("soccer")
    cam = PTZCamera(2600.0, np.radians(-12.0), np.radians(-12.0), np.array([52.4, -45.0, 17.0]),
                    SIZE)
    h = cam.homography
    surface = render_surface_mask(h, t, SIZE) >= 128
    img = _crowd(rng)
    stripes = 1 + 0.1 * np.sign(np.sin(np.arange(SIZE[0]) / 40.0))[None, :, None]
    grass = np.float32([55, 135, 75]) * stripes + rng.normal(0, 3, img.shape)
    img = np.where(surface[..., None], grass, img)
    paint = render_edges(h, t, SIZE, physical_width=True)
    alpha = paint.astype(np.float32)[..., None] / 255.0
    img = img * (1 - alpha) + np.float32([235, 238, 240]) * alpha
    bug = (60, 600, 420, 660)  # x0, y0, x1, y1: over the grass, bottom left
    cv2.rectangle(img, bug[:2], bug[2:], (70, 30, 20), -1)
    cv2.rectangle(img, bug[:2], bug[2:], (240, 240, 240), 2)
    cv2.putText(img, "ARS 2 - 1 CHE  67:12", (bug[0] + 10, bug[1] + 42),
                cv2.FONT_HERSHEY_SIMPLEX, 0.9, (245, 245, 245), 2)
    return np.clip(img, 0, 255).astype(np.uint8), paint, bug


def test_a_score_bug_yields_no_marking():
    img, truth, (x0, y0, x1, y1) = soccer_frame_with_graphics()
    edges = ClassicalDetector().detect(img).edges
    box = edges[y0 - 3:y1 + 3, x0 - 3:x1 + 3]
    near_line = cv2.dilate(truth, np.ones((9, 9), np.uint8))[y0 - 3:y1 + 3, x0 - 3:x1 + 3]
    assert not (box[near_line < 128] >= 128).any()
    p, r = scores(edges, truth)
    assert p >= 0.9 and r >= 0.8, f"precision {p:.2f} recall {r:.2f}"


@pytest.mark.parametrize("font", [cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX])
def test_a_watermark_over_the_grass_yields_no_marking(font):
    """A broadcaster's caption written straight over the pitch (white lettering, no box), as
    the Japan qualifier dev clip's watermark on its steep shots: no marking on it."""
    img, truth, _ = soccer_frame_with_graphics()
    text = "2022 FIFA QUALIFIER  LIVE 0:19"
    (w, h), _ = cv2.getTextSize(text, font, 1.1, 2)
    x0, y0 = 1230 - w, 330
    assert (render_surface_mask(PTZCamera(2600.0, np.radians(-12.0), np.radians(-12.0),
                                          np.array([52.4, -45.0, 17.0]), SIZE).homography,
                                load_template("soccer"), SIZE)[y0 - h:y0, x0:x0 + w] >= 128).all()
    cv2.putText(img, text, (x0, y0), font, 1.1, (240, 240, 240), 2)
    edges = ClassicalDetector().detect(img).edges
    near_line = cv2.dilate(truth, np.ones((9, 9), np.uint8))
    box = (slice(y0 - h - 4, y0 + 8), slice(x0 - 4, x0 + w + 4))
    assert not ((edges[box] >= 128) & (near_line[box] < 128)).any()
    p, r = scores(edges, truth)
    assert p >= 0.9 and r >= 0.8, f"precision {p:.2f} recall {r:.2f}"
