"""Real broadcast footage: trusted share, states, refusals, timings, an image check, contact sheets.

``sportscal bench footage [SOURCES...]``: SOURCES are manifest ids, clips, stills or folders
(default: every materialised manifest source of ``--split``; `sportscal footage fetch` brings
them). Clips run as one camera stream through the tracker (as ``sportscal calibrate`` does on a
video); stills one by one. Per source it prints frames, trusted share, states, refusals by
reason, detector and calibrator ms, and for trusted poses:

* the image check (``image_support``: the share of template points on a thin bright ridge of
  the frame itself, found without the detector): the share of trusted poses whose support is
  at least ``--min-support``;
* for a clip, how far the trusted poses' centres lie from the clip's median centre (its
  commonest camera kind: a broadcast camera does not move, so a pose over
  :data:`FAR_CENTER_M` off is at the far end of the centre-zoom trade-off, whatever its
  homography; a clip that cuts between cameras of one kind spreads by their distance);
* per camera kind, where the frames have more than one (a clip's ``shots`` in the manifest,
  by eye: main camera, close-ups, replays): frames and trusted share (close-ups, crowd and
  replay shots must have none);
* where the source has labelled keypoints, IoU_part against the labels' homography: the share
  of frames right (>= 0.95 by default), the trusted wrong (< 0.8) and the mean.

A contact sheet per source (``--sheets DIR``, PNG) shows sampled frames with the template drawn
under the pose (green: trusted, red: refused, with the reason) and the detector's edges beside;
``<split>_<source>.jsonl`` beside it holds every frame's outcome.
The held-out split is reported apart and must not be used for tuning.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..calibrator_setup import CalibratorSetup, add_fallback_arguments
from ..camera import REFERENCE_WIDTH_PX, PTZCamera
from ..camera_fit import fit_camera
from ..fields import available_sports, load_template
from ..footage.cameras import plausible
from ..footage.frames import frame_paths, is_video, read_frames
from ..footage.manifest import MANIFEST, SPLITS, Source, load_manifest
from ..footage.materialise import source_dir
from ..image_support import frame_support
from ..metrics import iou_part
from ..overlay import draw_overlay
from ..pipeline import CameraEstimate
from ..track import Tracker

RIGHT_IOU = 0.95
WRONG_IOU = 0.8
MIN_SUPPORT = 0.2
"""Image check pass mark. On the dev part of the labelled Eagle stills the labels' own poses
score a median of 0.54 (5th percentile 0.23), the same poses moved 2 m a median of 0.05 (95th
percentile 0.14)."""
SHEET_TILES = 24
UNLABELLED = "unlabelled"
"""Camera kind of a source given as a path (the manifest's sources name theirs)."""


@dataclass
class FrameResult:
    """One frame's outcome."""

    name: str
    ok: bool
    state: str
    reason: str
    confidence: float
    detect_ms: float
    calibrate_ms: float
    support: float | None = None
    iou: float | None = None
    """IoU_part of the best answer (trusted or not) against the labels, when labelled."""
    position: str = ""
    """The camera position the estimate names."""
    true_position: str | None = None
    """The prior's position nearest the labels' camera (a PTZ fit of their homography)."""
    camera: str = ""
    """The camera kind of the frame's shot (the manifest's ``shots`` or ``camera``)."""
    pose: dict | None = None
    """The estimate's camera (trusted or not): focal length (px of a 1280-wide frame), pan,
    tilt and horizon roll (deg), centre (m, field frame); None without one."""


def pose_record(camera: PTZCamera | None) -> dict | None:
    """:attr:`FrameResult.pose` of a camera."""
    if camera is None:
        return None
    f = camera.focal_length * REFERENCE_WIDTH_PX / camera.image_size[0]
    return {"focal_px_1280": round(float(f), 1),
            "pan_deg": round(float(np.degrees(camera.pan)), 3),
            "tilt_deg": round(float(np.degrees(camera.tilt)), 3),
            "roll_deg": round(float(np.degrees(camera.horizon_roll)), 3),
            "center_m": [round(float(v), 2) for v in camera.center]}


@dataclass
class BenchSource:
    """What to run: files, how to split them, their sport."""

    name: str
    path: Path
    sport: str
    split_of: Callable[[int], str]
    """``dev`` or ``held_out`` of the i-th still (a clip: of index 0)."""
    frames: tuple[int, int, int] | None = None
    labels: Path | None = None
    camera_of: Callable[[int], str] = lambda frame: UNLABELLED
    """The camera kind of a clip's frame number (a still's: of 0)."""
    results: list[FrameResult] = field(default_factory=list)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("sources", nargs="*", help="manifest ids, clips, stills or folders "
                                              "(default: the manifest's materialised sources)")
    p.add_argument("--manifest", default=str(MANIFEST))
    p.add_argument("--split", choices=SPLITS + ("all",), default="dev",
                   help="which part of manifest sources to run (default: dev)")
    p.add_argument("--sport", choices=available_sports(), default="soccer",
                   help="sport of SOURCES given as paths (manifest ids carry their own)")
    p.add_argument("--detector", help="marking detector (default: each source's sport's, "
                                      "DEFAULT_DETECTOR)")
    p.add_argument("--database", help="feature-pose database (default: the sport's cached one)")
    add_fallback_arguments(p)
    p.add_argument("--max-frames", type=int, default=0, help="at most this many frames a "
                                                             "source (0: all)")
    p.add_argument("--min-support", type=float, default=MIN_SUPPORT,
                   help=f"image check pass mark (default {MIN_SUPPORT})")
    p.add_argument("--sheets", default="results/footage", help="folder for contact sheets")


def _resolve(args: argparse.Namespace) -> list[BenchSource]:
    manifest = {s.id: s for s in load_manifest(args.manifest)}
    wanted = args.sources or list(manifest)
    out = []
    for spec in wanted:
        if spec in manifest:
            s: Source = manifest[spec]
            folder = source_dir(s)
            path = folder / Path(s.path).name if not s.is_folder else folder
            if not path.exists():
                if args.sources:
                    raise FileNotFoundError(f"{spec}: not materialised at {path}; run "
                                            "`sportscal footage fetch`")
                continue
            out.append(BenchSource(s.id, path, s.sport, s.frame_split, s.frames,
                                   folder / "labels" if s.labels else None, s.camera_of))
        else:
            path = Path(spec)
            if not path.exists():
                raise FileNotFoundError(f"no such manifest id, clip, still or folder: {spec}")
            out.append(BenchSource(path.name, path, args.sport, lambda i: "dev"))
    return out


def _sample_ids(n: int, k: int) -> set[int]:
    return set(np.unique(np.linspace(0, n - 1, min(n, k)).round().astype(int)).tolist())


def _tile(image: np.ndarray, edges: np.ndarray, est: CameraEstimate, template, caption: str,
          ok: bool) -> np.ndarray:
    """Frame with the pose's template (green trusted, red refused) | edges; 640x180 px."""
    colour = (0, 220, 0) if ok else (0, 0, 255)
    frame = image if est.homography is None else draw_overlay(image, est.homography, template,
                                                              colour)
    left = cv2.resize(frame, (320, 180), interpolation=cv2.INTER_AREA)
    right = cv2.cvtColor(cv2.resize(edges, (320, 180), interpolation=cv2.INTER_AREA),
                         cv2.COLOR_GRAY2BGR)
    tile = np.hstack([left, right])
    cv2.rectangle(tile, (0, 0), (639, 15), (0, 0, 0), -1)
    cv2.putText(tile, caption[:90], (3, 11), cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1,
                cv2.LINE_AA)
    return tile


def _sheet(tiles: list[np.ndarray], path: Path) -> None:
    if not tiles:
        return
    cols = 3
    blank = np.zeros_like(tiles[0])
    tiles = tiles + [blank] * (-len(tiles) % cols)
    rows = [np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)]
    cv2.imwrite(str(path), np.vstack(rows))


def _run_source(src: BenchSource, cal, args: argparse.Namespace, split: str) -> list[FrameResult]:
    template = cal.template
    files = frame_paths(src.path)
    video = any(is_video(f) for f in files)
    if video and src.split_of(0) != split:
        return []
    paths = [f for i, f in enumerate(files) if video or src.split_of(i) == split]
    tracker = Tracker(cal) if video else None
    results: list[FrameResult] = []
    stream = (fr for f in paths for fr in read_frames(f, src.frames, src.labels))
    records = []
    for n, fr in enumerate(stream):
        if args.max_frames and n >= args.max_frames:
            break
        t0 = time.perf_counter()
        try:
            det = cal.detector.detect(fr.image)
            t1 = time.perf_counter()
            est = (tracker.update(det.edges, fr.image) if tracker
                   else cal.check_image(cal.calibrate(det.edges), fr.image))
        except ValueError as exc:
            results.append(FrameResult(fr.name, False, "refused", str(exc), 0.0, 0.0, 0.0,
                                       camera=src.camera_of(fr.index)))
            continue
        t2 = time.perf_counter()
        r = FrameResult(fr.name, est.ok, est.state if tracker else "single", est.reason,
                        est.confidence, 1e3 * (t1 - t0), 1e3 * (t2 - t1), position=est.position,
                        true_position=_labels_position(cal, fr),
                        camera=src.camera_of(fr.index), pose=pose_record(est.camera))
        if est.ok:
            r.support = frame_support(fr.image, est.homography, template)
        if fr.truth is not None and est.homography is not None:
            r.iou = iou_part(est.homography, fr.truth, (fr.image.shape[1], fr.image.shape[0]),
                             (0.0, 0.0, template.length, template.width))
        elif fr.truth is not None:
            r.iou = 0.0
        results.append(r)
        records.append((fr, det.edges, est, r))
    keep = _sample_ids(len(records), SHEET_TILES)
    tiles = []
    for i, (fr, edges, est, r) in enumerate(records):
        if i not in keep:
            continue
        cap = (f"{fr.name} {r.state} " + (f"TRUSTED {r.position}" if r.ok else r.reason)
               + f" c={r.confidence:.2f}"
               + (f" sup={r.support:.2f}" if r.support is not None else "")
               + (f" iou={r.iou:.2f}" if r.iou is not None else ""))
        tiles.append(_tile(fr.image, edges, est, template, cap, r.ok))
    sheets = Path(args.sheets)
    sheets.mkdir(parents=True, exist_ok=True)
    _sheet(tiles, sheets / f"{split}_{src.name}.png")
    with open(sheets / f"{split}_{src.name}.jsonl", "w") as f:
        f.writelines(json.dumps(dataclasses.asdict(r)) + "\n" for r in results)
    return results


def _labels_position(cal, fr) -> str | None:
    """The position of the calibrator's prior nearest the camera of a frame's labels (None
    where they fix no plausible camera: :func:`~sportscal_core.footage.cameras.plausible`)."""
    if fr.truth is None:
        return None
    try:
        cam = fit_camera(fr.truth, (fr.image.shape[1], fr.image.shape[0]))
    except ValueError:
        return None
    if not plausible(cam):
        return None
    field = (cal.template.length, cal.template.width)
    return cal.prior.position_names[int(cal.prior.position_of(cam.center, field)[0])]


FAR_CENTER_M = 5.0
"""A trusted pose whose centre lies this far from its clip's median centre is counted: a
broadcast camera does not move, so such a pose sits at the far end of the centre-zoom
trade-off (its homography may still fit)."""


def center_spread(results: list[FrameResult]) -> str | None:
    """The line on the trusted poses' centres of one clip's camera (the clip's commonest
    camera kind): their median and p95 distance (m) from the median centre and how many lie
    over :data:`FAR_CENTER_M` from it; None with fewer than two such poses."""
    if not results:
        return None
    kind = Counter(r.camera for r in results).most_common(1)[0][0]
    centres = np.array([r.pose["center_m"] for r in results
                        if r.ok and r.pose is not None and r.camera == kind])
    if len(centres) < 2:
        return None
    d = np.linalg.norm(centres - np.median(centres, axis=0), axis=1)
    return (f"  trusted centres ({kind} camera): {np.median(d):.2f} m median, "
            f"{np.percentile(d, 95):.2f} m p95 from the clip's median centre; "
            f"{int(np.sum(d > FAR_CENTER_M))} of {len(d)} over {FAR_CENTER_M:g} m")


def summarise(name: str, results: list[FrameResult], min_support: float,
              clip: bool = False) -> list[str]:
    """The printed lines of one source (or a total); ``clip``: the frames are one clip's, in
    order (its trusted centres are summed up, :func:`center_spread`)."""
    n = len(results)
    if n == 0:
        return [f"{name}: no frames"]
    ok = [r for r in results if r.ok]
    states = Counter(r.state for r in results)
    reasons = Counter(r.reason for r in results if not r.ok)
    det = np.array([r.detect_ms for r in results])
    calms = np.array([r.calibrate_ms for r in results])
    sup = np.array([r.support for r in ok])
    lines = [f"{name}: {n} frames, trusted {len(ok)} ({100 * len(ok) / n:.1f} %)",
             "  states: " + ", ".join(f"{k} {v}" for k, v in states.most_common()),
             "  refused: " + (", ".join(f"{k} {v}" for k, v in reasons.most_common()) or "none"),
             f"  detect ms p50 {np.median(det):.1f} p95 {np.percentile(det, 95):.1f}; "
             f"calibrate ms p50 {np.median(calms):.1f} p95 {np.percentile(calms, 95):.1f}"]
    if ok:
        lines.append(f"  image check: {100 * np.mean(sup >= min_support):.1f} % of trusted "
                     f"poses pass (support >= {min_support}; median {np.median(sup):.2f})")
    spread = center_spread(results) if clip else None
    if spread:
        lines.append(spread)
    cameras = Counter(r.camera for r in results)
    if len(cameras) > 1:
        for camera, count in cameras.most_common():
            trusted = sum(r.ok for r in results if r.camera == camera)
            lines.append(f"  camera {camera}: {count} frames, trusted {trusted} "
                         f"({100 * trusted / count:.1f} %)")
    labelled = [r for r in results if r.iou is not None]
    if labelled:
        iou = np.array([r.iou for r in labelled])
        tw = sum(1 for r in labelled if r.ok and r.iou < WRONG_IOU)
        ti = np.array([r.iou for r in labelled if r.ok])
        lines.append(f"  labelled {len(labelled)}: best answer right (IoU_part >= {RIGHT_IOU}) "
                     f"{100 * np.mean(iou >= RIGHT_IOU):.1f} %, mean IoU_part {100 * iou.mean():.1f}"
                     f"; trusted {len(ti)}, their mean IoU_part "
                     f"{100 * ti.mean() if len(ti) else float('nan'):.1f}, trusted wrong "
                     f"(< {WRONG_IOU}) {tw}")
        for where in sorted({r.true_position for r in labelled if r.true_position}):
            at = [r for r in labelled if r.true_position == where]
            iou = np.array([r.iou for r in at])
            ok = np.array([r.ok for r in at])
            placed = sum(r.ok and r.position == where for r in at)
            lines.append(f"    labels' camera at {where}: {len(at)} frames, trusted "
                         f"{100 * ok.mean():.1f} %, best answer right "
                         f"{100 * np.mean(iou >= RIGHT_IOU):.1f} %, trusted wrong "
                         f"(< {WRONG_IOU}) {int(np.sum(ok & (iou < WRONG_IOU)))}, trusted and "
                         f"placed at {where} {placed}")
    return lines


def run(args: argparse.Namespace) -> int:
    sources = _resolve(args)
    if not sources:
        raise ValueError("no footage: run `sportscal footage fetch` or give SOURCES")
    splits = SPLITS if args.split == "all" else (args.split,)
    setups: dict[str, object] = {}
    for split in splits:
        everything: list[FrameResult] = []
        print(f"== {split} ==")
        for src in sources:
            if src.sport not in setups:
                kw = {"detector": args.detector} if args.detector else {}
                setups[src.sport] = CalibratorSetup(
                    src.sport, database=args.database, fallback=args.fallback,
                    fallback_database=args.fallback_database, **kw).loaded()
            res = _run_source(src, setups[src.sport], args, split)
            if not res:
                continue
            everything += res
            clip = any(r.state != "single" for r in res)
            print("\n".join(summarise(f"{src.name} ({src.sport})", res, args.min_support,
                                       clip)))
        print("\n".join(summarise(f"total {split}", everything, args.min_support)))
    print(f"contact sheets: {args.sheets}/")
    return 0
