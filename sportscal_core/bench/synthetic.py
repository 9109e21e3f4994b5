"""The paper's synthetic experiment, per camera position of the venue prior: a database at the
position's mean centre (``--database prior``: one database of every position, as the default
database is built), test cameras displaced by |d| up to 10 m from that mean, IoU_part against
|d| for retrieval alone and refined, and a closing table per position (|d| <= 5 m) with the
share of trusted poses placed at the tested position (``VenuePrior.position_of``).

Prints a table per 1 m bin of |d| (all test frames, and the informative ones whose view
determines a camera: at least 3 aligned markings, 1 per line and 2 per curve), how well the
refined camera's own homography agrees with the output homography, and writes a PNG plot
like the paper's Fig. 4.

``--noise LEVEL ...`` repeats the test on edges drawn with the evaluation noise measured on
real detections (``noise``), one table and plot per level, with the shares of right, trusted
and trusted-wrong answers.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from ..calibrator_setup import CalibratorSetup
from ..database import build_database
from ..features import load_feature
from ..fields import available_sports, load_template
from ..metrics import iou_part
from ..mount import Mount
from ..pipeline import Calibrator
from ..prior import DEFAULT_PRIOR, VenuePrior, load_prior
from ..refine import visible_structure
from .common import (FRAME_SIZE, add_common_arguments, add_noise_argument, outcome_line, stats,
                     synthetic_edges, timing_table)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sport", default="soccer", choices=available_sports())
    p.add_argument("--prior", help="venue prior (default: the sport's)")
    p.add_argument("--db-size", type=int, default=10_000, help="database poses (default 10000)")
    p.add_argument("--n", type=int, default=1000, help="test cameras (default 1000)")
    p.add_argument("--max-distance", type=float, default=10.0, help="largest |d|, m")
    p.add_argument("--position", help="camera position of the prior to test (default: "
                                      "every position in turn)")
    p.add_argument("--database", choices=("mean", "prior", "default"), default="mean",
                   help="mean: a database at the tested position's mean centre (the paper's "
                        "experiment); prior: one database (--db-size) of the whole prior, "
                        "every position by its share, that every position is searched in; "
                        "default: the sport's cached default databases (what the product "
                        "searches)")
    p.add_argument("--mount-error", type=float, metavar="M",
                   help="calibrate each test camera with a known mount M m from its true "
                        "centre (random direction; tolerance M): the first frame of a "
                        "surveyed robotic head")
    p.add_argument("--fallback", default="default",
                   help="feature of a second database of the same poses, searched when the "
                        "first answer is not trusted: default (the sport's: hog-pca for "
                        "soccer), a feature name, or none")
    add_common_arguments(p)
    add_noise_argument(p)


def displaced_cameras(position, n: int, max_distance: float, seed: int):
    """Test cameras from a camera position (:class:`~sportscal_core.prior.CameraPosition`)
    with centres at mean + d, |d| ~ U(0, max), random direction (kept above the ground), each
    aiming into the position's view region from its own centre (a centre it cannot aim from
    is drawn again); returns (cameras, |d|)."""
    def displaced(rng: np.random.Generator, k: int) -> np.ndarray:
        direction = rng.normal(size=(k, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        center = position.center_mean + direction * rng.uniform(0, max_distance, k)[:, None]
        center[:, 2] = np.maximum(center[:, 2], 2.0)
        return center

    cams = position.sample(n, seed=seed, center=displaced)
    return cams, np.linalg.norm(cams.center - position.center_mean, axis=1)


def _calibrator(prior: VenuePrior, template, feature, args: argparse.Namespace) -> Calibrator:
    """A calibrator on a database (and the sport's fallback) of ``prior``."""
    t0 = time.perf_counter()
    db = build_database(feature, prior, template, args.db_size, args.seed, progress=True)
    where = ("at the mean centre " + str(np.round(prior.main.center_mean, 2)) + " m"
             if len(prior.positions) == 1 else
             f"of {len(prior.positions)} positions ({', '.join(prior.position_names)})")
    print(f"database: {len(db)} poses {where} ({args.sport}, prior {prior.name}, feature "
          f"{feature.name}), built in {time.perf_counter() - t0:.1f} s")
    name = CalibratorSetup(args.sport, feature=feature.name,
                           fallback=args.fallback).fallback_feature()
    fallback = None
    if name is not None:
        fb = build_database(load_feature(name, args.sport), prior, template, args.db_size,
                            args.seed, progress=True)
        fallback = Calibrator(fb, fb.load_feature(), template)
        print(f"fallback database: {len(fb)} poses (feature {name})")
    return Calibrator(db, feature, template, fallback=fallback)


def run(args: argparse.Namespace) -> int:
    prior = load_prior(args.prior or DEFAULT_PRIOR[args.sport])
    template = load_template(args.sport)
    feature = load_feature(args.feature, args.sport)
    names = [args.position] if args.position else list(prior.position_names)
    unknown = set(names) - set(prior.position_names)
    if unknown:
        raise ValueError(f"prior {prior.name} has no position {sorted(unknown)}; it has "
                         f"{', '.join(prior.position_names)}")
    shared = (_calibrator(prior, template, feature, args) if args.database == "prior"
              else CalibratorSetup(args.sport, prior=args.prior, detector=None,
                                   fallback=args.fallback).loaded()
              if args.database == "default" else None)
    summary = []
    for name in names:
        position = prior.positions[prior.position_names.index(name)]
        print(f"\n#### position {name}: centre {np.round(position.center_mean, 1)} m")
        cal = shared or _calibrator(prior.at_center(name), template, feature, args)
        cams, dist = displaced_cameras(position, args.n, args.max_distance, args.seed + 7)
        for noise in [None] + list(args.noise or []):
            print(f"\n== {'clean edges' if noise is None else f'noise {noise}'} ==")
            rows, timings = _evaluate(cal, cams, dist, template, noise,
                                      np.random.default_rng(args.seed + 11), args.mount_error)
            r = np.array(rows, dtype=np.float64)
            tag = feature.name if cal.fallback is None else \
                f"{feature.name}+{cal.fallback.feature.name}"
            _report(r, timings, args, f"{name}_{tag}", noise)
            near = r[:, 0] <= 5.0
            found = prior.position_of(r[:, 6:9]) == prior.position_names.index(name)
            trusted = near & (r[:, 4] > 0)
            summary.append((name, noise or "clean", int(near.sum()),
                            outcome_line(r[near, 3], r[near, 4] > 0),
                            100 * found[trusted].mean() if trusted.any() else float("nan"),
                            physical_line(r[trusted, 9:13])))
    mount = "" if args.mount_error is None else f", a mount {args.mount_error:g} m off"
    print(f"\n== per position, |d| <= 5 m (database: {args.database}{mount}) ==")
    for name, noise, n, line, found, physical in summary:
        print(f"{name:>16} {noise:>6} {n:5d}: {line}; trusted poses placed at this position "
              f"{found:.1f} %; trusted: {physical}")
    return 0


def physical_line(err: np.ndarray) -> str:
    """Median and p95 of the camera's errors (n, 4: position m, |pan|, |tilt| deg, |focal|
    share)."""
    if not len(err):
        return "no trusted frames"
    med, p95 = np.median(err, axis=0), np.percentile(err, 95, axis=0)
    return (f"position {med[0]:.2f} / {p95[0]:.2f} m, pan {med[1]:.3f} / {p95[1]:.3f} deg, "
            f"tilt {med[2]:.3f} / {p95[2]:.3f} deg, focal {100 * med[3]:.2f} / "
            f"{100 * p95[3]:.2f} % (median / p95)")


def _with_mount(cal: Calibrator, mount: Mount) -> Calibrator:
    """``cal`` (and its fallback) with a known mount."""
    fallback = None if cal.fallback is None else _with_mount(cal.fallback, mount)
    return Calibrator(cal.database, cal.feature, cal.template, cal.config, cal.detector,
                      fallback, mount)


def _evaluate(cal: Calibrator, cams, dist: np.ndarray, template, noise: str | None,
              rng: np.random.Generator, mount_error: float | None = None
              ) -> tuple[list, list]:
    """Per test camera (|d|, informative, retrieval IoU_part, refined IoU_part, ok, camera vs
    output homography IoU_part, the estimated centre x, y, z m, its errors: position m, |pan|,
    |tilt| deg, |focal| share) and the calibrator's timings. ``mount_error``: each camera is
    calibrated with a mount that far (m) from its centre, in a random direction."""
    rect = (0.0, 0.0, template.length, template.width)
    rows, timings = [], []
    for i in range(len(cams)):
        h_true = cams[i].homography
        edges = synthetic_edges(h_true, template, rng=rng, noise=noise)
        informative = visible_structure(template, h_true, FRAME_SIZE) >= 3
        one = cal
        if mount_error is not None:
            off = rng.normal(size=3)
            one = _with_mount(cal, Mount(cams[i].center + mount_error * off / np.linalg.norm(off),
                                         mount_error))
        retrieved = one.candidates(edges, FRAME_SIZE)[0].homography
        est = one.calibrate(edges)
        refined = iou_part(est.homography, h_true, FRAME_SIZE, rect) \
            if est.homography is not None else 0.0
        agree = iou_part(est.camera.homography, est.homography, FRAME_SIZE, rect) \
            if est.camera is not None and est.homography is not None else np.nan
        center = est.camera.center if est.camera is not None else np.full(3, np.nan)
        rows.append((dist[i], informative, iou_part(retrieved, h_true, FRAME_SIZE, rect),
                     refined, est.ok, agree, *center, *camera_errors(est.camera, cams[i])))
        timings.append(est.timing_ms)
    return rows, timings


def camera_errors(cam, truth) -> tuple[float, float, float, float]:
    """(position m, |pan| deg, |tilt| deg, |focal| share) of ``cam`` against ``truth``;
    NaN without a camera."""
    if cam is None:
        return (np.nan,) * 4
    dpan = np.angle(np.exp(1j * (cam.pan - truth.pan)))
    return (float(np.linalg.norm(cam.center - truth.center)), float(np.degrees(abs(dpan))),
            float(np.degrees(abs(cam.tilt - truth.tilt))),
            float(abs(cam.focal_length / truth.focal_length - 1)))


def _report(r: np.ndarray, timings: list, args: argparse.Namespace, tag: str,
            noise: str | None) -> None:
    """Table per 1 m bin, summaries, outcome shares, timings and the plot of one condition."""
    d, info, ret, ref, ok, agree = r.T[:6]
    info, ok = info > 0, ok > 0
    print(f"test cameras: {len(r)} ({info.sum()} informative), |d| drawn uniform in 0..."
          f"{args.max_distance:g} m (again where the camera cannot aim into the view region);"
          f" IoU_part in % as mean / median / std")
    print(f"{'|d| m':>7} {'n':>4} {'retrieval (all)':>23} {'refined (all)':>23} "
          f"{'refined (informative)':>23} {'ok %':>6}")
    edges_bins = np.arange(0, np.ceil(args.max_distance) + 1)
    for lo, hi in zip(edges_bins[:-1], edges_bins[1:]):
        m = (d >= lo) & (d < hi)
        print(f"{lo:3.0f}-{hi:<3.0f} {m.sum():4d} {stats(ret[m]):>23} {stats(ref[m]):>23} "
              f"{stats(ref[m & info]):>23} {100 * ok[m].mean() if m.any() else 0:6.1f}")
    ranges = list(dict.fromkeys(((0, 5), (0, args.max_distance))))   # once when max is 5 m
    for lo, hi in ranges + ([(9, 10)] if args.max_distance >= 10 else []):
        m = (d >= lo) & (d <= hi)
        print(f"|d| {lo:g}-{hi:g} m: retrieval {stats(ret[m])}, refined {stats(ref[m])}, "
              f"refined informative {stats(ref[m & info])}, ok {100 * ok[m].mean():.1f} %, "
              f"IoU of ok frames {stats(ref[m & ok])}")
    has = ~np.isnan(agree)
    print(f"camera vs output homography (IoU_part of the refined camera's own homography "
          f"against the output one, {has.sum()} frames): {stats(agree[has])}")
    print("\n".join(timing_table(timings)))
    for lo, hi in ranges:
        m = (d >= lo) & (d <= hi)
        print(f"|d| {lo:g}-{hi:g} m: {outcome_line(ref[m], ok[m])}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    suffix = "" if noise is None else f"_noise_{noise}"
    png = out / f"synthetic_{args.sport}_{tag}{suffix}.png"
    cv2.imwrite(str(png), plot_bins(d, ret, ref, edges_bins))
    print(f"plot: {png}")


def plot_bins(d: np.ndarray, ret: np.ndarray, ref: np.ndarray, bins: np.ndarray) -> np.ndarray:
    """A Fig.-4-style plot (mean +- std of IoU_part per |d| bin; blue retrieval, red
    refined) drawn with OpenCV."""
    w, h, m = 640, 400, 50
    img = np.full((h, w, 3), 255, np.uint8)
    cv2.rectangle(img, (m, m // 2), (w - m // 2, h - m), (0, 0, 0), 1)

    def xy(x: float, y: float) -> tuple[int, int]:
        return (int(m + (w - 1.5 * m) * x / bins[-1]),
                int(h - m - (h - 1.5 * m) * max(y - 0.5, 0.0) / 0.5))

    for y in (0.5, 0.6, 0.7, 0.8, 0.9, 1.0):
        cv2.putText(img, f"{y:.1f}", (5, xy(0, y)[1] + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    (0, 0, 0), 1)
    for x in bins:
        cv2.putText(img, f"{x:g}", (xy(x, 0.5)[0] - 4, h - m + 15), cv2.FONT_HERSHEY_SIMPLEX,
                    0.4, (0, 0, 0), 1)
    cv2.putText(img, "camera distance |d| (m)", (w // 2 - 80, h - 10), cv2.FONT_HERSHEY_SIMPLEX,
                0.5, (0, 0, 0), 1)
    cv2.putText(img, "IoU_part: blue retrieval, red refined", (m + 10, m), cv2.FONT_HERSHEY_SIMPLEX,
                0.5, (0, 0, 0), 1)
    centres = 0.5 * (bins[:-1] + bins[1:])
    for values, color, off in ((ret, (255, 0, 0), -0.08), (ref, (0, 0, 255), 0.08)):
        pts = []
        for c, lo, hi in zip(centres, bins[:-1], bins[1:]):
            v = values[(d >= lo) & (d < hi)]
            if v.size == 0:
                continue
            mean, std = v.mean(), v.std()
            cv2.line(img, xy(c + off, mean - std), xy(c + off, min(mean + std, 1.0)), color, 1)
            pts.append(xy(c + off, mean))
        if len(pts) > 1:
            cv2.polylines(img, [np.array(pts, np.int32)], False, color, 2, cv2.LINE_AA)
    return img
