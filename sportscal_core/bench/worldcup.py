"""WorldCup 2014 training split: edges rendered from the 209 ground-truth homographies (clean,
and corrupted with occlusions, dropped stretches and clutter), calibrated with the given
features; IoU_part / IoU_whole (115 x 74 yd template) mean and median, retrieval alone and
refined, for the output homography and the output camera.

``--noise LEVEL ...`` replaces the corrupted run (the training's own augmentation) by one run
per level of the evaluation noise measured on real detections (``noise``).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..database import FeatureDatabase, load_or_build_default
from ..features import load_feature
from ..fields import load_template
from ..metrics import WORLDCUP_FIELD_RECT, iou_part, iou_whole, load_worldcup_homographies
from ..pipeline import Calibrator
from .common import (FRAME_SIZE, add_noise_argument, outcome_line, stats, synthetic_edges,
                     timing_table)

DEFAULT_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "worldcup2014"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", default=str(DEFAULT_DATA), help="folder with "
                   "train_val_homographies.json (default: ../shared/data/worldcup2014)")
    p.add_argument("--features", nargs="+", default=["deep", "hog"], help="features to compare")
    p.add_argument("--database", nargs="*", default=[], help="database per feature (same "
                   "order); default: each feature's cached default soccer database")
    p.add_argument("--fallback", help="feature of a second database searched when a frame's "
                   "answer is not trusted (e.g. hog-pca, as `sportscal calibrate` does for "
                   "soccer); default: none, each feature alone")
    p.add_argument("--fallback-database", help="database file of the fallback (default: its "
                                               "cached default soccer database)")
    p.add_argument("--every", type=int, default=1, help="use every k-th frame (default all)")
    p.add_argument("--seed", type=int, default=0, help="corruption seed")
    add_noise_argument(p)


def _iou_pair(h: np.ndarray | None, h_true: np.ndarray) -> tuple[float, float]:
    if h is None:
        return 0.0, 0.0
    return (iou_part(h, h_true, FRAME_SIZE, WORLDCUP_FIELD_RECT),
            iou_whole(h, h_true, WORLDCUP_FIELD_RECT, FRAME_SIZE))


def run(args: argparse.Namespace) -> int:
    path = Path(args.data) / "train_val_homographies.json"
    truth = load_worldcup_homographies(path)
    frames = sorted(truth)[::args.every]
    template = load_template("soccer")
    print(f"WorldCup 2014 training split: {len(frames)} ground-truth homographies ({path})")
    print("IoU in % as mean / median / std")
    for i, name in enumerate(args.features):
        if i < len(args.database):
            db = FeatureDatabase.load(args.database[i])
            feature = db.load_feature()
        else:
            feature = load_feature(name)
            db = load_or_build_default("soccer", feature)
        fallback = None
        if args.fallback and args.fallback != feature.name:
            fb = FeatureDatabase.load(args.fallback_database) if args.fallback_database \
                else load_or_build_default("soccer", args.fallback)
            fallback = Calibrator(fb, fb.load_feature(), template)
        cal = Calibrator(db, feature, template, fallback=fallback)
        runs = [("clean", False, None)] + ([("corrupted", True, None)] if not args.noise else
                                          [(f"noise {lv}", False, lv) for lv in args.noise])
        for condition, corrupt, noise in runs:
            rng = np.random.default_rng(args.seed)
            rows, timings = [], []
            for k in frames:
                h_true = truth[k]
                edges = synthetic_edges(h_true, template, corrupt, rng, noise=noise)
                retrieved = cal.candidates(edges, FRAME_SIZE)[0].homography
                est = cal.calibrate(edges)
                cam_h = est.camera.homography if est.camera is not None else None
                rows.append((*_iou_pair(retrieved, h_true), *_iou_pair(est.homography, h_true),
                             *_iou_pair(cam_h, h_true), est.ok, est.confidence))
                timings.append(est.timing_ms)
            r = np.array(rows, dtype=np.float64)
            with_fallback = "" if fallback is None else f", fallback {fallback.feature.name}"
            label = f"{feature.name} ({len(db)} poses{with_fallback}), {condition}"
            print(f"\n{label}: ok (trusted) {100 * r[:, 6].mean():.1f} % of frames")
            print(f"  {outcome_line(r[:, 2], r[:, 6] > 0)}")
            print(f"  retrieval   IoU_part {stats(r[:, 0])}   IoU_whole {stats(r[:, 1])}")
            print(f"  homography  IoU_part {stats(r[:, 2])}   IoU_whole {stats(r[:, 3])}")
            print(f"  camera      IoU_part {stats(r[:, 4])}   IoU_whole {stats(r[:, 5])}")
            iou, conf = r[:, 2], r[:, 7]
            agree = np.where(iou < 0.8, conf < 0.5, np.where(iou > 0.95, conf >= 0.5, True))
            print(f"  confidence agrees with IoU_part (<0.8 -> <0.5, >0.95 -> >=0.5): "
                  f"{100 * agree.mean():.1f} % of frames ({(iou < 0.8).sum()} below 0.8)")
            print("  " + "\n  ".join(timing_table(timings)))
    return 0
