"""Tests of sportscal_core.detect: the MarkingDetector interface, input validation, the classical
(colour segmentation + ridge filter) detector and ``sportscal detect``.

Run this file as a script for the measured figures (real WorldCup frames: marking precision /
recall / F1 at 3 px, surface IoU, timing median over 50 runs):

    .venv/bin/python test/test_detect_classical.py
"""
from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

if __name__ == "__main__":  # script mode: import the working tree
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import sportscal_core
from sportscal_core.cli import main as cli_main
from sportscal_core.cli.inputs import parse_homography
from sportscal_core.detect import (ClassicalDetector, Detection, MarkingDetector,
                                   available_detectors, load_detector, register_detector,
                                   validate_image)
from sportscal_core.engine import render_edges, render_surface_mask
from sportscal_core.fields import load_template

TOL_PX = 3.0
BUNDLED = Path(sportscal_core.__file__).resolve().parent / "data" / "worldcup_train_val_16.json"
WORLDCUP = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "worldcup2014"

# Floors set a bit below the figures measured on the two real frames (colour, 1280x720):
# frame: (precision, recall, F1, surface IoU) measured 16: 0.942 0.934 0.938 0.956,
# 17: 0.931 0.882 0.906 0.947.  Mono (gray) input, F1: 16: 0.858, 17: 0.844.
# (The ground-truth homographies themselves are a few px off in places, e.g. frame 17's near
# touchline by up to ~8 px, which caps the 3 px scores.)
REAL_FLOORS = {16: (0.88, 0.88, 0.89, 0.93), 17: (0.89, 0.84, 0.87, 0.92)}
MONO_F1_FLOOR = 0.78


# --------------------------------------------------------------------------- metrics


def marking_scores(edges: np.ndarray, truth: np.ndarray, tol_px: float = TOL_PX,
                   region: np.ndarray | None = None) -> tuple[float, float, float]:
    """(precision, recall, F1) of a detected edge image against a true marking mask.

    A pixel is a marking where the image is >= 128 (for ``render_edges(physical_width=True)``:
    at least half covered by paint).  Precision: share of detected pixels within ``tol_px``
    (Euclidean) of a true marking pixel; recall: share of true marking pixels (inside
    ``region`` when given, e.g. the visible surface) within ``tol_px`` of a detected pixel.
    """
    det = edges >= 128
    tru = truth >= 128
    if region is not None:
        tru &= region
    d_true = cv2.distanceTransform((~tru).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    d_det = cv2.distanceTransform((~det).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    p = float((d_true[det] <= tol_px).mean()) if det.any() else 0.0
    r = float((d_det[tru] <= tol_px).mean()) if tru.any() else 0.0
    return p, r, (2 * p * r / (p + r) if p + r > 0 else 0.0)


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """IoU of two masks thresholded at 128."""
    a, b = a >= 128, b >= 128
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else 1.0


def real_frame(frame: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(image, true marking mask, true template surface mask) of a WorldCup frame."""
    from sportscal_core.metrics import load_worldcup_homographies

    image = cv2.imread(str(WORLDCUP / "images" / f"train_val_{frame}.jpg"), cv2.IMREAD_COLOR)
    H = load_worldcup_homographies(WORLDCUP / "train_val_homographies.json")[frame]
    template = load_template("soccer")
    size = (image.shape[1], image.shape[0])
    return (image, render_edges(H, template, size, physical_width=True),
            render_surface_mask(H, template, size))


def pitch_mask(frame: int) -> np.ndarray:
    """Mask of the lined pitch [0, 105] x [0, 68] m only (no surface margin) in a real frame."""
    from sportscal_core.metrics import load_worldcup_homographies

    H = load_worldcup_homographies(WORLDCUP / "train_val_homographies.json")[frame]
    t = load_template("soccer")
    rect = np.array([[0, 0], [t.length, 0], [t.length, t.width], [0, t.width]], np.float64)
    return render_surface_mask(H, dataclasses.replace(t, surface=rect), (1280, 720))


def median_ms(detector: MarkingDetector, image: np.ndarray, runs: int) -> float:
    """Median wall time of ``detector.detect(image)`` over ``runs`` calls (after 3 warm-ups)."""
    for _ in range(3):
        detector.detect(image)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        detector.detect(image)
        times.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(times))


# --------------------------------------------------------------------------- synthetic frame


def synthetic_frame(seed: int = 0):
    """A 1280x720 broadcast-like frame with known content, from the bundled WorldCup camera.

    Grass with mowing stripes (+-12 %) and a hard shadow over the right third (x > 800, 40 %
    darker, markings too), painted 12 cm lines (``render_edges(physical_width=True)``), a white
    ad board with black lettering right above the grass, a noisy crowd above it, and a player
    in a white shirt with dark shorts and white socks standing on the grass away from lines.

    Returns (image, true marking mask, board mask, player box (x0, y0, x1, y1), grass mask).
    """
    rng = np.random.default_rng(seed)
    W, Hh = 1280, 720
    H = parse_homography(str(BUNDLED))
    template = load_template("soccer")
    grass_mask = render_surface_mask(H, template, (W, Hh)) >= 128
    paint = render_edges(H, template, (W, Hh), physical_width=True)
    alpha = paint.astype(np.float32)[:, :, None] / 255.0
    img = rng.integers(0, 256, (Hh // 4, W // 4, 3)).repeat(4, 0).repeat(4, 1).astype(np.float32)
    light = np.where(np.arange(W) > 800, 0.6, 1.0)[None, :, None]
    stripes = (1 + 0.12 * np.sign(np.sin(np.arange(W) / 45.0)))[None, :, None]
    grass = np.array([60, 140, 80], np.float32) * stripes * light + rng.normal(0, 4, (Hh, W, 3))
    img = np.where(grass_mask[:, :, None], grass, img)
    img = img * (1 - alpha) + np.array([235, 240, 240], np.float32) * light * alpha
    top = np.where(grass_mask.any(axis=0), grass_mask.argmax(axis=0), Hh)
    rows = np.arange(Hh)[:, None]
    board = (rows < top[None, :]) & (rows >= top[None, :] - 40)
    img[board] = 245
    for x0 in range(20, W - 40, 60):
        cv2.putText(img, "AD", (x0, int(top[x0]) - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.8,
                    (20, 20, 20), 2)
    cx, cy = 300, 520
    cv2.ellipse(img, (cx, cy), (12, 22), 0, 0, 360, (240, 240, 240), -1)  # shirt
    cv2.rectangle(img, (cx - 10, cy + 20), (cx + 10, cy + 32), (40, 30, 30), -1)  # shorts
    cv2.rectangle(img, (cx - 9, cy + 32), (cx - 5, cy + 50), (235, 235, 235), -1)  # socks
    cv2.rectangle(img, (cx + 5, cy + 32), (cx + 9, cy + 50), (235, 235, 235), -1)
    player = (cx - 30, cy - 40, cx + 30, cy + 60)
    return np.clip(img, 0, 255).astype(np.uint8), paint, board, player, grass_mask


@pytest.fixture(scope="module")
def detector() -> ClassicalDetector:
    return load_detector("classical")


@pytest.fixture(scope="module")
def synthetic():
    return synthetic_frame()


# --------------------------------------------------------------------------- interface


def test_load_detector_and_protocol(detector):
    assert isinstance(detector, MarkingDetector)
    assert detector.name == "classical" and "classical" in available_detectors()
    with pytest.raises(ValueError, match="unknown detector 'nope'.*classical"):
        load_detector("nope")
    with pytest.raises(ValueError, match="unknown classical detector parameter"):
        load_detector("classical", no_such_knob=1)
    assert load_detector("classical", work_width=320).params.work_width == 320


def test_register_detector():
    class Dummy:
        name = "dummy"

        def detect(self, image_bgr):
            img = validate_image(image_bgr)
            z = np.zeros(img.shape[:2], np.uint8)
            return Detection(z, z, {"total": 0.0})

    register_detector("dummy-test", Dummy)
    try:
        assert isinstance(load_detector("dummy-test"), MarkingDetector)
        assert "dummy-test" in available_detectors()
    finally:
        from sportscal_core import detect as det_mod
        det_mod._FACTORIES.pop("dummy-test", None)
    with pytest.raises(ValueError):
        register_detector("bad name!", Dummy)


def test_detection_is_frozen(detector):
    d = detector.detect(np.zeros((72, 128, 3), np.uint8))
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.edges = None  # type: ignore[misc]
    assert d.image_size == (128, 72)
    assert "total" in d.timing_ms and all(v >= 0 for v in d.timing_ms.values())


# --------------------------------------------------------------------------- input handling


@pytest.mark.parametrize("bad, match", [
    (np.zeros((0, 0, 3), np.uint8), "empty"),
    (np.zeros((720, 0), np.uint8), "empty"),
    (np.zeros((36, 63, 3), np.uint8), "too small"),
    (np.zeros((35, 64), np.uint8), "too small"),
    (np.zeros((40, 8193), np.uint8), "too large"),
    (np.zeros((8193, 64, 3), np.uint8), "too large"),
    (np.zeros((72, 128, 3), np.float32), "uint8"),
    (np.full((72, 128, 3), np.nan, np.float32), "NaN"),
    (np.zeros((72, 128), np.float64), "uint8"),
    (np.zeros((72, 128), np.uint16), "uint8"),
    (np.zeros((72, 128, 3), bool), "uint8"),
    (np.zeros((72, 128, 4), np.uint8), r"\(h, w, 3\)"),
    (np.zeros((2, 72, 128, 3), np.uint8), r"\(h, w, 3\)"),
    (np.zeros(128, np.uint8), r"\(h, w, 3\)"),
    ([[0] * 128] * 72, "numpy array"),
])
def test_bad_input_is_refused(detector, bad, match):
    with pytest.raises(ValueError, match=match):
        validate_image(bad)
    with pytest.raises(ValueError, match=match):
        detector.detect(bad)


def test_nan_in_float_image_is_named():
    img = np.zeros((72, 128, 3), np.float32)
    img[3, 4, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        validate_image(img)


def test_validate_image_accepts_and_normalises():
    bgr = np.zeros((36, 64, 3), np.uint8)
    assert validate_image(bgr) is bgr  # no copy
    mono = np.zeros((36, 64, 1), np.uint8)
    assert validate_image(mono).shape == (36, 64)
    view = np.zeros((72, 256, 3), np.uint8)[:, ::2]  # non-contiguous
    out = validate_image(view)
    assert out.flags.c_contiguous and out.shape == (72, 128, 3)
    assert validate_image(np.zeros((8192, 64), np.uint8)).shape == (8192, 64)


@pytest.mark.parametrize("size", [(1280, 720), (1279, 719), (1920, 1080), (640, 360),
                                  (64, 36), (65, 37), (333, 191)])
@pytest.mark.parametrize("mono", [False, True])
def test_output_shapes_and_dtypes(detector, synthetic, size, mono):
    img = cv2.resize(synthetic[0], size, interpolation=cv2.INTER_AREA)
    if mono:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    d = detector.detect(img)
    assert d.edges.shape == d.surface.shape == (size[1], size[0])
    assert d.edges.dtype == d.surface.dtype == np.uint8
    if size[0] >= 320:  # big enough to see the field
        assert 0.3 < (d.surface >= 128).mean() < 0.95
        assert (d.edges >= 128).any()


def test_odd_size_output_is_aligned(detector, synthetic):
    """1279x719 and 1280x720 give the same markings where they overlap (no shift)."""
    img = synthetic[0]
    full = detector.detect(img).edges
    odd = detector.detect(np.ascontiguousarray(img[:719, :1279])).edges
    p, r, _ = marking_scores(odd, full[:719, :1279], tol_px=1.5)
    assert p > 0.95 and r > 0.95


def test_no_field_gives_no_markings(detector):
    rng = np.random.default_rng(1)
    crowd = rng.integers(0, 256, (180, 320, 3)).repeat(4, 0).repeat(4, 1).astype(np.uint8)
    for img in (np.zeros((720, 1280, 3), np.uint8), np.full((720, 1280, 3), 255, np.uint8), crowd):
        d = detector.detect(img)
        assert (d.edges >= 128).mean() < 0.002
    grass = np.zeros((720, 1280, 3), np.uint8)
    grass[:] = (60, 140, 80)
    d = detector.detect(grass)
    assert (d.surface >= 128).all() and not (d.edges >= 128).any()


# --------------------------------------------------------------------------- synthetic frame


def test_synthetic_lines_found_board_and_player_rejected(detector, synthetic):
    img, paint, board, (x0, y0, x1, y1), grass = synthetic
    d = detector.detect(img)
    p, r, _ = marking_scores(d.edges, paint)
    assert r > 0.8, f"recall {r:.3f}"
    assert p > 0.9, f"precision {p:.3f}"
    shadow = np.zeros_like(grass)
    shadow[:, 820:] = True
    assert marking_scores(d.edges, paint, region=shadow)[1] > 0.8  # lines in the shadow too
    found = d.edges >= 128
    assert np.count_nonzero(found & board) == 0, "ad board detected as markings"
    assert np.count_nonzero(found[y0:y1, x0:x1]) == 0, "white-shirted player detected"
    surface = d.surface >= 128
    assert surface[board].mean() < 0.1, "ad board inside the surface mask"
    assert surface[y0 + 20 : y1 - 20, x0 + 20 : x1 - 20].all(), "player not inside the surface"
    assert mask_iou(d.surface, grass.view(np.uint8) * 255) > 0.97
    assert surface[paint >= 128].mean() > 0.97  # lines are inside the surface


@pytest.mark.parametrize("size", [(640, 360), (1280, 720)])
def test_frame_edge_padding_is_no_marking(detector, synthetic, size):
    """An encoder's padding at the frame's edges (a tinted band of rows above a dark last row,
    as in the Japan qualifier dev clip at 640x360; a dark first column) lights no marking
    along the edge, and the painted lines are still found."""
    img, paint, *_ = synthetic
    w, h = size
    img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
    paint = cv2.resize(paint, size, interpolation=cv2.INTER_AREA)
    band = max(2, h // 120)
    img[h - 1 - band : h - 1] = np.clip(img[h - 1 - band : h - 1].astype(int) + (14, 10, 4),
                                        0, 255)
    img[h - 1] = img[h - 1] // 5
    img[:, 0] = img[:, 0] // 5
    d = detector.detect(img)
    found = d.edges >= 128
    assert found[h - 3 * band :].sum(axis=1).max() < 0.05 * w, "bottom padding lit as a line"
    assert found[:, : 3 * band].sum(axis=0).max() < 0.05 * h, "left padding lit as a line"
    p, r, _ = marking_scores(d.edges, paint)
    assert r > 0.75 and p > 0.85, (p, r)


@pytest.mark.parametrize("perm", [(1, 0, 2), (2, 0, 1)])
def test_surface_colour_is_estimated_per_frame(detector, synthetic, perm):
    """A blue (hard court) or red (clay) surface: same frame, channels permuted."""
    img, paint, board, (x0, y0, x1, y1), grass = synthetic
    d = detector.detect(np.ascontiguousarray(img[:, :, list(perm)]))
    p, r, _ = marking_scores(d.edges, paint)
    assert r > 0.8 and p > 0.9, (p, r)
    assert mask_iou(d.surface, grass.view(np.uint8) * 255) > 0.97
    assert np.count_nonzero(d.edges[y0:y1, x0:x1] >= 128) == 0


def test_mono_synthetic(detector, synthetic):
    img, paint, board, (x0, y0, x1, y1), _ = synthetic
    d = detector.detect(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY))
    p, r, _ = marking_scores(d.edges, paint)
    assert r > 0.7 and p > 0.85, (p, r)
    assert np.count_nonzero((d.edges >= 128) & board) == 0


# --------------------------------------------------------------------------- real frames


@pytest.mark.parametrize("frame", sorted(REAL_FLOORS))
def test_real_frame_scores(detector, shared_data_dir, frame):
    if not (WORLDCUP / "images" / f"train_val_{frame}.jpg").is_file():
        pytest.skip("WorldCup frames not found")
    image, truth, template_surface = real_frame(frame)
    d = detector.detect(image)
    p, r, f1 = marking_scores(d.edges, truth)
    iou = mask_iou(d.surface, template_surface)
    fp, fr, ff, fi = REAL_FLOORS[frame]
    assert p >= fp and r >= fr and f1 >= ff, f"frame {frame}: P {p:.3f} R {r:.3f} F1 {f1:.3f}"
    assert iou >= fi, f"frame {frame}: surface IoU {iou:.3f}"
    # the surface mask keeps the crowd and ad boards out: nothing in the top 25 % of the frame
    assert (d.surface[: image.shape[0] // 4] >= 128).mean() < 0.01
    pm, rm, fm = marking_scores(detector.detect(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)).edges,
                                truth)
    assert fm >= MONO_F1_FLOOR, f"frame {frame} mono: P {pm:.3f} R {rm:.3f} F1 {fm:.3f}"


# --------------------------------------------------------------------------- speed


def test_speed_1280x720(detector, synthetic):
    """Median < 20 ms per 1280x720 frame (typically ~6 ms on the 2-core box; the budget leaves
    room for other jobs sharing it; one re-measurement absorbs a transient burst)."""
    img = synthetic[0]
    t = median_ms(detector, img, 21)
    if t >= 20.0:
        t = min(t, median_ms(detector, img, 21))
    assert t < 20.0, f"median {t:.1f} ms"


# --------------------------------------------------------------------------- CLI


def test_cli_detect(tmp_path, capsys, synthetic):
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "a.png"), synthetic[0])
    cv2.imwrite(str(frames / "b.jpg"), cv2.resize(synthetic[0], (1279, 719)))
    (frames / "notes.txt").write_text("not an image")
    out = tmp_path / "out"
    assert cli_main(["detect", str(frames), "--out", str(out), "--masks"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 and all(" ms " in ln and "classical" in ln for ln in lines)
    a = cv2.imread(str(out / "a_edges.png"), cv2.IMREAD_UNCHANGED)
    b = cv2.imread(str(out / "b_surface.png"), cv2.IMREAD_UNCHANGED)
    assert a.shape == (720, 1280) and a.dtype == np.uint8 and (a >= 128).any()
    assert b.shape == (719, 1279)
    assert not (out / "notes_edges.png").exists()
    # globs and single files; no masks without --masks
    out2 = tmp_path / "out2"
    assert cli_main(["detect", str(frames / "*.png"), "--out", str(out2)]) == 0
    assert sorted(q.name for q in out2.iterdir()) == ["a_edges.png"]


@pytest.mark.parametrize("argv_tail, match", [
    (["/no/such/frame.jpg"], "no such image"),
    (["/no/such/*.jpg"], "no files match"),
    (["{frames}/notes.txt"], "cannot decode"),
    (["{frames}/a.png", "--detector", "nope"], "unknown detector"),
    (["{frames}/a.png", "{frames}/sub/a.png"], "share the name stem"),
    (["{frames}/empty"], "no images"),
])
def test_cli_detect_errors(tmp_path, capsys, argv_tail, match):
    frames = tmp_path / "frames"
    (frames / "sub").mkdir(parents=True)
    (frames / "empty").mkdir()
    img = np.zeros((72, 128, 3), np.uint8)
    cv2.imwrite(str(frames / "a.png"), img)
    cv2.imwrite(str(frames / "sub" / "a.png"), img)
    (frames / "notes.txt").write_text("not an image")
    argv = ["detect", *[a.format(frames=frames) for a in argv_tail], "--out", str(tmp_path / "o")]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_cli_tiny_image_is_refused(tmp_path, capsys):
    cv2.imwrite(str(tmp_path / "t.png"), np.zeros((20, 30, 3), np.uint8))
    assert cli_main(["detect", str(tmp_path / "t.png"), "--out", str(tmp_path / "o")]) == 2
    assert "too small" in capsys.readouterr().err


# --------------------------------------------------------------------------- report


def report(runs: int = 50, save: str | None = "/tmp/sportscal_detect") -> None:
    """Print the measured figures on the real frames (and save edge images under ``save``)."""
    det = load_detector("classical")
    if save:
        Path(save).mkdir(parents=True, exist_ok=True)
    for frame in sorted(REAL_FLOORS):
        image, truth, surf = real_frame(frame)
        d = det.detect(image)
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        dm = det.detect(gray)
        p, r, f1 = marking_scores(d.edges, truth)
        p5, r5, f5 = marking_scores(d.edges, truth, tol_px=5)
        pm, rm, fm = marking_scores(dm.edges, truth)
        t = median_ms(det, image, runs)
        tm = median_ms(det, gray, runs)
        stages = {k: [] for k in d.timing_ms}
        for _ in range(runs):
            for k, v in det.detect(image).timing_ms.items():
                stages[k].append(v)
        ds, ts = d.surface >= 128, surf >= 128
        print(f"frame {frame}: P {p:.3f} R {r:.3f} F1 {f1:.3f} (3 px) | P {p5:.3f} R {r5:.3f} "
              f"F1 {f5:.3f} (5 px) | mono P {pm:.3f} R {rm:.3f} F1 {fm:.3f}")
        print(f"  surface IoU {mask_iou(d.surface, surf):.3f} (mono {mask_iou(dm.surface, surf):.3f})"
              f"; detected inside template surface {ds[ts].sum() / max(1, ds.sum()):.3f}, "
              f"template surface covered {ds[ts].mean():.3f}; "
              f"IoU vs the lined 105x68 m rectangle {mask_iou(d.surface, pitch_mask(frame)):.3f}")
        print(f"  time median over {runs}: {t:.2f} ms colour, {tm:.2f} ms mono; stages "
              + " ".join(f"{k} {np.median(v):.2f}" for k, v in stages.items()))
        if save:
            cv2.imwrite(f"{save}/train_val_{frame}_edges.png", d.edges)
            cv2.imwrite(f"{save}/train_val_{frame}_surface.png", d.surface)
            ov = image.copy()
            ov[(d.surface < 128)] //= 3
            ov[truth >= 128] = (0, 255, 255)
            ov[d.edges >= 128] = (0, 0, 255)
            cv2.imwrite(f"{save}/train_val_{frame}_overlay.png", ov)


if __name__ == "__main__":
    report()
