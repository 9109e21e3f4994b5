"""Tests of sportscal_core.engine: edge rendering, clipping, surface masks, distance images."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from sportscal_core import engine
from sportscal_core.bench.render import sample_broadcast_homographies
from sportscal_core.camera import homographies
from sportscal_core.fields import FieldTemplate, load_template

SIZE = (320, 180)
W, H_ = SIZE


def _template(polylines, surface=None, widths=0.12, sport="test"):
    polylines = tuple(np.asarray(p, dtype=np.float64) for p in polylines)
    if surface is None:
        surface = np.array([[0, 0], [105, 0], [105, 68], [0, 68]], dtype=np.float64)
    widths = np.full(len(polylines), float(widths))
    return FieldTemplate(sport, 105.0, 68.0, polylines, widths, np.asarray(surface, float))


RECT = np.array([[0, 0], [10, 0], [10, 5], [0, 5], [0, 0]], dtype=np.float64)
# camera looking straight down: 20 px per metre, field origin at the centre of pixel (20, 20).
# Expected pixels below are OpenCV indices (centres at integers); render_edges takes continuous
# coordinates (pixel i covers [i, i+1)), hence the +0.5.
H_DOWN_IDX = np.array([[20.0, 0, 20], [0, 20.0, 20], [0, 0, 1]])
H_DOWN = np.linalg.inv(engine.TO_PIXEL_INDEX) @ H_DOWN_IDX


def _idx(h):
    """A continuous-coordinate homography in OpenCV pixel-index coordinates."""
    return engine.TO_PIXEL_INDEX @ h


@pytest.fixture(scope="module")
def soccer():
    return load_template("soccer")


def _dist_to_rect_outline(u, v):
    """Distance (px) of pixel centres to the outline of the rectangle [20, 220] x [20, 120]."""
    inside_x = np.clip(u, 20, 220)
    inside_y = np.clip(v, 20, 120)
    d_top = np.hypot(u - inside_x, v - 20)
    d_bot = np.hypot(u - inside_x, v - 120)
    d_left = np.hypot(u - 20, v - inside_y)
    d_right = np.hypot(u - 220, v - inside_y)
    return np.minimum.reduce([d_top, d_bot, d_left, d_right])


def _ground_camera(C=(52.4, -45.2, 16.8), pan_deg=0.0, tilt_deg=-10.0, f=800.0, size=SIZE):
    return homographies(f, np.deg2rad(pan_deg), np.deg2rad(tilt_deg), 0.0, np.array(C, dtype=float), size)


def _reference_pixels(H, a, b, size, n=200_000):
    """Pixels hit by densely sampled points of field segment a-b that lie in front (w > 0)."""
    t = np.linspace(0, 1, n)[:, None]
    X = (1 - t) * np.asarray(a, float) + t * np.asarray(b, float)
    p = np.c_[X, np.ones(n)] @ _idx(H).T
    front = p[:, 2] > 1e-9
    uv = p[front, :2] / p[front, 2:]
    px = np.rint(uv).astype(np.int64)
    ok = (px[:, 0] >= 0) & (px[:, 0] < size[0]) & (px[:, 1] >= 0) & (px[:, 1] < size[1])
    ref = np.zeros(size[::-1], dtype=np.uint8)
    ref[px[ok, 1], px[ok, 0]] = 255
    return ref


def _dilate(img, r=1):
    return cv2.dilate((img > 0).astype(np.uint8), np.ones((2 * r + 1, 2 * r + 1), np.uint8)) > 0


# ---------------------------------------------------------------------------------- edges


def test_straight_down_rectangle_at_expected_pixels():
    T = _template([RECT])
    img = engine.render_edges(H_DOWN, T, SIZE)
    assert img.shape == (H_, W) and img.dtype == np.uint8
    v, u = np.mgrid[0:H_, 0:W]
    d = _dist_to_rect_outline(u, v)
    # every lit pixel is within 1 px of the analytic outline, nothing lit elsewhere
    assert np.all(img[d > 1.5] == 0)
    assert np.all(img[(img >= 128)] > 0) and np.all(d[img >= 128] <= 1.0)
    # the centre pixels of the four sides are bright
    assert img[20, 30:211].min() >= 200 and img[120, 30:211].min() >= 200
    assert img[30:111, 20].min() >= 200 and img[30:111, 220].min() >= 200
    # interior and exterior are dark
    assert img[70, 120] == 0 and img[150, 300] == 0


def test_line_width_default_and_constant_px():
    assert engine.default_line_width_px((320, 180)) == 1
    assert engine.default_line_width_px((1280, 720)) == 4
    T = _template([[(0, 0), (10, 0)]])
    col = engine.render_edges(H_DOWN, T, SIZE, line_width_px=5, antialias=False)[:, 120]
    assert 5 <= (col > 0).sum() <= 7 and col[20] == 255  # OpenCV thickness 5 -> 7 px (LINE_8)
    assert np.all(col[[17, 18, 19, 20, 21, 22, 23]] > 0) or np.all(col[18:23] > 0)


def test_physical_width_matches_painted_width():
    # 0.5 m wide line, 20 px/m -> 10 px; supersampled coverage integrates to ~10 px
    T = _template([[(0, 0), (10, 0)]], widths=0.5)
    img = engine.render_edges(H_DOWN, T, SIZE, physical_width=True, supersample=4)
    width_px = img[:, 120].astype(float).sum() / 255
    assert abs(width_px - 10.0) <= 0.5
    assert img[20, 120] == 255 and img[10, 120] == 0 and img[30, 120] == 0
    # perspective: the far touchline (row ~79) is thinner than the near one (row ~163)
    Hc = _ground_camera(f=400)
    T2 = _template([[(30, 0), (75, 0)], [(30, 68), (75, 68)]], widths=1.0)
    col = engine.render_edges(Hc, T2, SIZE, physical_width=True, supersample=4)[:, 160].astype(float)
    far_w, near_w = col[60:100].sum() / 255, col[140:180].sum() / 255

    def scale(Y):  # projected vertical extent (px) of the 1 m wide line at column 160
        v = [(_idx(Hc) @ [52.4, Y + d, 1]) for d in (-0.5, 0.5)]
        return abs(v[1][1] / v[1][2] - v[0][1] / v[0][2])

    # a sub-pixel strip covers whole rows depending on its phase: within 0.5 px of the truth
    assert abs(far_w - scale(68)) < 0.5 and abs(near_w - scale(0)) < 0.35, (far_w, scale(68), near_w, scale(0))
    assert 0 < far_w < near_w


def test_far_outside_endpoints_are_clipped_not_lost():
    # endpoints 2e6 px outside the image: the visible part is still exactly where expected
    T = _template([[(-1e5, 2.0), (1e5, 2.0)], [(3.0, -1e5), (3.0, 1e5)]])
    img = engine.render_edges(H_DOWN, T, SIZE)
    # full row 60 and column 80 (OpenCV's own AA clipping dims the very first pixel to ~143)
    assert img[60].min() >= 128 and img[:, 80].min() >= 128 and np.median(img[60]) >= 200
    lit = np.argwhere(img >= 128)
    assert np.all((np.abs(lit[:, 0] - 60) <= 1) | (np.abs(lit[:, 1] - 80) <= 1))


def test_template_is_thinned_within_tolerance(soccer):
    n_raw = sum(len(p) for p in soccer.polylines)
    assert engine.template_points(soccer) < n_raw / 2
    # a steep zoomed view of the far edge of the centre circle (~145 px/m) matches the exact circle
    Hc = _ground_camera(C=(52.5, 38.15, 20.0), tilt_deg=-76.0, f=3000.0)
    t = np.linspace(0, 2 * np.pi, 20001)
    circle = np.c_[52.5 + 9.15 * np.cos(t), 34 + 9.15 * np.sin(t)]
    ref = np.zeros((H_, W), np.uint8)
    p = np.c_[circle, np.ones(len(circle))] @ _idx(Hc).T
    assert np.all(p[:, 2] > 0)
    uv = np.rint(p[:, :2] / p[:, 2:]).astype(int)
    ok = (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < H_)
    ref[uv[ok, 1], uv[ok, 0]] = 255
    assert ref.sum() > 0
    centre_circle = next(q for q in soccer.polylines if len(q) > 100 and np.allclose(q.mean(0), (52.5, 34), atol=0.1))
    only_circle = _template([centre_circle])
    img = engine.render_edges(Hc, only_circle, SIZE)
    assert np.all(_dilate(img)[ref > 0]) and np.all(_dilate(ref)[img >= 128])


def test_line_behind_camera_renders_only_visible_part():
    Hc = _ground_camera()
    a, b = (40.0, 20.0), (60.0, -100.0)  # b is behind the camera (camera at Y = -45)
    pa, pb = _idx(Hc) @ [*a, 1], _idx(Hc) @ [*b, 1]
    assert pa[2] > 0 and pb[2] < 0
    T = _template([[a, b]])
    img = engine.render_edges(Hc, T, SIZE)
    ref = _reference_pixels(Hc, a, b, SIZE)
    assert ref.sum() > 0 and img.max() > 0
    assert np.all(_dilate(img)[ref > 0]), "visible part of the line is missing"
    assert np.all(_dilate(ref)[img >= 128]), "pixels drawn that no visible point maps to"
    # the naive division of the endpoints would draw garbage: make sure this case exercises it
    naive = np.zeros_like(img)
    ua = tuple(np.rint(pa[:2] / pa[2]).astype(int))
    ub = tuple(np.clip(np.rint(pb[:2] / pb[2]), -1e5, 1e5).astype(int))
    cv2.line(naive, ua, ub, 255, 1)
    assert not np.all(_dilate(ref)[naive > 0])


def test_arc_crossing_near_plane_matches_reference():
    # camera standing on the field at the centre spot, looking along +Y: the centre circle
    # goes behind it
    Hc = _ground_camera(C=(52.5, 34.0, 10.0), tilt_deg=-30, f=300)
    t = np.linspace(0, 2 * np.pi, 721)
    circle = np.c_[52.5 + 9.15 * np.cos(t), 34 + 9.15 * np.sin(t)]
    T = _template([circle])
    img = engine.render_edges(Hc, T, SIZE)
    ref = np.zeros_like(img)
    for a, b in zip(circle[:-1], circle[1:]):
        ref |= _reference_pixels(Hc, a, b, SIZE, n=400)
    w = np.c_[circle, np.ones(len(circle))] @ Hc[2]
    assert (w > 0).any() and (w < 0).any()
    assert np.all(_dilate(img, 1)[ref > 0])
    assert np.all(_dilate(ref, 1)[img >= 128])


def test_lines_entirely_behind_camera_are_blank():
    Hc = _ground_camera()
    a = np.linspace(0, 6.3, 50)
    T = _template([[(0, -60), (105, -60)], [(10, -50), (10, -100)], np.c_[50 + np.cos(a), -80 + np.sin(a)]])
    assert np.all(np.c_[np.concatenate(T.polylines), np.ones(54)] @ Hc[2] < 0)
    assert engine.render_edges(Hc, T, SIZE).max() == 0
    assert engine.render_edges(Hc, T, SIZE, physical_width=True).max() == 0
    behind = _template(T.polylines, surface=[(0, -50), (105, -50), (105, -100), (0, -100)])
    assert engine.render_surface_mask(Hc, behind, SIZE).max() == 0


def test_scale_sign_and_degenerate_H(soccer):
    Hc = _ground_camera(f=600)
    ref = engine.render_edges(Hc, soccer, SIZE)
    assert ref.max() == 255 or ref.max() > 200
    assert np.array_equal(engine.render_edges(Hc * 1e9, soccer, SIZE), ref)
    assert np.array_equal(engine.render_edges(Hc * 1e-9, soccer, SIZE), ref)
    assert engine.render_edges(-Hc, soccer, SIZE).max() == 0  # everything behind
    assert engine.render_edges(np.full((3, 3), np.nan), soccer, SIZE).max() == 0
    assert engine.render_edges(np.zeros((3, 3)), soccer, SIZE).max() == 0


def test_extreme_projections_do_not_overflow(soccer):
    # camera almost on the ground looking at the horizon: huge coordinates near the horizon
    Hs = [_ground_camera(C=(52.4, -0.5, 0.01), tilt_deg=0.0, f=f) for f in (100, 2000, 1e5)]
    Hs.append(_ground_camera(C=(52.4, 34, 0.5), tilt_deg=-89.9, f=5000))  # looking down at the centre spot
    imgs = engine.render_edges(np.stack(Hs), soccer, SIZE)
    assert imgs.shape == (4, H_, W)
    assert imgs[0].max() > 0  # the field is visible at the horizon
    for H in Hs:
        engine.render_edges(H, soccer, (1280, 720), physical_width=True)
        engine.render_surface_mask(H, soccer, (1280, 720), soft_border_px=30)


def test_batch_equals_per_image(soccer):
    Hs = sample_broadcast_homographies(100, SIZE, seed=3)
    batch = engine.render_edges(Hs, soccer, SIZE, workers=2)
    assert batch.shape == (100, H_, W)
    single = np.stack([engine.render_edges(H, soccer, SIZE) for H in Hs])
    assert np.array_equal(batch, single)
    assert np.array_equal(engine.render_edges_batch(Hs, soccer, SIZE, workers=2), single)
    assert (batch.reshape(100, -1).max(axis=1) > 0).mean() > 0.9  # realistic cameras see markings
    streamed = np.concatenate([imgs.copy() for _, imgs in engine.iter_render_edges(Hs, soccer, SIZE, batch=33)])
    assert np.array_equal(streamed, single)
    phys = engine.render_edges(Hs[:10], soccer, SIZE, physical_width=True, workers=2)
    assert np.array_equal(phys, np.stack([engine.render_edges(H, soccer, SIZE, physical_width=True) for H in Hs[:10]]))


def test_out_buffer_is_cleared_and_used(soccer):
    Hs = sample_broadcast_homographies(5, SIZE, seed=1)
    out = np.full((5, H_, W), 77, np.uint8)
    res = engine.render_edges(Hs, soccer, SIZE, out=out)
    assert res is out or np.shares_memory(res, out)
    assert np.array_equal(out, engine.render_edges(Hs, soccer, SIZE))


# ---------------------------------------------------------------------------------- surface


def test_surface_mask_matches_fillpoly_when_in_front():
    surf = np.array([[0, 0], [10, 0], [10, 5], [0, 5]], dtype=np.float64)
    T = _template([RECT], surface=surf)
    m = engine.render_surface_mask(H_DOWN, T, SIZE)
    ref = np.zeros((H_, W), np.uint8)
    cv2.fillPoly(ref, [np.rint((np.c_[surf, np.ones(4)] @ H_DOWN_IDX.T)[:, :2] * 16).astype(np.int32)], 255, cv2.LINE_8, 4)
    assert np.array_equal(m, ref)


@pytest.mark.parametrize("f", [500.0, 1500.0, 4000.0])
def test_surface_mask_perspective_matches_analytic_polygon(soccer, f):
    Hc = _ground_camera(f=f, pan_deg=10)
    surf = np.asarray(soccer.surface, float)
    p = np.c_[surf, np.ones(len(surf))] @ _idx(Hc).T
    assert np.all(p[:, 2] > 0)  # fully in front: the plain projection is the reference
    ref = np.zeros((H_, W), np.uint8)
    cv2.fillPoly(ref, [np.rint(p[:, :2] / p[:, 2:] * 16).astype(np.int32)], 255, cv2.LINE_8, 4)
    m = engine.render_surface_mask(Hc, soccer, SIZE)
    # only boundary pixels differ: the reference rasterises edges running ~1000s of px outside
    # the frame from 1/16-px rounded endpoints, so its slope (not the clipped mask) is off
    assert np.mean(m != ref) < 0.006
    assert 0 < np.mean(m > 0)


def test_surface_mask_crossing_near_plane_matches_backprojection():
    # camera on the field looking over it: the surface polygon passes behind the camera
    Hc = _ground_camera(C=(52.5, 20.0, 8.0), pan_deg=20, tilt_deg=-20, f=250)
    surf = np.array([[0, 0], [105, 0], [105, 68], [0, 68]], dtype=np.float64)
    w = np.c_[surf, np.ones(4)] @ Hc[2]
    assert (w > 0).any() and (w < 0).any()
    T = _template([RECT], surface=surf)
    m = engine.render_surface_mask(Hc, T, SIZE)
    v, u = np.mgrid[0:H_, 0:W]
    Xh = np.stack([u, v, np.ones_like(u)], -1).reshape(-1, 3).astype(float) @ np.linalg.inv(Hc).T
    front = Xh[:, 2] > 0
    X = Xh[:, :2] / Xh[:, 2:]
    inside = front & (X[:, 0] >= 0) & (X[:, 0] <= 105) & (X[:, 1] >= 0) & (X[:, 1] <= 68)
    ref = inside.reshape(H_, W)
    assert 0.05 < ref.mean() < 0.95
    assert np.mean((m > 0) != ref) < 0.01


def test_surface_soft_border_monotone_ramp():
    surf = np.array([[0, 0], [10, 0], [10, 5], [0, 5]], dtype=np.float64)
    T = _template([RECT], surface=surf)
    soft = 12
    m = engine.render_surface_mask(H_DOWN, T, SIZE, soft_border_px=soft)
    hard = engine.render_surface_mask(H_DOWN, T, SIZE)
    assert np.all(m[hard == 255] == 255)
    row = m[70, 220:240].astype(int)  # right edge of the surface is at x = 220
    assert row[0] == 255
    assert np.all(np.diff(row[: soft + 1]) < 0), row  # strictly decreasing outward
    assert np.all(row[soft:] == 0)
    assert abs(row[6] - 255 * (1 - 6 / soft)) <= 1
    # the ramp also sees surface outside the frame: shift the field left beyond the border
    Hl = np.array([[20.0, 0, -100], [0, 20.0, 20], [0, 0, 1]])  # surface spans x in [-100, 100]
    ml = engine.render_surface_mask(Hl, T, SIZE, soft_border_px=soft)
    assert ml[70, 0] == 255 and abs(int(ml[70, 106]) - 255 * (1 - 6 / soft)) <= 1
    assert ml[10, 50] > 0 and ml[5, 50] < ml[10, 50]  # above the top edge (y = 20): ramp


def test_surface_batch(soccer):
    Hs = sample_broadcast_homographies(20, SIZE, seed=5)
    b = engine.render_surface_mask(Hs, soccer, SIZE, soft_border_px=8)
    assert b.shape == (20, H_, W)
    assert np.array_equal(b[7], engine.render_surface_mask(Hs[7], soccer, SIZE, soft_border_px=8))


# ---------------------------------------------------------------------------------- distance


def test_truncated_distance_single_pixel():
    e = np.zeros((100, 120), np.uint8)
    e[50, 60] = 255
    d = engine.truncated_distance(e, 20.0)
    assert d.dtype == np.float32 and d.shape == e.shape
    for dy, dx in [(0, 0), (3, 4), (-5, 12), (10, -10), (0, -7)]:
        expect = min(np.hypot(dx, dy), 20.0)
        assert abs(d[50 + dy, 60 + dx] - expect) < 1e-3, (dy, dx, d[50 + dy, 60 + dx])
    assert d[0, 0] == 20.0 and d.max() == 20.0
    d5 = engine.truncated_distance(e, 20.0, precise=False)
    assert abs(d5[53, 64] - 5.0) < 0.2


def test_truncated_distance_threshold_blank_and_batch():
    blank = np.zeros((2, 30, 40), np.uint8)
    d = engine.truncated_distance(blank, 7.5)
    assert d.shape == (2, 30, 40) and np.all(d == np.float32(7.5))
    e = np.zeros((30, 40), np.uint8)
    e[10, 10] = 100  # below default threshold 128: not an edge
    assert np.all(engine.truncated_distance(e, 5) == 5)
    assert engine.truncated_distance(e, 5, threshold=50)[10, 13] == pytest.approx(3.0, abs=1e-3)
    batch = np.stack([e, blank[0]])
    db = engine.truncated_distance(batch, 5, threshold=50)
    assert np.array_equal(db[0], engine.truncated_distance(e, 5, threshold=50)) and np.all(db[1] == 5)


# ---------------------------------------------------------------------------------- speed


def test_speed_smoke(soccer):
    Hs = sample_broadcast_homographies(2000, SIZE, seed=11)
    engine.render_edges(Hs[:64], soccer, SIZE)
    t0 = time.perf_counter()
    engine.render_edges(Hs, soccer, SIZE, workers=1)
    rate = len(Hs) / (time.perf_counter() - t0)
    assert rate >= 1000, f"{rate:.0f} images/s"
