"""``sportscal calibrate``: images (RGB frames or edge images) in, JSON lines out."""
from __future__ import annotations

import argparse
import glob
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cv2

from ..calibrator_setup import (CalibratorSetup, add_fallback_arguments, add_mount_arguments,
                                mount_from_arguments)
from ..features import FEATURE_NAMES
from ..fields import available_sports
from ..pipeline import with_detect_time
from ..results import estimate_to_json
from ..track import Tracker

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".m4v", ".ts")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="calibrate images, one JSON object per frame",
                       description="Calibrate each image (files, folders or globs) and write "
                                   "one JSON object per frame (JSON lines).")
    p.add_argument("inputs", nargs="+", help="image files, folders or glob patterns")
    p.add_argument("--edges", action="store_true",
                   help="inputs are edge images (white markings on black), not RGB frames")
    p.add_argument("--sport", default="soccer", choices=available_sports())
    p.add_argument("--prior", help="venue prior name or YAML (default: the sport's)")
    p.add_argument("--database", help="feature-pose database (.npz); default: the bundled or "
                                      "cached default of the sport (built on first use)")
    p.add_argument("--feature", help=f"{' | '.join(FEATURE_NAMES)} | weights.pt (without "
                                     "--database; default: the sport's, see DEFAULT_FEATURE)")
    add_fallback_arguments(p)
    add_mount_arguments(p)
    p.add_argument("--center-file", help="with a stream: JSON file of the cameras' fixed centres, "
                                         "read at start and written as they are estimated")
    p.add_argument("--detector", default="default",
                   help="marking detector for RGB frames (default: the sport's, "
                        "DEFAULT_DETECTOR: classical for every sport)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes (default 1)")
    p.add_argument("--sequence", action="store_true",
                   help="the inputs are one camera stream in order: track frame to frame "
                        "(video files are always read as a stream)")
    p.add_argument("--output", "-o", help="JSON-lines file (default: stdout)")
    p.set_defaults(run=run)


def expand_inputs(specs: list[str]) -> list[str]:
    """Files, folders (their images, sorted) and globs, in the order given; missing -> error."""
    paths: list[str] = []
    for spec in specs:
        if os.path.isdir(spec):
            paths += sorted(str(p) for p in Path(spec).iterdir()
                            if p.suffix.lower() in IMAGE_SUFFIXES + VIDEO_SUFFIXES)
        elif any(c in spec for c in "*?["):
            paths += sorted(glob.glob(spec))
        elif os.path.isfile(spec):
            paths.append(spec)
        else:
            raise FileNotFoundError(f"no such image, folder or glob match: {spec}")
    if not paths:
        raise ValueError(f"no images found in {' '.join(specs)}")
    return paths


_worker: CalibratorSetup | None = None


def _init_worker(setup: CalibratorSetup) -> None:
    global _worker
    _worker = setup.loaded()


def _calibrate_one(args: tuple[str, bool]) -> dict:
    path, edges = args
    assert _worker is not None
    flag = cv2.IMREAD_GRAYSCALE if edges else cv2.IMREAD_COLOR
    img = cv2.imread(path, flag)
    if img is None or img.size == 0:
        return {"image": path, "ok": False, "sport": _worker.sport,
                "reason": "cannot read image"}
    try:
        est = _worker.calibrate(img) if edges else _worker.calibrate_frame(img)
    except ValueError as exc:
        return {"image": path, "ok": False, "sport": _worker.sport, "reason": str(exc)}
    return estimate_to_json(path, _worker.sport, est)


def _stream_frames(paths: list[str], edges: bool):
    """(name, image or None) of each frame in order; video files frame by frame."""
    for path in paths:
        if Path(path).suffix.lower() in VIDEO_SUFFIXES:
            cap = cv2.VideoCapture(path)
            if not cap.isOpened():
                raise ValueError(f"cannot open video: {path}")
            index = 0
            while True:
                ok, frame = cap.read()
                if not ok:
                    break
                yield f"{path}#{index}", (cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if edges
                                          else frame)
                index += 1
            cap.release()
        else:
            img = cv2.imread(path, cv2.IMREAD_GRAYSCALE if edges else cv2.IMREAD_COLOR)
            yield path, (img if img is not None and img.size else None)


def _check_videos(paths: list[str]) -> None:
    """ValueError for a video OpenCV cannot open, before any output file is created."""
    for path in paths:
        if Path(path).suffix.lower() in VIDEO_SUFFIXES:
            cap = cv2.VideoCapture(path)
            opened = cap.isOpened()
            cap.release()
            if not opened:
                raise ValueError(f"cannot open video: {path}")


def _run_sequence(setup: CalibratorSetup, paths: list[str], edges: bool, out,
                  center_file: str | None = None) -> None:
    """Track the frames as one stream (fixed centres kept in ``center_file``, if given)."""
    cal = setup.loaded()
    tracker = Tracker(cal, center_file=center_file)
    for name, img in _stream_frames(paths, edges):
        if img is None:
            r = {"image": name, "ok": False, "sport": cal.sport, "reason": "cannot read image"}
        else:
            try:
                if edges:
                    est = tracker.update(img)
                else:
                    detection = cal.detector.detect(img)
                    est = with_detect_time(tracker.update(detection.edges, img), detection)
                r = estimate_to_json(name, cal.sport, est)
            except ValueError as exc:
                r = {"image": name, "ok": False, "sport": cal.sport, "reason": str(exc)}
        out.write(json.dumps(r) + "\n")
        out.flush()


def run(args: argparse.Namespace) -> int:
    paths = expand_inputs(args.inputs)
    if args.workers < 1:
        raise ValueError("--workers must be at least 1")
    setup = CalibratorSetup(args.sport, args.prior, args.database, args.feature,
                            None if args.edges else args.detector,
                            fallback=args.fallback, fallback_database=args.fallback_database,
                            mount=mount_from_arguments(args))
    setup.check()  # fail fast (missing database, unknown feature) before any work
    _check_videos(paths)
    out = open(args.output, "w") if args.output else sys.stdout
    jobs = [(p, args.edges) for p in paths]
    sequence = args.sequence or any(Path(p).suffix.lower() in VIDEO_SUFFIXES for p in paths)
    try:
        if sequence:
            _run_sequence(setup, paths, args.edges, out, args.center_file)
            return 0
        if args.workers == 1:
            _init_worker(setup)
            results = map(_calibrate_one, jobs)
        else:
            pool = ProcessPoolExecutor(args.workers, initializer=_init_worker, initargs=(setup,))
            results = pool.map(_calibrate_one, jobs, chunksize=4)
        for r in results:
            out.write(json.dumps(r) + "\n")
            out.flush()
    finally:
        if args.output:
            out.close()
    return 0
