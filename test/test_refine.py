"""LK refinement on truncated distance images: recovers known perturbations, is robust to
occlusion and clutter, and reports alignment quality honestly."""
import dataclasses

import cv2
import numba as nb
import numpy as np
import pytest

from sportscal_core.alignment_kernel import _bilinear_sobel, ptz_homographies
from sportscal_core.camera import BASE_TILT_LEVEL, PTZCamera, homographies
from sportscal_core.engine import render_edges
from sportscal_core.fields import available_sports, load_template
from sportscal_core.metrics import iou_part
from sportscal_core.prior import load_prior
from sportscal_core.refine import (FIELD_MAP_RESOLUTION_M, GRADIENT_SCALE, RELOCALISE_TIGHT_PX,
                                   RefineConfig, evaluate, observe, refine, template_model,
                                   visible_structure)

SIZE = (1280, 720)
TEMPLATE = load_template("soccer")
RECT = (0.0, 0.0, TEMPLATE.length, TEMPLATE.width)


def informative_cameras(n: int, seed: int) -> list[PTZCamera]:
    """Prior cameras whose view shows plenty of markings."""
    cams = load_prior("worldcup").sample(20 * n, seed=seed)
    out = []
    for i in range(len(cams)):
        e = render_edges(cams[i].homography, TEMPLATE, (320, 180))
        if (e > 128).sum() > 400:
            out.append(cams[i])
        if len(out) == n:
            break
    return out


def perturbed(cam: PTZCamera, rng: np.random.Generator, k: float = 0.5) -> PTZCamera:
    return PTZCamera(cam.focal_length * (1 + 0.05 * k * rng.normal()),
                     cam.pan + np.radians(k * rng.normal()),
                     cam.tilt + np.radians(0.5 * k * rng.normal()),
                     cam.center + np.array([1.0, 2.0, 0.5]) * k * rng.normal(size=3), SIZE)


@pytest.fixture(scope="module")
def cameras():
    return informative_cameras(12, seed=11)


def test_refinement_recovers_known_perturbations(cameras):
    rng = np.random.default_rng(0)
    before, after, camera_iou = [], [], []
    for cam in cameras:
        edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
        start = perturbed(cam, rng, k=0.7)
        a = refine(observe(edges), TEMPLATE, [start])
        before.append(iou_part(start.homography, cam.homography, SIZE, RECT))
        after.append(iou_part(a.homography, cam.homography, SIZE, RECT))
        camera_iou.append(iou_part(a.camera.homography, a.homography, SIZE, RECT))
    assert np.mean(after) > 0.96 > np.mean(before) + 0.03
    assert np.median(after) > 0.995
    # the physical camera and the polished homography agree
    assert np.median(camera_iou) > 0.995


def test_exact_start_stays_put_and_scores_perfect(cameras):
    ious = []
    for cam in cameras[:6]:
        edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
        a = refine(observe(edges), TEMPLATE, [cam])
        ious.append(iou_part(a.homography, cam.homography, SIZE, RECT))
        assert a.precision > 0.95 and a.recall > 0.8 and a.structure >= 3
        assert a.cost < 0.05
    # zoomed views leave image corners without markings: a little drift there is allowed
    assert np.mean(ious) > 0.996 and np.min(ious) > 0.985


def test_robust_to_occlusion_and_clutter(cameras):
    rng = np.random.default_rng(1)
    good = 0
    for cam in cameras[:8]:
        edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
        for _ in range(12):  # players and gaps: black blobs over the markings
            x, y = rng.integers(0, SIZE[0]), rng.integers(0, SIZE[1])
            edges[max(0, y - 40):y + 40, max(0, x - 15):x + 15] = 0
        for _ in range(6):   # clutter: ad-board-like bright strokes
            x, y = rng.integers(0, SIZE[0] - 200), rng.integers(0, SIZE[1] - 5)
            edges[y:y + 3, x:x + 200] = 255
        a = refine(observe(edges), TEMPLATE, [perturbed(cam, rng)])
        good += iou_part(a.homography, cam.homography, SIZE, RECT) > 0.95
    assert good >= 7  # of 8


def test_robust_cost_is_not_pulled_by_clutter_beside_the_markings():
    """A 12 px band of clutter 36 px beside every marking (ad-board edges, shadows): from
    the true camera, plain truncated least squares is pulled towards the bands; the robust
    cost with the relocalisation's tight pass stays on the markings."""
    cams = load_prior("worldcup").sample(200, seed=3)
    cams = [cams[i] for i in range(len(cams))
            if visible_structure(TEMPLATE, cams[i].homography, SIZE) >= 6][:10]
    plain = RefineConfig(robust_scale=1e3)
    robust = RefineConfig(tight_truncation_px=RELOCALISE_TIGHT_PX)
    rows = []
    for cam in cams:
        edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
        band = cv2.warpAffine(cv2.dilate(edges, np.ones((12, 12), np.uint8)),
                              np.float32([[1, 0, 0], [0, 1, -36]]), SIZE)
        levels = observe(np.maximum(edges, band))
        rows.append([iou_part(refine(levels, TEMPLATE, [cam], c).homography, cam.homography,
                              SIZE, RECT) for c in (plain, robust)])
    r = np.array(rows)
    assert r[:, 1].mean() > 0.975 and r[:, 1].mean() > r[:, 0].mean() + 0.005, r
    worst = np.argmin(r[:, 0])
    assert r[worst, 0] < 0.92 and r[worst, 1] > r[worst, 0] + 0.05, r


def test_multi_start_keeps_the_best_candidate(cameras):
    cam = cameras[1]
    edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
    wrong = PTZCamera(cam.focal_length, cam.pan + np.radians(25), cam.tilt, cam.center, SIZE)
    levels = observe(edges)
    a = refine(levels, TEMPLATE, [wrong, perturbed(cam, np.random.default_rng(2), 0.3)])
    assert iou_part(a.homography, cam.homography, SIZE, RECT) > 0.99
    costs = evaluate(levels, TEMPLATE, np.stack([wrong.homography, cam.homography]))
    assert costs[1] < 0.1 < costs[0]


def test_wrong_pose_scores_low_quality(cameras):
    cam = cameras[2]
    edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4)
    far = PTZCamera(cam.focal_length, cam.pan + np.radians(40), cam.tilt - np.radians(5),
                    cam.center, SIZE)
    a = refine(observe(edges), TEMPLATE, [far], RefineConfig(
        schedule=((0, 1, 1, False), (1, 1, 1, True)), polish_iterations=0))
    assert a.precision < 0.5 or a.recall < 0.5


def test_blank_and_bad_edge_images():
    levels = observe(np.zeros((720, 1280), np.uint8))
    cam = PTZCamera(3000.0, 0.0, np.radians(-10), [52, -45, 17], SIZE)
    a = refine(levels, TEMPLATE, [cam])
    assert a.recall == 0 and a.precision == 0 and a.cost >= 0.9
    for bad in (np.zeros((0, 0), np.uint8), np.zeros((10, 10), np.float32),
                np.zeros((10, 10, 3), np.uint8)):
        with pytest.raises(ValueError):
            observe(bad)
    with pytest.raises(ValueError):
        refine(levels, TEMPLATE, [])


def test_compiled_camera_homographies_match_the_camera_model():
    rng = np.random.default_rng(3)
    n = 32
    f = rng.uniform(800, 6000, n)
    pan, tilt, roll = rng.uniform(-0.8, 0.8, n), rng.uniform(-0.5, 0.1, n), rng.normal(0, .02, n)
    center = rng.normal([52, -40, 15], 10, (n, 3))
    ref = np.diag([0.25, 0.25, 1.0]) @ homographies(f, pan, tilt, roll, center, SIZE)
    params = np.column_stack([np.log(f), pan, tilt, roll])
    fixed = ptz_homographies(params, center, 640.0, 360.0, 0.25, BASE_TILT_LEVEL)
    free = ptz_homographies(np.column_stack([params, center]), np.zeros((0, 3)), 640.0, 360.0,
                            0.25, BASE_TILT_LEVEL)
    np.testing.assert_allclose(fixed, ref, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(free, ref, rtol=1e-12, atol=1e-9)


def test_degenerate_homographies_explain_nothing(cameras):
    cam = cameras[0]
    levels = observe(render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=4))
    bad = np.stack([cam.homography, np.zeros((3, 3)), np.full((3, 3), np.nan)])
    costs = evaluate(levels, TEMPLATE, bad)
    assert costs[0] < 0.05
    np.testing.assert_array_equal(costs[1:], 1.0)


def _area(h: np.ndarray) -> float:
    return abs(np.linalg.det(h)) / np.linalg.norm(h) ** 3


def test_polish_stays_a_view_of_the_camera(cameras):
    """The free homography polish may only correct the camera: allowed no change of area
    scale, the output is the camera's own homography; on a zoomed view of one line (where it
    could fold the view onto the line, a singular H) it stays within the default bound."""
    cam = cameras[0]
    levels = observe(render_edges(perturbed(cam, np.random.default_rng(4)).homography,
                                  TEMPLATE, SIZE, line_width_px=4))
    a = refine(levels, TEMPLATE, [cam], RefineConfig(polish_max_area_change=1.0))
    h, hc = a.homography, a.camera.homography
    np.testing.assert_allclose(h / h[2, 2], hc / hc[2, 2], rtol=1e-9, atol=1e-9)
    one_line = np.zeros((720, 1280), np.uint8)
    cv2.line(one_line, (0, 400), (1279, 380), 255, 4)
    zoomed = PTZCamera(6000.0, np.radians(-14.7), np.radians(-17.2), [51.9, -45.1, 16.8], SIZE)
    a = refine(observe(one_line), TEMPLATE, [zoomed])
    ratio = _area(a.homography) / _area(a.camera.homography)
    limit = RefineConfig().polish_max_area_change
    assert 1 / limit <= ratio <= limit


def test_a_pose_matched_to_the_wrong_lines_is_contradicted():
    """A long marking in view with nothing observed on it is allowed (a net hides one), so is
    a long observed line no marking explains (clutter); both at once mean the lines were
    matched to the wrong ones."""
    t = load_template("volleyball")
    cam = PTZCamera(1700.0, np.radians(-10.0), np.radians(-22.0), np.array([9.0, -12.0, 7.0]),
                    SIZE)
    h = cam.homography
    attack = dataclasses.replace(t, polylines=(t.polylines[5],),  # the x = 6 m attack line
                                 line_widths=t.line_widths[5:6])
    assert np.allclose(attack.polylines[0][:, 0], 6.0)
    full = render_edges(h, t, SIZE, line_width_px=4)
    hidden = full.copy()
    hidden[render_edges(h, attack, SIZE, line_width_px=12) > 0] = 0
    moved = np.maximum(hidden, render_edges(h @ [[1, 0, 1.5], [0, 1, 0], [0, 0, 1]], attack,
                                            SIZE, line_width_px=4))
    for edges, missing, contradicted in ((full, False, False), (hidden, True, False),
                                         (moved, True, True)):
        a = refine(observe(edges), t, [cam])
        assert iou_part(a.homography, h, SIZE, (0.0, 0.0, t.length, t.width)) > 0.99
        assert (a.missing_line_px >= 150) == missing, a.missing_line_px
        assert a.contradicted == contradicted, (a.missing_line_px, a.unexplained_px)
    assert a.unexplained_px >= 200


@pytest.mark.parametrize("sport", available_sports())
def test_template_gradient_computed_where_sampled_is_opencvs_sobel(sport):
    """The kernels compute the template distance map's gradient where they sample it (the
    map keeps no gradient channels): bilinear in OpenCV's 3x3 Sobel, borders included
    (bit-equal on the development machine, whose OpenCV fuses the multiply-adds)."""
    dist = template_model(load_template(sport)).distance
    side = np.float32(GRADIENT_SCALE / FIELD_MAP_RESOLUTION_M)
    got = _sampled_between_pixels(dist, side)  # at the middle of every 2 x 2 block
    for k, (dx, dy) in ((1, (1, 0)), (2, (0, 1))):
        g = cv2.Sobel(dist, cv2.CV_32F, dx, dy, ksize=3, scale=float(side)).astype(np.float64)
        want = 0.25 * g[:-1, :-1] + 0.25 * g[:-1, 1:] + 0.25 * g[1:, :-1] + 0.25 * g[1:, 1:]
        np.testing.assert_allclose(got[..., k], want, rtol=0, atol=1e-6)
    d = dist.astype(np.float64)
    np.testing.assert_array_equal(got[..., 0], 0.25 * d[:-1, :-1] + 0.25 * d[:-1, 1:]
                                  + 0.25 * d[1:, :-1] + 0.25 * d[1:, 1:])


@nb.njit
def _sampled_between_pixels(dist, side):
    out = np.empty((dist.shape[0] - 1, dist.shape[1] - 1, 3))
    for y in range(out.shape[0]):
        for x in range(out.shape[1]):
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = _bilinear_sobel(dist, x + 0.5, y + 0.5,
                                                                       side)
    return out
