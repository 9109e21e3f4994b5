"""Tests of sportscal_core.metrics: known answers, scale invariance, WorldCup conventions."""

from __future__ import annotations

import json
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from sportscal_core.metrics import (
    WORLDCUP_FIELD_RECT,
    WORLDCUP_IMAGE_SIZE,
    WORLDCUP_TEMPLATE_TO_FIELD,
    front_sign,
    iou_part,
    iou_whole,
    load_worldcup_homographies,
    reprojection_error_m,
    reprojection_error_px,
    summarize,
    visible_polygon,
    worldcup_homography_to_field,
)

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "worldcup2014"
HOMS = DATA / "train_val_homographies.json"
CAMS = DATA / "train_val_cameras.json"
needs_data = pytest.mark.skipif(
    not (HOMS.is_file() and CAMS.is_file()), reason=f"WorldCup 2014 data not found under {DATA}"
)

SIZE = (1280, 720)
L, W = WORLDCUP_FIELD_RECT[2], WORLDCUP_FIELD_RECT[3]  # 105.156 x 67.6656 m


def top_down(s: float, ox: float, oy: float) -> np.ndarray:
    """u = s X + ox, v = s Y + oy (pixels per metre s)."""
    return np.array([[s, 0.0, ox], [0.0, s, oy], [0.0, 0.0, 1.0]])


def shift(dx: float, dy: float = 0.0) -> np.ndarray:
    return np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])


def seen_rect(s, ox, oy, dx=0.0, size=SIZE, field=WORLDCUP_FIELD_RECT):
    """Analytic field rectangle seen by top_down(s, ox, oy) @ shift(dx), clipped to field."""
    w, h = size
    x0, x1 = -ox / s - dx, (w - ox) / s - dx
    y0, y1 = -oy / s, (h - oy) / s
    return (max(x0, field[0]), max(y0, field[1]), min(x1, field[2]), min(y1, field[3]))


def rect_iou(a, b):
    def area(r):
        return max(0.0, r[2] - r[0]) * max(0.0, r[3] - r[1])

    inter = (max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3]))
    ai = area(inter)
    return ai / (area(a) + area(b) - ai)


def camera_homography(f, u, v, rvec, C) -> np.ndarray:
    """K @ [r1, r2, -R C] for P = K R [I | -C] (field frame, Z = 0)."""
    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))
    C = np.asarray(C, dtype=np.float64)
    K = np.array([[f, 0.0, u], [0.0, f, v], [0.0, 0.0, 1.0]])
    return K @ np.column_stack([R[:, 0], R[:, 1], -R @ C])


# ----------------------------------------------------------------- identity and scale
def test_identity_gives_one():
    H = top_down(20.0, -400.0, -200.0)
    assert iou_part(H, H, SIZE, WORLDCUP_FIELD_RECT) == pytest.approx(1.0, abs=1e-12)
    assert iou_whole(H, H, WORLDCUP_FIELD_RECT) == pytest.approx(1.0, abs=1e-12)
    assert iou_whole(H, H, WORLDCUP_FIELD_RECT, SIZE) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("k", [-1.0, 3.7, -0.002])
def test_scale_invariance(k):
    H = top_down(20.0, -400.0, -200.0)
    assert iou_part(k * H, H, SIZE, WORLDCUP_FIELD_RECT) == pytest.approx(1.0, abs=1e-12)
    assert iou_part(H, k * H, SIZE, WORLDCUP_FIELD_RECT, resolution_m=0.5) == 1.0
    assert iou_whole(k * H, H, WORLDCUP_FIELD_RECT) == pytest.approx(1.0, abs=1e-12)
    assert iou_whole(k * H, H, WORLDCUP_FIELD_RECT, SIZE) == pytest.approx(1.0, abs=1e-12)
    # a perspective camera too
    Hc = camera_homography(3000.0, 640.0, 360.0, [1.746393, -0.321347, 0.266827], [52.8, -54.8, 20.0])
    assert iou_part(k * Hc, Hc, SIZE, WORLDCUP_FIELD_RECT) == pytest.approx(1.0, abs=1e-12)
    assert iou_whole(Hc, k * Hc, WORLDCUP_FIELD_RECT, SIZE) == pytest.approx(1.0, abs=1e-12)
    assert front_sign(k * Hc, SIZE) == (1.0 if k > 0 else -1.0)


# ----------------------------------------------------------------- known shifts
@pytest.mark.parametrize(
    "s, ox, oy, dx",
    [
        (20.0, -400.0, -200.0, 5.0),  # sees X 20..84, Y 10..46: inside the field
        (20.0, 200.0, -200.0, -8.0),  # sees X -10..54: clipped by the goal line
        (12.0, -900.0, 100.0, 13.3),  # sees X 75..181.7, Y -8.3..51.7: clipped on two sides
    ],
)
def test_iou_part_known_shift(s, ox, oy, dx):
    H_true = top_down(s, ox, oy)
    H_est = H_true @ shift(dx)
    expected = rect_iou(seen_rect(s, ox, oy), seen_rect(s, ox, oy, dx))
    assert 0.3 < expected < 0.95
    got = iou_part(H_est, H_true, SIZE, WORLDCUP_FIELD_RECT)
    assert got == pytest.approx(expected, rel=2e-3)
    assert got == pytest.approx(expected, abs=1e-9)  # exact polygon areas
    grid = iou_part(H_est, H_true, SIZE, WORLDCUP_FIELD_RECT, resolution_m=0.05)
    assert grid == pytest.approx(expected, rel=2e-3)


@pytest.mark.parametrize("dx", [3.0, 20.0, -7.5])
def test_iou_whole_known_shift(dx):
    H_true = top_down(10.0, 100.0, 10.0)  # sees the whole field
    H_est = H_true @ shift(dx)
    expected = (L - abs(dx)) / (L + abs(dx))
    assert iou_whole(H_est, H_true, WORLDCUP_FIELD_RECT) == pytest.approx(expected, rel=2e-3)
    assert iou_whole(H_est, H_true, WORLDCUP_FIELD_RECT, SIZE) == pytest.approx(expected, rel=2e-3)
    # along Y
    expected_y = (W - abs(dx)) / (W + abs(dx))
    got_y = iou_whole(H_true @ shift(0.0, dx), H_true, WORLDCUP_FIELD_RECT)
    assert got_y == pytest.approx(expected_y, rel=2e-3)


def test_disjoint_gives_zero():
    a = top_down(20.0, 0.0, 0.0)  # X 0..64
    b = top_down(20.0, -1400.0, 0.0)  # X 70..134
    assert iou_part(a, b, SIZE, WORLDCUP_FIELD_RECT) == 0.0
    assert iou_part(a, b, SIZE, WORLDCUP_FIELD_RECT, resolution_m=0.25) == 0.0
    H = top_down(10.0, 100.0, 10.0)
    assert iou_whole(H @ shift(200.0), H, WORLDCUP_FIELD_RECT) == 0.0
    # nothing of the rectangle seen by either: 0, not a division by zero
    off = (500.0, 500.0, 600.0, 600.0)
    assert iou_part(a, b, SIZE, off) == 0.0


def test_behind_camera_is_not_seen():
    # camera 10 m up, looking along +Y, tilted 5 deg down: the horizon is in the image,
    # so ground points behind the camera project (mirrored) into the image with w < 0
    tilt = np.deg2rad(5.0)  # positive: optical axis (0, cos t, -sin t) points down
    R0 = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # looks along +Y, level
    Rt = np.array([[1.0, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    rvec, _ = cv2.Rodrigues(Rt @ R0)
    H = camera_homography(1000.0, 640.0, 360.0, rvec.ravel(), [50.0, -40.0, 10.0])
    p = H @ np.array([50.0, -140.0, 1.0])  # 100 m behind the camera
    u, v = p[:2] / p[2]
    assert p[2] * front_sign(H, SIZE) < 0 and 0 <= u <= 1280 and 0 <= v <= 720
    behind = (0.0, -200.0, 105.0, -45.0)
    assert visible_polygon(H, SIZE, behind) == []
    assert iou_part(H, H, SIZE, behind) == 0.0
    assert iou_part(H, H, SIZE, behind, resolution_m=0.5) == 0.0
    assert np.isnan(reprojection_error_px(H, H, [[50.0, -140.0]], SIZE)[0])
    # the front part of the field is seen, for either sign of H
    assert len(visible_polygon(-H, SIZE, WORLDCUP_FIELD_RECT)) >= 3
    assert iou_part(-H, H, SIZE, (0.0, -200.0, 105.0, 68.0)) == pytest.approx(1.0, abs=1e-12)


# ----------------------------------------------------------------- reprojection errors
def test_reprojection_errors_equal_the_shift():
    s, dx = 20.0, 1.5
    H_true = top_down(s, -400.0, -200.0)
    H_est = H_true @ shift(dx)
    pts = np.array([[30.0, 20.0], [52.5, 34.0], [70.0, 40.0], [0.0, 0.0]])  # last: not seen
    e = reprojection_error_px(H_est, H_true, pts)
    np.testing.assert_allclose(e, s * dx, rtol=1e-9)
    e = reprojection_error_px(-3.0 * H_est, H_true, pts, SIZE)
    np.testing.assert_allclose(e[:3], s * dx, rtol=1e-9)
    assert np.isnan(e[3])
    img = np.array([[10.0, 10.0], [640.0, 360.0], [1200.0, 700.0]])
    np.testing.assert_allclose(reprojection_error_m(H_est, H_true, img), dx, rtol=1e-9)
    np.testing.assert_allclose(reprojection_error_m(H_est, -H_true, img, SIZE), dx, rtol=1e-9)


def test_summarize():
    r = summarize([1.0, 2.0, 3.0, 4.0, float("nan")])
    assert r["n"] == 4 and r["mean"] == 2.5 and r["median"] == 2.5
    assert r["p95"] == pytest.approx(3.85) and r["std"] == pytest.approx(np.std([1, 2, 3, 4]))
    assert summarize([])["n"] == 0


def test_bad_inputs_raise():
    H = top_down(20.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        iou_part(np.eye(2), H, SIZE, WORLDCUP_FIELD_RECT)
    with pytest.raises(ValueError):
        iou_part(np.zeros((3, 3)), H, SIZE, WORLDCUP_FIELD_RECT)
    with pytest.raises(ValueError):
        iou_part(H, H, SIZE, (10.0, 0.0, 5.0, 1.0))
    with pytest.raises(ValueError):
        iou_whole(H, np.full((3, 3), np.nan), WORLDCUP_FIELD_RECT)


def test_iou_part_is_fast():
    Hc = camera_homography(3000.0, 640.0, 360.0, [1.746393, -0.321347, 0.266827], [52.8, -54.8, 20.0])
    He = Hc @ shift(1.0, 0.5)
    ts = []
    for _ in range(50):
        t = time.perf_counter()
        iou_part(He, Hc, SIZE, WORLDCUP_FIELD_RECT)
        iou_whole(He, Hc, WORLDCUP_FIELD_RECT, SIZE)
        ts.append(time.perf_counter() - t)
    assert np.median(ts) < 5e-3


# ----------------------------------------------------------------- WorldCup conventions
def test_template_matrix():
    M = WORLDCUP_TEMPLATE_TO_FIELD
    np.testing.assert_allclose(M @ [0.0, 74.0, 1.0], [0.0, 0.0, 1.0])  # near-left corner
    np.testing.assert_allclose(M @ [115.0, 0.0, 1.0], [L, W, 1.0])  # far-right corner
    assert WORLDCUP_FIELD_RECT == pytest.approx((0.0, 0.0, 105.156, 67.6656))
    Ht = np.arange(9.0).reshape(3, 3) + np.eye(3)
    np.testing.assert_allclose(worldcup_homography_to_field(Ht) @ M, Ht, atol=1e-12)


@needs_data
def test_worldcup_loader():
    Hs = load_worldcup_homographies(HOMS)
    assert len(Hs) == 209 and all(isinstance(k, int) for k in Hs)
    raw = np.array(json.loads(HOMS.read_text())["homography_template_yd_to_image_px"]["16"])
    a = Hs[16] @ [0.0, 0.0, 1.0]
    b = raw @ [0.0, 74.0, 1.0]
    np.testing.assert_allclose(a[:2] / a[2], b[:2] / b[2], rtol=1e-9)
    a = Hs[16] @ [L, W, 1.0]
    b = raw @ [115.0, 0.0, 1.0]
    np.testing.assert_allclose(a[:2] / a[2], b[:2] / b[2], rtol=1e-9)


@pytest.mark.parametrize(
    "content, reason",
    [
        ("{not json", "not valid JSON"),
        ('{"about": "x"}', "homography_template_yd_to_image_px"),
        ('{"homography_template_yd_to_image_px": {"a": [[1,0,0],[0,1,0],[0,0,1]]}}', "frame number"),
        ('{"homography_template_yd_to_image_px": {"1": [[1,0,0],[0,1,0]]}}', "3x3"),
        ('{"homography_template_yd_to_image_px": {"1": [[1,0,0],[0,1,0],[0,0,"x"]]}}', "3x3"),
        ('{"homography_template_yd_to_image_px": {"1": [[1,0,0],[2,0,0],[0,0,1]]}}', "singular"),
        ('{"homography_template_yd_to_image_px": {}}', "no homographies"),
    ],
)
def test_worldcup_loader_rejects_corrupt_files(tmp_path, content, reason):
    p = tmp_path / "bad.json"
    p.write_text(content)
    with pytest.raises(ValueError, match=reason) as ei:
        load_worldcup_homographies(p)
    assert str(p) in str(ei.value)


def test_worldcup_loader_missing_file(tmp_path):
    p = tmp_path / "missing.json"
    with pytest.raises(ValueError, match="cannot read") as ei:
        load_worldcup_homographies(p)
    assert str(p) in str(ei.value)


def _sccvsd_iou_on_template(h_gt_t: np.ndarray, h_pred_t: np.ndarray) -> float:
    """The literature's raster IoU_part: 1-yd template masks (115 x 74) by warping a white
    1280x720 image with inv(H_template_to_image)."""
    im = np.full((720, 1280), 255, np.uint8)
    g = cv2.warpPerspective(im, np.linalg.inv(h_gt_t), (115, 74), borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    p = cv2.warpPerspective(im, np.linalg.inv(h_pred_t), (115, 74), borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return float(((g != 0) & (p != 0)).sum() / ((g != 0) | (p != 0)).sum())


@needs_data
def test_worldcup_cameras_match_iou_vs_homography():
    Hs = load_worldcup_homographies(HOMS)
    cams = json.loads(CAMS.read_text())["cameras"]
    assert len(cams) == 22
    M = WORLDCUP_TEMPLATE_TO_FIELD
    diffs = []
    for name, cam in cams.items():
        frame = int(name.split("/")[1])
        u, v, f, rx, ry, rz, cx, cy, cz = cam["camera9"]
        Hc = camera_homography(f, u, v, [rx, ry, rz], [cx, cy, cz])
        Hg = Hs[frame]
        # the physical homography has w = depth > 0 in front: the centre rule agrees
        assert front_sign(Hc, WORLDCUP_IMAGE_SIZE) == 1.0 == -np.sign(np.linalg.det(Hc))
        got = iou_part(Hc, Hg, WORLDCUP_IMAGE_SIZE, WORLDCUP_FIELD_RECT)
        want = cam["iou_vs_homography"]
        assert got == pytest.approx(want, abs=0.02), name
        diffs.append(abs(got - want))
        # the file's number is the 1-yd template raster of the literature
        assert _sccvsd_iou_on_template(Hg @ M, Hc @ M) == pytest.approx(want, abs=1e-3), name
        # the exact value agrees with a fine grid
        grid = iou_part(Hc, Hg, WORLDCUP_IMAGE_SIZE, WORLDCUP_FIELD_RECT, resolution_m=0.1)
        assert grid == pytest.approx(got, abs=2e-3), name
        whole = iou_whole(Hc, Hg, WORLDCUP_FIELD_RECT, WORLDCUP_IMAGE_SIZE)
        assert 0.7 < whole < 1.0, name
    assert np.mean(diffs) < 0.005
