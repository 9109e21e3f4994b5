"""Marking detectors on held-out synthetic frames (precision / recall / F1 at 3 px, surface IoU,
per-stage timings) and the full pipeline (detect -> calibrate) on two real WorldCup frames.

Synthetic set: ``sample_frame(sport, prior, default_rng(seed + i))`` for i < n at 1280x720
(each frame draws its own camera and look: venue, surface, lighting, kits, overlays).  The
default seeds (1000 and up) are used by no training code.  Scores per frame:

* precision: detected marking pixels within ``--tol`` px of a true marking pixel;
* recall: true marking pixels (``markings >= 128``) within ``--tol`` px of a detected one;
* F1 of the two; surface IoU of ``surface >= 128`` against ``true soft mask >= 128`` (the
  surface and the inner half of its alpha ramp).

Figures are means over frames (and pooled over all pixels, in brackets).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from ..detect import load_detector
from ..metrics import WORLDCUP_FIELD_RECT, iou_part, load_worldcup_homographies
from ..prior import DEFAULT_PRIOR
from .common import FRAME_SIZE, timing_table

DEFAULT_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "worldcup2014"
REAL_FRAMES = (16, 17)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--n", type=int, default=50, help="synthetic frames (default 50)")
    p.add_argument("--seed", type=int, default=1000, help="first frame seed (default 1000)")
    p.add_argument("--sport", default="soccer")
    p.add_argument("--detectors", nargs="+", default=["classical", "network"],
                   help="registered detector names (default: classical network)")
    p.add_argument("--tol", type=float, default=3.0, help="marking tolerance, px (default 3)")
    p.add_argument("--database", default=None, help="database for the real-frame pipeline "
                   "(default: the sport's cached default)")
    p.add_argument("--data", default=str(DEFAULT_DATA), help="WorldCup folder with images/ and "
                   "train_val_homographies.json (default: ../shared/data/worldcup2014)")
    p.add_argument("--no-real", action="store_true", help="skip the real-frame pipeline")


def marking_scores(pred: np.ndarray, truth: np.ndarray, tol: float) -> tuple[int, int, int, int]:
    """(detected pixels near truth, detected pixels, true pixels near a detection, true pixels)
    of binary masks, with "near" = Euclidean distance <= ``tol`` px."""
    p = pred > 0
    t = truth > 0

    def near(mask: np.ndarray) -> np.ndarray:
        if not mask.any():
            return np.zeros_like(mask)
        dist = cv2.distanceTransform(np.where(mask, 0, 255).astype(np.uint8), cv2.DIST_L2, 5)
        return dist <= tol

    return (int((p & near(t)).sum()), int(p.sum()), int((t & near(p)).sum()), int(t.sum()))


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else 0.0


def _f1(p: float, r: float) -> float:
    return 2 * p * r / (p + r) if p + r > 0 else 0.0


def surface_iou(pred: np.ndarray, truth: np.ndarray) -> float:
    """IoU of ``pred >= 128`` and ``truth >= 128``."""
    a, b = pred >= 128, truth >= 128
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 1.0


def synthetic_frames(sport: str, n: int, seed: int) -> list:
    from ..synth import sample_frame

    return [sample_frame(sport, DEFAULT_PRIOR[sport], np.random.default_rng(seed + i),
                         image_size=FRAME_SIZE) for i in range(n)]


def score_detector(detector, frames: list, tol: float) -> dict:
    """Per-frame and pooled marking / surface scores and timings of one detector."""
    rows, pooled, timings = [], np.zeros(4), []
    for f in frames:
        t0 = time.perf_counter()
        det = detector.detect(f.image)
        wall = 1e3 * (time.perf_counter() - t0)
        s = marking_scores(det.edges >= 128, f.markings >= 128, tol)
        pooled += s
        p, r = _ratio(s[0], s[1]), _ratio(s[2], s[3])
        rows.append((p, r, _f1(p, r), surface_iou(det.surface, f.surface)))
        timings.append({**det.timing_ms, "wall": wall})
    r = np.array(rows).reshape(-1, 4)
    pp, pr = _ratio(pooled[0], pooled[1]), _ratio(pooled[2], pooled[3])
    return {"precision": r[:, 0].mean(), "recall": r[:, 1].mean(), "f1": r[:, 2].mean(),
            "surface_iou": r[:, 3].mean(), "pooled": (pp, pr, _f1(pp, pr)),
            "timings": timings}


def real_pipeline(detector_names: list[str], data: Path, sport: str, database: str | None
                  ) -> list[str]:
    """IoU_part of detect -> calibrate on the real WorldCup frames, one line per detector."""
    from ..database import FeatureDatabase, load_or_build_default
    from ..fields import load_template
    from ..pipeline import Calibrator

    truth = load_worldcup_homographies(data / "train_val_homographies.json")
    images = {}
    for k in REAL_FRAMES:
        path = data / "images" / f"train_val_{k}.jpg"
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise OSError(f"cannot read {path}")
        images[k] = img
    if database is not None:
        db = FeatureDatabase.load(database)
    else:
        db = load_or_build_default(sport)
    feature, template = db.load_feature(), load_template(sport)
    lines = [f"{'detector':>10} " + " ".join(f"{'IoU_part ' + str(k):>12}" for k in REAL_FRAMES)
             + f" {'ok':>5} {'detect ms':>10} {'total ms':>9}"]
    for name in detector_names:
        cal = Calibrator(db, feature, template, detector=load_detector(name))
        ious, oks, det_ms, tot_ms = [], [], [], []
        for k in REAL_FRAMES:
            est = cal.calibrate_frame(images[k])
            size = (images[k].shape[1], images[k].shape[0])
            ious.append(0.0 if est.homography is None else
                        iou_part(est.homography, truth[k], size, WORLDCUP_FIELD_RECT))
            oks.append(bool(est.ok))
            det_ms.append(est.timing_ms.get("detect", 0.0))
            tot_ms.append(est.timing_ms.get("total", 0.0))
        lines.append(f"{name:>10} " + " ".join(f"{100 * v:11.2f}%" for v in ious)
                     + f" {sum(oks):>3}/{len(oks)} {np.median(det_ms):10.1f} "
                     f"{np.median(tot_ms):9.1f}")
    return lines


def run(args: argparse.Namespace) -> int:
    if args.n < 1:
        raise ValueError("--n must be at least 1")
    detectors = {name: load_detector(name) for name in args.detectors}
    print(f"Synthetic {args.sport} frames: n={args.n}, seeds {args.seed}..{args.seed + args.n - 1}"
          f", {FRAME_SIZE[0]}x{FRAME_SIZE[1]}, marking tolerance {args.tol:g} px")
    frames = synthetic_frames(args.sport, args.n, args.seed)
    print("means over frames (pooled over pixels in brackets)")
    print(f"{'detector':>10} {'precision':>10} {'recall':>8} {'F1':>7} {'surface IoU':>12}"
          f"   pooled P / R / F1")
    results = {}
    for name, det in detectors.items():
        det.detect(frames[0].image)  # warm-up (lazy loading, first-call allocations)
        s = results[name] = score_detector(det, frames, args.tol)
        pp, pr, pf = s["pooled"]
        print(f"{name:>10} {100 * s['precision']:9.2f}% {100 * s['recall']:7.2f}% "
              f"{100 * s['f1']:6.2f}% {100 * s['surface_iou']:11.2f}%   "
              f"{100 * pp:.1f} / {100 * pr:.1f} / {100 * pf:.1f}")
    for name, s in results.items():
        print(f"\n{name} timings per 1280x720 frame:")
        print("  " + "\n  ".join(timing_table(s["timings"])))
    if not args.no_real:
        print(f"\nReal WorldCup frames {', '.join(map(str, REAL_FRAMES))}: detect -> calibrate "
              "(IoU_part vs ground truth)")
        print("  " + "\n  ".join(real_pipeline(args.detectors, Path(args.data), args.sport,
                                                 args.database)))
    return 0
