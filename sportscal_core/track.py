"""Frame-to-frame calibration of one broadcast camera stream.

While the previous frame's camera still aligns, the next frame is refined from it directly
(no retrieval, one pyramid level: a few ms). When it does not (a cut to another camera, a
fast whip pan, a lost stretch), the same frame is relocalised by retrieval. States:

* ``tracking``: refined from the previous frame;
* ``relocalising``: found again by retrieval in this frame;
* ``lost``: no trusted pose in this frame.

The camera centre of a broadcast camera does not move during a match: once enough frames
were tracked with high confidence, their median centre is fixed and only f, pan, tilt and
roll are solved per frame (steadier); with a ``center_file`` it is stored per camera and a
restart starts from it.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .camera import PTZCamera
from .pipeline import Calibrator, CameraEstimate
from .refine import RefineConfig, observe, refine

TRACKING = "tracking"
RELOCALISING = "relocalising"
LOST = "lost"


@dataclass(frozen=True)
class TrackerConfig:
    """Tracking settings."""

    refine: RefineConfig = field(default_factory=lambda: RefineConfig(
        schedule=((1, 3, 1, True),), polish_iterations=1))
    """Refinement from the previous frame: the finest level only."""
    center_frames: int = 25
    """High-confidence frames before the camera centre is fixed (0: never fix it)."""
    center_confidence: float = 0.8
    """Frames at least this confident feed the centre estimate."""
    same_camera_m: float = 5.0
    """A pose whose centre is this far from the fixed centre is another camera (a cut): it
    is tracked with its own centre."""


class Tracker:
    """Calibrates the frames of one camera stream in order (holds the tracking state)."""

    def __init__(self, calibrator: Calibrator, config: TrackerConfig = TrackerConfig(),
                 center: np.ndarray | None = None, center_file: str | Path | None = None):
        self.calibrator, self.config = calibrator, config
        self.center_file = None if center_file is None else Path(center_file)
        """JSON file the fixed centre is stored in once estimated, and read back at start."""
        if center is None and self.center_file is not None and self.center_file.is_file():
            center = load_center(self.center_file)
        self.center = None if center is None else np.asarray(center, dtype=np.float64)
        """Fixed camera centre (m, field frame), once estimated or given."""
        self._previous: PTZCamera | None = None
        self._centers: list[np.ndarray] = []

    @property
    def state(self) -> str:
        """``tracking`` while a previous pose is held, else ``lost``."""
        return TRACKING if self._previous is not None else LOST

    def reset(self) -> None:
        """Forget the previous pose (e.g. on a known cut); the fixed centre is kept."""
        self._previous = None

    def update(self, edges: np.ndarray) -> CameraEstimate:
        """Calibrate the next edge image of the stream."""
        cal = self.calibrator
        t0 = time.perf_counter()
        cal.check_edges(edges)
        if not cal.has_markings(edges):
            self._previous = None
            return CameraEstimate(False, "no field markings", 0.0, None, None,
                                  timing_ms={"total": 1e3 * (time.perf_counter() - t0)},
                                  state=LOST)
        levels = observe(edges, cal.config.refine)
        t1 = time.perf_counter()
        timing = {"observe": 1e3 * (t1 - t0)}
        if self._previous is not None:
            fixed = self.center is not None and np.linalg.norm(
                self._previous.center - self.center) < self.config.same_camera_m
            start = replace(self._previous, center=self.center) if fixed else self._previous
            cfg = replace(self.config.refine, free_center=not fixed)
            a = refine(levels, cal.template, [start], cfg)
            t2 = time.perf_counter()
            est = cal.estimate(a, {**timing, "track": 1e3 * (t2 - t1),
                                   "total": 1e3 * (t2 - t0)}, TRACKING)
            if est.ok:
                return self._accept(est)
            t1 = t2
        a, retrieve_ms = cal.relocalise(edges, levels)
        t2 = time.perf_counter()
        timing.update(retrieve=retrieve_ms, refine=1e3 * (t2 - t1) - retrieve_ms,
                      total=1e3 * (t2 - t0))
        est = cal.estimate(a, timing, RELOCALISING)
        if est.ok:
            return self._accept(est)
        self._previous = None
        return replace(est, state=LOST)

    def _accept(self, est: CameraEstimate) -> CameraEstimate:
        self._previous = est.camera
        if (self.center is None and self.config.center_frames > 0
                and est.confidence >= self.config.center_confidence):
            self._centers.append(est.camera.center)
            if len(self._centers) >= self.config.center_frames:
                self.center = np.median(np.array(self._centers), axis=0)
                if self.center_file is not None:
                    save_center(self.center_file, self.center, len(self._centers))
        return est


def save_center(path: Path, center: np.ndarray, frames: int) -> None:
    """Store a fixed camera centre (m, field frame) as JSON, atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps({"center_m": [float(c) for c in center], "frames": frames}) + "\n")
    tmp.replace(path)


def load_center(path: Path) -> np.ndarray:
    """A camera centre stored by :func:`save_center`; ValueError naming the file if bad."""
    try:
        c = np.asarray(json.loads(path.read_text())["center_m"], dtype=np.float64)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"cannot read camera centre file {path}: {exc}") from exc
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"camera centre file {path}: center_m must be 3 finite numbers")
    return c
