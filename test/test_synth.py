"""Tests of sportscal_core.synth, the synthetic broadcast-frame generator: determinism, shapes,
ground truth against the edge renderer (markings, soft surface mask), players where the camera
projects them, boards off the surface, styles, and a sanity check that the classical detector
finds the markings (frames look like broadcasts).

Run as a script for the measured figures (ms per frame per sport; classical detector
precision / recall / F1 at 3 px on 20 soccer frames):

    .venv/bin/python test/test_synth.py [n_frames]
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

if __name__ == "__main__":  # script mode: import the working tree
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sportscal_core.camera import PTZCamera
from sportscal_core.detect import load_detector
from sportscal_core.engine import render_edges, render_surface_mask
from sportscal_core.fields import load_template
from sportscal_core.prior import DEFAULT_PRIOR, load_prior
from sportscal_core.synth import (SPORTS, FrameStyle, SyntheticFrame, render_broadcast_frame,
                                  sample_frame, soft_surface_mask)
from sportscal_core.synth.actors import figure_pixels

TOL_PX = 3.0


def frame(sport: str, seed: int, size=(1280, 720)) -> SyntheticFrame:
    """A frame from the sport's main camera (the geometry checks below assume its view:
    figures stand apart, goals and nets aside)."""
    prior = load_prior(DEFAULT_PRIOR[sport])
    return sample_frame(sport, prior.with_positions([prior.main]), np.random.default_rng(seed),
                        image_size=size)


@pytest.fixture(scope="module")
def frames() -> dict[str, list[SyntheticFrame]]:
    """Two 1280x720 frames per sport (shared by several tests)."""
    return {sp: [frame(sp, 10 + k) for k in range(2)] for sp in SPORTS}


def marking_scores(edges: np.ndarray, truth: np.ndarray, tol_px: float = TOL_PX) -> tuple[float, float, float]:
    """(precision, recall, F1) of edges (>= 128) against a marking mask (>= 128) at ``tol_px``."""
    det, tru = edges >= 128, truth >= 128
    d_true = cv2.distanceTransform((~tru).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    d_det = cv2.distanceTransform((~det).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    p = float((d_true[det] <= tol_px).mean()) if det.any() else 0.0
    r = float((d_det[tru] <= tol_px).mean()) if tru.any() else 0.0
    return p, r, (2 * p * r / (p + r) if p + r > 0 else 0.0)


# --------------------------------------------------------------------------- basics


def test_same_seed_same_frame_other_seed_other_frame():
    a, b, c = frame("soccer", 3), frame("soccer", 3), frame("soccer", 4)
    for name in ("image", "markings", "surface", "occluders", "boards", "homography"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.style == b.style
    assert not np.array_equal(a.image, c.image)
    # render_broadcast_frame itself: same camera, style and generator state -> same frame
    t = load_template("volleyball")
    cam = load_prior("volleyball").sample(1, seed=5)[0]
    style = FrameStyle.sample("volleyball", np.random.default_rng(1))
    f1 = render_broadcast_frame(cam, t, np.random.default_rng(9), style)
    f2 = render_broadcast_frame(cam, t, np.random.default_rng(9), style)
    assert np.array_equal(f1.image, f2.image) and np.array_equal(f1.markings, f2.markings)


def test_shapes_and_dtypes(frames):
    for sp, fl in frames.items():
        for f in fl:
            assert f.image.shape == (720, 1280, 3) and f.image.dtype == np.uint8, sp
            for m in (f.markings, f.surface, f.occluders, f.boards):
                assert m.shape == (720, 1280) and m.dtype == np.uint8, sp
            assert set(np.unique(f.markings)) <= {0, 255}
            assert np.allclose(f.homography, f.camera.homography)
            assert f.homography.shape == (3, 3)
            assert (f.markings > 0).mean() > 0.001, f"{sp}: no visible markings"
            assert (f.surface == 255).mean() > 0.1, f"{sp}: little surface"
    # other sizes: everything at camera.image_size (odd sizes too)
    for size in ((640, 360), (321, 181)):
        f = frame("ice_hockey", 2, size)
        assert f.image.shape == (size[1], size[0], 3)
        assert f.markings.shape == f.surface.shape == (size[1], size[0])
        assert f.camera.image_size == size


def test_unknown_sport_style_is_refused():
    with pytest.raises(ValueError, match="no synthetic style"):
        FrameStyle.sample("curling", np.random.default_rng(0))


# --------------------------------------------------------------------------- ground truth


def test_markings_agree_with_rendered_lines(frames):
    checked_occlusion = False
    for sp, fl in frames.items():
        t = load_template(sp)
        for f in fl:
            ref = render_edges(f.homography, t, (1280, 720), physical_width=True)
            m = f.markings >= 128
            on_lines = (ref[m] >= 128).mean()
            assert on_lines >= 0.9, f"{sp}: {on_lines:.3f} of markings on the rendered lines"
            free = (ref >= 128) & (f.occluders == 0)
            found = m[free].mean()
            assert found >= 0.7, f"{sp}: {found:.3f} of unoccluded line pixels in markings"
            assert not np.any(m & (f.occluders > 0)), "occluded pixels must not be markings"
            checked_occlusion |= bool(np.any((ref >= 128) & (f.occluders > 0)))
    assert checked_occlusion, "no frame had a line hidden by an occluder"


def test_surface_mask_hard_part_and_soft_ramp(frames):
    for sp, fl in frames.items():
        t = load_template(sp)
        for f in fl:
            hard_ref = render_surface_mask(f.homography, t, (1280, 720)) >= 128
            hard = f.surface == 255
            iou = (hard & hard_ref).sum() / max(1, (hard | hard_ref).sum())
            assert iou > 0.97, f"{sp}: surface IoU {iou:.4f}"
            bw = f.soft_border_px
            assert 30.0 <= bw <= 50.0
            # ramp: linear in the distance outside the surface (also the part just outside the
            # frame, hence the padded render), zero beyond bw
            pad = 64
            T = np.array([[1.0, 0, pad], [0, 1.0, pad], [0, 0, 1]])
            big = render_surface_mask(T @ f.homography, t, (1280 + 2 * pad, 720 + 2 * pad)) >= 128
            d = cv2.distanceTransform((~big).view(np.uint8), cv2.DIST_L2,
                                      cv2.DIST_MASK_PRECISE)[pad:-pad, pad:-pad]
            out = ~hard_ref & (d > 1.5)
            if not out.any():
                continue
            assert np.all(f.surface[out & (d > bw + 2)] == 0)
            band = out & (d < bw - 2)
            if band.sum() > 200:
                expect = 255 * (1 - d[band] / bw)  # render_surface_mask's convention
                err = np.abs(f.surface[band].astype(float) - expect)
                assert err.mean() < 5 and np.percentile(err, 99) < 14, (sp, err.mean())
                assert f.surface[band].min() > 0


def test_soft_ramp_scales_with_resolution():
    t = load_template("soccer")
    cam = PTZCamera(2000.0, 0.1, np.radians(-12), [52.0, -45.0, 17.0])
    for size, bw in (((1280, 720), 40.0), ((640, 360), 20.0)):
        c = cam.scaled(size)
        soft = soft_surface_mask(c.homography, t, size, bw)
        ref = render_surface_mask(c.homography, t, size, soft_border_px=bw)
        ramp = (ref > 0) & (ref < 255)
        assert ramp.sum() > 100
        diff = np.abs(soft[ramp].astype(int) - ref[ramp].astype(int))
        assert diff.mean() < 5 and diff.max() < 16, (size, diff.mean(), diff.max())
        assert np.array_equal(soft == 255, render_surface_mask(c.homography, t, size) == 255)
    f = frame("soccer", 21, (640, 360))
    assert 15.0 <= f.soft_border_px <= 25.0


# --------------------------------------------------------------------------- scene content


def _net_mask(f: SyntheticFrame, sport: str) -> np.ndarray:
    """Where the net across the middle of a volleyball or tennis court (an occluder, posts
    and antennas included: x = L / 2, 1 m beyond the sidelines, up to 3.3 m) is in the
    picture; nothing for other sports."""
    mask = np.zeros((720, 1280), np.uint8)
    if sport in ("volleyball", "tennis"):
        t = load_template(sport)
        x, y0, y1 = t.length / 2, -1.5, t.width + 1.5
        corners = np.array([[x, y0, 0, 1], [x, y1, 0, 1], [x, y1, 3.3, 1], [x, y0, 3.3, 1]])
        q = corners @ f.camera.P.T
        if np.all(q[:, 2] > 0):
            cv2.fillPoly(mask, [np.round(q[:, :2] / q[:, 2:]).astype(np.int32)], 255)
    return mask


def test_players_stand_where_the_camera_projects_them(frames):
    checked = 0
    for sp, fl in frames.items():
        for f in fl:
            P = f.camera.P
            net = _net_mask(f, sp)
            pix = [figure_pixels(P, fg) for fg in f.figures]
            for i, (F, T, z) in enumerate(pix):
                hp = float(np.hypot(*(T - F)))
                if hp < 14 or not (5 < F[0] < 1275 and 5 < T[0] < 1275 and 110 < T[1] and F[1] < 715):
                    continue
                # isolated figures only (no other figure within 1.5 heights, clear of the net)
                if any(j != i and np.hypot(*(pix[j][0] - F)) < 1.5 * hp for j in range(len(pix))):
                    continue
                x0, x1 = max(0, int(min(F[0], T[0]) - 0.1 * hp)), int(max(F[0], T[0]) + 0.1 * hp) + 1
                y0, y1 = int(T[1] - 0.3 * hp), int(F[1] + 0.3 * hp)
                if net[max(0, y0):y1, x0:x1].any():
                    continue
                # torso centre is an occluder; the occluder column spans foot to head
                c = F + 0.67 * (T - F)
                assert f.occluders[int(c[1]), int(c[0])] == 255, (sp, i)
                col = f.occluders[:, x0:x1].any(axis=1)
                ys = np.flatnonzero(col[y0:y1]) + y0
                assert abs(ys.min() - T[1]) < 0.12 * hp + 3, (sp, ys.min(), T[1], hp)
                assert abs(ys.max() - F[1]) < 0.12 * hp + 3, (sp, ys.max(), F[1], hp)
                checked += 1
    assert checked >= 5
    # and perspective: the same figure farther away is smaller (1 / depth)
    f = frames["soccer"][0]
    fg = f.figures[0]
    near = figure_pixels(f.camera.P, fg)
    far = figure_pixels(f.camera.P, type(fg)(**{**fg.__dict__, "foot": fg.foot + [0.0, 20.0]}))
    ratio = np.hypot(*(far[1] - far[0])) / np.hypot(*(near[1] - near[0]))
    assert ratio == pytest.approx(near[2] / far[2], rel=0.05)


def test_boards_lie_outside_the_surface(frames):
    seen = 0
    for sp, fl in frames.items():
        t = load_template(sp)
        for f in fl:
            b = f.boards > 0
            if b.sum() < 500:
                continue
            seen += 1
            surf = render_surface_mask(f.homography, t, (1280, 720)) >= 128
            assert (b & surf).sum() <= 0.01 * b.sum(), sp
            assert not np.any(b & (f.markings > 0))
    assert seen >= 4


def test_styles_change_the_image():
    t = load_template("soccer")
    cam = PTZCamera(1800.0, 0.05, np.radians(-11), [52.0, -45.0, 17.0])
    imgs = [render_broadcast_frame(cam, t, np.random.default_rng(0),
                                   FrameStyle.sample("soccer", np.random.default_rng(s))).image
            for s in (1, 2)]
    assert np.abs(imgs[0].astype(int) - imgs[1].astype(int)).mean() > 10
    # a style field changes what it says: no overlay -> no occluders at the score bug
    st = FrameStyle.sample("soccer", np.random.default_rng(1))
    a = render_broadcast_frame(cam, t, np.random.default_rng(0), st.with_(overlay=True, overlay_corner=0))
    b = render_broadcast_frame(cam, t, np.random.default_rng(0), st.with_(overlay=False))
    assert a.occluders[30:60, 50:300].mean() > 200 and b.occluders[30:60, 50:300].max() == 0
    # sports look different: ice is bright, grass is green
    ice = frame("ice_hockey", 3)
    grass = frame("soccer", 3)
    s_ice = ice.image[ice.surface == 255].mean(axis=0)
    s_grass = grass.image[grass.surface == 255].mean(axis=0)
    assert s_ice.min() > 150 and s_grass[1] > s_grass[0] + 20 and s_grass[1] > s_grass[2] + 20


def test_classical_detector_finds_the_markings():
    """Sanity check that the frames look like broadcasts: the weight-free detector tuned on
    real WorldCup frames recalls most of the markings."""
    det = load_detector("classical")
    scores = [marking_scores(det.detect(f.image).edges, f.markings)
              for f in (frame("soccer", 100 + k) for k in range(4))]
    recall = float(np.mean([s[1] for s in scores]))
    assert recall > 0.5, scores


# --------------------------------------------------------------------------- script mode


def main(n: int = 20) -> None:
    det = load_detector("classical")
    scores, times = [], []
    for k in range(n):
        f = frame("soccer", 100 + k)
        times.append(f.timing_ms["total"])
        scores.append(marking_scores(det.detect(f.image).edges, f.markings))
    s = np.array(scores)
    print(f"classical detector on {n} synthetic soccer frames (3 px): precision {s[:, 0].mean():.3f} "
          f"recall {s[:, 1].mean():.3f} F1 {s[:, 2].mean():.3f}  (median F1 {np.median(s[:, 2]):.3f})")
    for sp in SPORTS:
        rng = np.random.default_rng(7)
        sample_frame(sp, DEFAULT_PRIOR[sp], rng)  # warm-up (noise tiles, template caches)
        wall, cpu, stages = [], [], []
        for _ in range(n):
            c0, w0 = time.process_time(), time.perf_counter()
            f = sample_frame(sp, DEFAULT_PRIOR[sp], rng)
            cpu.append((time.process_time() - c0) * 1e3)
            wall.append((time.perf_counter() - w0) * 1e3)
            stages.append(f.timing_ms)
        render = [t["total"] for t in stages]
        med = {k: round(float(np.median([t[k] for t in stages])), 1) for k in stages[0] if k != "total"}
        print(f"{sp:11s} 1280x720: render_broadcast_frame median {np.median(render):.1f} ms "
              f"(p95 {np.percentile(render, 95):.1f}); sample_frame wall {np.median(wall):.1f} ms, "
              f"cpu {np.median(cpu):.1f} ms; stages {med}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
