"""Synthetic match sequences through the tracker: camera operators panning, tilting and
zooming after a moving point of interest, hard cuts to another camera and back.

Prints IoU_part over all frames, the share of cuts whose first frame is right (IoU_part >=
0.95), trusted poses that are wrong (IoU_part < 0.8 with ok), pan/tilt jitter (std of the
frame-to-frame change of estimate - truth, raw and smoothed), time per frame by state, how
far the fixed-centre estimate is from the truth, and per camera the physical errors of the
trusted poses after the camera's first 25 trusted frames (:mod:`.physical`: position, pan,
tilt, focal length, median and p95, beside the poses' own sigma).

``--noise LEVEL ...`` runs the same sequences again on edges drawn with the evaluation noise
measured on real detections (``noise``), the figures printed per level.
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from ..camera import PTZCamera
from ..calibrator_setup import CalibratorSetup, add_fallback_arguments
from ..metrics import iou_part
from ..prior import load_prior
from ..smooth import PtzSmoother
from ..track import TRACKING, Tracker
from .common import (FRAME_SIZE, add_noise_argument, describe_databases, outcome_line,
                     synthetic_edges)
from .physical import PhysicalErrors

FPS = 25.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--database", help="database file (default: the soccer default)")
    p.add_argument("--feature", help="feature of the default database (default: the sport's)")
    add_fallback_arguments(p)
    p.add_argument("--sequences", type=int, default=4, help="sequences (default 4)")
    p.add_argument("--frames", type=int, default=250, help="frames per sequence (default 250)")
    p.add_argument("--seed", type=int, default=0)
    add_noise_argument(p)


def operator_path(rng: np.random.Generator, n: int, center: np.ndarray, prior) -> list:
    """Cameras following a point of interest that wanders over the pitch (smooth)."""
    phase = rng.uniform(0, 2 * math.pi, 4)
    freq = rng.uniform(0.05, 0.25, 4)
    cams = []
    for i in range(n):
        t = i / FPS
        target = np.array([52.5 + 40 * math.sin(freq[0] * t + phase[0]),
                           34.0 + 25 * math.sin(freq[1] * t + phase[1])])
        d = target - center[:2]
        pan = math.atan2(d[0], d[1])
        tilt = -math.atan2(center[2], np.linalg.norm(d))
        f = float(np.clip(2500 + 1500 * math.sin(freq[2] * t + phase[2]), *prior.focal_range))
        cams.append(PTZCamera(f, pan, tilt, center, FRAME_SIZE))
    return cams


def run(args: argparse.Namespace) -> int:
    prior = load_prior("worldcup").main
    cal = CalibratorSetup("soccer", database=args.database, feature=args.feature, detector=None,
                          fallback=args.fallback,
                          fallback_database=args.fallback_database).loaded()
    for noise in [None] + list(args.noise or []):
        print(f"\n== {'clean edges' if noise is None else f'noise {noise}'} ==")
        _sequences(cal, prior, args, noise)
    return 0


def _sequences(cal, prior, args: argparse.Namespace, noise: str | None) -> None:
    """Track ``args.sequences`` sequences (the same for every ``noise``) and print the figures."""
    template = cal.template
    rng = np.random.default_rng(args.seed)
    noise_rng = np.random.default_rng(args.seed + 1)
    rect = (0.0, 0.0, template.length, template.width)
    ious, oks, states, ms, cut_first, wrong_trusted, jit_raw, jit_smooth, center_err = \
        [], [], [], [], [], 0, [], [], []
    physical = PhysicalErrors()
    for s in range(args.sequences):
        main_c = rng.normal(prior.center_mean, prior.center_std)
        other_c = rng.normal(prior.center_mean, prior.center_std)
        main, other = (operator_path(rng, args.frames, c, prior) for c in (main_c, other_c))
        cut_at = set(range(args.frames // 3, args.frames, args.frames // 3))
        tracker, smoother = Tracker(cal), PtzSmoother()
        physical.new_stretch()
        on_main, err_raw, err_smooth, segments = True, [], [], []
        for i in range(args.frames):
            if i in cut_at:
                on_main = not on_main
                smoother.reset()
                segments += [err_raw, err_smooth]
                err_raw, err_smooth = [], []
            cam = (main if on_main else other)[i]
            est = tracker.update(synthetic_edges(cam.homography, template, rng=noise_rng,
                                                 noise=noise))
            iou = iou_part(est.homography, cam.homography, FRAME_SIZE, rect) \
                if est.homography is not None else 0.0
            ious.append(iou)
            physical.add("main" if on_main else "other", est, cam)
            oks.append(est.ok)
            states.append(est.state)
            ms.append(est.timing_ms["total"])
            if i in cut_at:
                cut_first.append(iou >= 0.95 and est.ok)
            if est.ok and iou < 0.8:
                wrong_trusted += 1
            if est.ok:
                sm = smoother.update(i / FPS, est.camera.pan, est.camera.tilt,
                                     est.camera.focal_length, est.confidence)
                err_raw.append((est.camera.pan - cam.pan, est.camera.tilt - cam.tilt))
                err_smooth.append((sm.pan - cam.pan, sm.tilt - cam.tilt))
            if i == 99 and tracker.center is not None:
                center_err.append(float(np.linalg.norm(tracker.center - main_c)))
        segments += [err_raw, err_smooth]
        for k, seg in enumerate(segments):  # jitter within each shot, not across cuts
            if len(seg) > 2:
                (jit_raw if k % 2 == 0 else jit_smooth).append(
                    np.std(np.diff(np.degrees(seg), axis=0), axis=0))
    ious, ms = np.array(ious), np.array(ms)
    tracking = np.array([st == TRACKING for st in states])
    print(f"{args.sequences} sequences x {args.frames} frames (1280x720, {FPS:g} fps), "
          f"{describe_databases(cal)}")
    print(f"IoU_part mean {100 * ious.mean():.2f} %, median {100 * np.median(ious):.2f} %")
    print(outcome_line(ious, np.array(oks)))
    print("states: " + ", ".join(f"{k} {states.count(k)}" for k in sorted(set(states))))
    print(f"cuts: first frame right (IoU_part >= 0.95, trusted) in {sum(cut_first)} of "
          f"{len(cut_first)}; trusted poses with IoU_part < 0.8: {wrong_trusted}")
    print(f"jitter (std of frame-to-frame change of estimate - truth), deg: raw pan "
          f"{np.mean([j[0] for j in jit_raw]):.4f} tilt {np.mean([j[1] for j in jit_raw]):.4f}; "
          f"smoothed pan {np.mean([j[0] for j in jit_smooth]):.4f} tilt "
          f"{np.mean([j[1] for j in jit_smooth]):.4f}")
    print(f"ms per frame: tracking median {np.median(ms[tracking]):.1f}, p95 "
          f"{np.percentile(ms[tracking], 95):.1f}; other states median "
          f"{np.median(ms[~tracking]) if (~tracking).any() else float('nan'):.1f}")
    print(f"fixed-centre error after 100 frames: "
          f"{', '.join(f'{e:.2f}' for e in center_err) or 'not fixed'} m")
    for line in physical.lines():
        print(f"physical, {line}")
