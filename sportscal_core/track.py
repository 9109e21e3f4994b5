"""Frame-to-frame calibration of one broadcast camera stream.

While the previous frame's camera still aligns, the next frame is refined from it directly
(no retrieval, one pyramid level: a few ms). When it does not (a cut to another camera, a
fast whip pan, a lost stretch), the same frame is relocalised by retrieval. States:

* ``tracking``: refined from the previous frame;
* ``relocalising``: found again by retrieval in this frame;
* ``lost``: no trusted pose in this frame. The last trusted pose is still kept for up to
  ``hold_frames`` such frames, and the next frame is tracked from it first.

A tracked frame close to the last trusted pose is trusted on fewer markings than a single
frame needs (a centre circle and the halfway line alone are ambiguous in one frame, not in a
shot whose earlier frames showed more), and despite the wrong-lines check (a far touchline
lost against the boards while board edges or a net line stand unexplained: small steps from
a right pose do not jump a line; a relocalised frame still has to pass it): the rule is
:meth:`~sportscal_core.trust.TrustRules.judge_tracked`.

The centre of a broadcast camera does not move during a match, and a programme cuts between
a few such cameras. Once enough frames of one camera were tracked (and trusted), one centre
is fitted to all of them (:mod:`~sportscal_core.center_fit`: in one
frame centre, pan and zoom trade off, over frames at other pan, tilt and zoom they do not)
and fixed for that camera; from then on its frames, tracked or relocalised (a cut back to
it), solve only f, pan, tilt and roll, and its confident frames keep being collected and the
centre fitted again every ``center_refit_frames``. With a ``center_file`` the fixed centres
are stored (after every fit) and a restart starts from them.
"""
from __future__ import annotations

import json
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .camera import PTZCamera
from .camera_fit import fit_camera
from .center_fit import CenterSamples
from .pipeline import DATABASE, LINES, Calibrator, CameraEstimate
from .refine import Alignment, DistancePyramid, RefineConfig, observe, refine

TRACKING = "tracking"
RELOCALISING = "relocalising"
LOST = "lost"
SAME_COST = 0.01
"""Robust-cost margin (of 1) within which a known camera's fixed centre explains a
relocalised frame as well as a free centre does."""
SAME_CENTER_M = 1.0
"""A camera's first fitted centre this close to a fixed one is that camera's (fitted centres
are within about 0.5 m of the truth, a programme's cameras metres apart)."""


@dataclass(frozen=True)
class TrackerConfig:
    """Tracking settings."""

    refine: RefineConfig = field(default_factory=lambda: RefineConfig(
        schedule=((1, 2, 1, True),), polish_iterations=1, max_model_points=(100, 400),
        max_observed_points=(100, 800)))
    """Refinement from the previous frame: the finest level only."""
    center_frames: int = 25
    """Frames (at least ``center_confidence``) of one camera, with no trusted relocalisation
    between them, before its centre is fitted and fixed (0: never fix centres)."""
    center_refit_frames: int = 25
    """A fixed centre is fitted again after every this many more such frames of its camera
    (0: never)."""
    center_confidence: float = 0.5
    """Frames at least this confident feed the centre estimate. 0.5, the trust threshold:
    on the bundled bag (classical detector) 0.6 left the centre free 20 frames longer and
    0.8 never fixed it."""
    center_fit_lag_frames: int = 5
    """A centre fit runs in a thread beside tracking (the alignment kernels release the GIL)
    on the frames kept so far; its centre is taken this many frames later, waiting for it
    if need be, so that results do not depend on timing (0: in the frame that starts it)."""
    same_camera_m: float = 5.0
    """A pose whose centre is within this distance of a fixed centre is that camera's."""
    anchor_frames: int = 12
    """A stream is anchored (:meth:`TrustRules.judge_tracked`) for this many frames after a
    pose trusted on full confidence (0: never; tracked poses then need full confidence)."""
    search_known_center: bool = True
    """In a lost stretch, search in turn at the fixed centre of the camera trusted last as
    well, as a mount (:meth:`Calibrator.at_center`), with the fallback and the line
    hypotheses (:meth:`Tracker._searches`): a cut back to a steep main
    camera whose view the free search misses (Japan qualifier dev clip, ``bench footage``:
    48.7 -> 65.4 % trusted). The main database alone there lost a held-out 16 m camera clip
    for long stretches (98.0 -> 57.4 % trusted, 2026-12-22): its fallback at the centre is
    what finds that camera again."""
    hold_frames: int = 12
    """Refused frames in a row (a player across the lines, a graphics wipe) through which the
    last trusted pose is kept to track the next frame from (0: lost at once)."""


@dataclass(frozen=True)
class _CenterFitJob:
    """A centre fit running beside tracking."""

    result: Future          # -> the fitted centre (m)
    samples: CenterSamples  # the frames it fits
    index: int | None       # the fixed centre it fits again; None: a camera without one
    stretch: int            # the tracker's stretch (since a trusted relocalisation) it began in
    due: int                # the tracker's frame count at which its centre is taken


class Tracker:
    """Calibrates the frames of one camera stream in order (holds the tracking state)."""

    def __init__(self, calibrator: Calibrator, config: TrackerConfig = TrackerConfig(),
                 center: np.ndarray | None = None, center_file: str | Path | None = None):
        self.calibrator, self.config = calibrator, config
        self.center_file = None if center_file is None else Path(center_file)
        """JSON file the fixed centres are stored in once estimated, and read back at start."""
        self.centers: list[np.ndarray] = []
        """Fixed camera centres (m, field frame), in the order they were fixed or given."""
        if calibrator.mount is not None:
            self.centers.append(calibrator.mount.center)
        elif center is not None:
            self.centers.append(np.asarray(center, dtype=np.float64))
        elif self.center_file is not None and self.center_file.is_file():
            self.centers = load_centers(self.center_file)
        self._previous: PTZCamera | None = None
        self._misses = 0  # refused frames in a row since the last trusted one
        self._failed_searches = 0  # relocalisations in a row that found nothing trusted
        self._turns = 0  # turns of the lost-stretch searches taken since (:meth:`_searches`)
        self._since_confident: int | None = None  # frames since one trusted on full confidence
        self._track_index: int | None = None  # index of the tracked camera's fixed centre
        self._last_index: int | None = None  # fixed centre of the camera trusted last
        self._at_known: tuple[np.ndarray, Calibrator] | None = None  # (centre, its search)
        self._pending = CenterSamples(calibrator.template)  # the camera without one yet
        self._samples: dict[int, CenterSamples] = {}  # frames of each fixed centre
        self._fit: _CenterFitJob | None = None
        self._pool: ThreadPoolExecutor | None = None  # makes kept frames, fits centres
        self._frames = 0  # frames seen
        self._stretch = 0  # trusted relocalisations and resets so far

    @property
    def center(self) -> np.ndarray | None:
        """The first fixed centre (the first camera that was tracked long enough)."""
        return self.centers[0] if self.centers else None

    @property
    def state(self) -> str:
        """``tracking`` while the last frame was trusted, else ``lost`` (the last trusted pose
        may still be held to track from: ``hold_frames``)."""
        return TRACKING if self._previous is not None and not self._misses else LOST

    def reset(self) -> None:
        """Forget the previous pose (e.g. on a known cut); fixed centres are kept."""
        self._previous = self._track_index = self._since_confident = None
        self._pending = CenterSamples(self.calibrator.template)
        self._misses = self._failed_searches = self._turns = 0
        self._stretch += 1

    def _miss(self) -> None:
        """A refused frame: keep the last trusted pose for up to ``hold_frames`` of them."""
        self._misses += 1
        if self._misses > self.config.hold_frames:
            self._previous = self._track_index = None

    @property
    def _track_center(self) -> np.ndarray | None:
        """The fixed centre of the tracked camera (None: free)."""
        return None if self._track_index is None else self.centers[self._track_index]

    def fixed_center(self, center: np.ndarray) -> np.ndarray | None:
        """The fixed centre nearest to ``center`` (m), if one is within ``same_camera_m``."""
        index = self._fixed_index(center)
        return None if index is None else self.centers[index]

    def _fixed_index(self, center: np.ndarray, within_m: float | None = None) -> int | None:
        """Index in ``centers`` of the fixed centre nearest to ``center`` (m) if one is
        within ``within_m`` (default ``same_camera_m``)."""
        if not self.centers:
            return None
        d = np.linalg.norm(np.array(self.centers) - center, axis=1)
        within = self.config.same_camera_m if within_m is None else within_m
        return int(d.argmin()) if d.min() < within else None

    def update(self, edges: np.ndarray, image: np.ndarray | None = None,
               hurry: bool = False) -> CameraEstimate:
        """Calibrate the next edge image of the stream; with the frame itself (``image``, BGR
        or mono at the edges' size) a trusted pose is also checked against the picture
        (:meth:`Calibrator.check_image`). Another aspect than the database's is tracked
        inside black bars (:mod:`letterbox`). ``hurry``: the caller is behind (later frames
        wait): a frame of a lost stretch searches the main database only (:meth:`_searches`)."""
        self._frames += 1
        if self._since_confident is not None:
            self._since_confident += 1
        self._take_fit()
        box = self.calibrator.letterboxed(edges)
        if box is None:
            return self._update(edges, image, hurry)
        padded = None if image is None else box.pad(image)
        return box.unpad(self._update(box.pad(edges), padded, hurry, box.region))

    def _update(self, edges: np.ndarray, image: np.ndarray | None, hurry: bool,
                region: tuple[int, int, int, int] | None = None) -> CameraEstimate:
        cal = self.calibrator
        t0 = time.perf_counter()
        cal.check_edges(edges)
        levels = observe(edges, cal.config.refine)
        if not cal.has_markings(levels):
            self._miss()
            return CameraEstimate(False, "no field markings", 0.0, None, None,
                                  timing_ms={"total": 1e3 * (time.perf_counter() - t0)},
                                  state=LOST)
        t1 = time.perf_counter()
        timing = {"observe": 1e3 * (t1 - t0)}
        if self._previous is not None:
            a = self._refine_from(levels, self._previous, self._track_center)
            t2 = time.perf_counter()
            anchored = (self._since_confident is not None
                        and self._since_confident <= self.config.anchor_frames)
            est = cal.estimate(a, {**timing, "track": 1e3 * (t2 - t1),
                                   "total": 1e3 * (t2 - t0)}, TRACKING, self._previous,
                               anchored)
            if est.ok and image is not None:
                est = cal.check_image(est, image, region)
            if est.ok:
                return self._accept(est, levels)
            t1 = t2
        free, at_center = self._searches(hurry)
        a, retrieve_ms = cal.relocalise(edges, levels, free)
        found = cal.judge(a)[0]
        if not found and at_center:
            a, found, ms = self._search_known_center(edges, levels, a, at_center)
            retrieve_ms += ms
        self._failed_searches = 0 if found else self._failed_searches + 1
        if found:  # (an untrusted frame publishes nothing: no time spent on it)
            # found again, perhaps after a cut: from here on it may be another camera (a
            # refused frame keeps the held pose's camera, tracked again next frame)
            self._pending = CenterSamples(cal.template)
            self._stretch += 1
            self._turns = 0
            a, self._track_index = self._identify(levels, a)
        t2 = time.perf_counter()
        timing.update(retrieve=retrieve_ms, refine=1e3 * (t2 - t1) - retrieve_ms,
                      total=1e3 * (t2 - t0))
        est = cal.estimate(a, timing, RELOCALISING)
        if est.ok and image is not None:
            est = cal.check_image(est, image, region)
        if est.ok:
            return self._accept(est, levels)
        self._miss()
        return replace(est, state=LOST)

    def _searches(self, hurry: bool) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """The searches (:data:`~sportscal_core.pipeline.SEARCHES`) of this frame's
        relocalisation: (free ones, ones at the known centre).

        The first frame after a trusted one searches freely with the database and the
        fallback. While nothing is found (a close-up, the crowd, a replay, a view the free
        search misses), each frame searches the main database and one more search in turn:
        the free line hypotheses, the known centre's database and fallback, its line
        hypotheses, the free fallback (those there are; the known centre:
        ``search_known_center``, a camera trusted last with a fixed centre, and no mount).
        So no frame runs more than three searches (everything at once took 100-150 ms on the
        Japan qualifier dev clip, a frame of the turns at most 71 ms), and ``hurry`` (frames
        waiting) skips the turn: the main database only, the next frame takes the turn."""
        cal = self.calibrator
        own = cal.searches()
        if not self._failed_searches:
            return tuple(n for n in own if n != LINES), ()
        if hurry:
            return (DATABASE,), ()
        turns = [((DATABASE, LINES), ())] if LINES in own else []
        if self.config.search_known_center and self._last_index is not None \
                and cal.mount is None:
            turns.append(((DATABASE,), tuple(n for n in own if n != LINES)))
            if LINES in own:
                turns.append(((DATABASE,), (LINES,)))
        turns += [((DATABASE, name), ()) for name in own if name not in (DATABASE, LINES)]
        if not turns:
            return (DATABASE,), ()
        self._turns += 1
        return turns[(self._turns - 1) % len(turns)]

    def _search_known_center(self, edges: np.ndarray, levels: DistancePyramid, best: Alignment,
                             searches: tuple[str, ...]) -> tuple[Alignment, bool, float]:
        """``best`` (not trusted) or the relocalisation (``searches``) at the fixed centre of
        the camera trusted last, if that one is trusted: (alignment, trusted, ms proposing
        candidates)."""
        center = self.centers[self._last_index]
        cal = self.calibrator
        if self._at_known is None or not np.array_equal(self._at_known[0], center):
            self._at_known = (center.copy(), cal.at_center(center))
        a, ms = self._at_known[1].relocalise(edges, levels, searches)
        return (a, True, ms) if a is not None and cal.judge(a)[0] else (best, False, ms)

    def _identify(self, levels, a: Alignment) -> tuple[Alignment, int | None]:
        """Which camera a relocalised alignment (centre free) shows: a known one when the
        nearest fixed centre explains the edges as well (cost at most ``SAME_COST`` higher),
        else a camera without a fixed centre. Cameras a few metres apart fit one frame
        almost equally well, with pan and tilt off by a degree: the cost decides, not the
        distance (a zoomed view's free centre can be 10 m off its camera's). Either way it
        is refined once more, as tracking would: the relocalised camera is often not yet at
        the bottom of the flat centre-pan valley. With a mount it is the mount's camera (the
        first centre).
        Returns the alignment and the index of the known camera's centre (None: none)."""
        if self.calibrator.mount is not None:
            return a, 0
        free = self._refine_from(levels, a.camera, None)
        free = free if free.cost <= a.cost else a
        index = self._fixed_index(free.camera.center, np.inf)
        if index is not None:
            # from the camera at that centre nearest to the free one's view: the short
            # refinement alone does not get there from a centre metres away
            start = fit_camera(free.homography, free.camera.image_size, self.centers[index],
                               free.camera, free.camera.base_tilt)
            fixed = self._refine_from(levels, start, self.centers[index])
            if fixed.cost <= free.cost + SAME_COST:
                return fixed, index
        return free, None

    def _refine_from(self, levels, camera: PTZCamera, center: np.ndarray | None) -> Alignment:
        """Refine from ``camera`` on the finest level, with the centre fixed at ``center``
        (None: free)."""
        start = camera if center is None else replace(camera, center=center)
        cfg = replace(self.config.refine, free_center=center is None)
        return refine(levels, self.calibrator.template, [start], cfg)

    def _accept(self, est: CameraEstimate, levels: DistancePyramid) -> CameraEstimate:
        self._previous, self._misses = est.camera, 0
        if self._track_index is not None:
            self._last_index = self._track_index
        if est.confidence >= self.calibrator.trust.confidence_threshold:
            self._since_confident = 0
        if self.config.center_frames > 0 and est.confidence >= self.config.center_confidence:
            t0 = time.perf_counter()
            self._sample(levels, est.camera)
            ms = 1e3 * (time.perf_counter() - t0)
            est = replace(est, timing_ms={**est.timing_ms, "center_sample": ms,
                                          "total": est.timing_ms.get("total", 0.0) + ms})
        return est

    def _sample(self, levels: DistancePyramid, camera: PTZCamera) -> None:
        """Keep a confident frame for its camera's centre (not while a fit runs); start the
        fit of the centre after ``center_frames`` of a camera without one, and again every
        ``center_refit_frames`` of a camera with one."""
        if self._fit is not None:
            return
        cfg, template = self.config, self.calibrator.template
        index = self._track_index
        if index is None:
            pending = self._pending
            if len(pending) and np.linalg.norm(pending.median_center() - camera.center) \
                    >= cfg.same_camera_m:
                pending = self._pending = CenterSamples(template)
            pending.add(levels, camera, self._executor())
            if pending.added >= cfg.center_frames:
                self._pending = CenterSamples(template)
                self._start_fit(pending, pending.median_center(), None)
            return
        samples = self._samples.setdefault(index, CenterSamples(template))
        samples.add(levels, camera, self._executor())
        if cfg.center_refit_frames and not samples.added % cfg.center_refit_frames:
            self._start_fit(samples, self.centers[index], index)

    def _executor(self) -> ThreadPoolExecutor:
        """The one worker thread beside tracking that makes the kept frames' problems and
        fits the centres, in the order submitted (a fit finds its frames made)."""
        if self._pool is None:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="sportscal-center-fit")
        return self._pool

    def _start_fit(self, samples: CenterSamples, start: np.ndarray, index: int | None) -> None:
        """Fit ``samples``' centre from ``start`` (m) in the fit thread (see
        ``center_fit_lag_frames``)."""
        fitted = self._executor().submit(_fitted, samples, start)
        self._fit = _CenterFitJob(fitted, samples, index, self._stretch,
                                  self._frames + self.config.center_fit_lag_frames)
        self._take_fit()

    def _take_fit(self) -> None:
        """Take the running fit's centre once it is due: a fixed centre moves to it; a camera
        without one gets it, or joins the known camera it is within :data:`SAME_CENTER_M` of
        (whose centre is then fitted again with the frames of both); the tracked camera
        keeps it while no relocalisation came between."""
        job = self._fit
        if job is None or self._frames < job.due:
            return
        self._fit = None
        center = job.result.result()
        mount = self.calibrator.mount
        if mount is not None:  # a fitted centre stays within the mount's tolerance
            off = center - mount.center
            center = mount.center + off * min(1.0, mount.tolerance_m
                                              / max(float(np.linalg.norm(off)), 1e-12))
        if job.index is not None:
            self.centers[job.index] = center
        else:
            index = self._fixed_index(center, SAME_CENTER_M)
            known = index is not None
            if not known:
                self.centers.append(center)
                index = len(self.centers) - 1
                self._samples[index] = job.samples
            if job.stretch == self._stretch:
                self._track_index = index
            if known:
                samples = self._samples.setdefault(index, CenterSamples(job.samples.template))
                samples.extend(job.samples)
                self._start_fit(samples, self.centers[index], index)
        if self.center_file is not None:
            save_centers(self.center_file, self.centers)


def _fitted(samples: CenterSamples, start: np.ndarray) -> np.ndarray:
    """The centre (m) fitted to a camera's frames from ``start`` (``start`` itself when there
    are too few frames to fit)."""
    try:
        return samples.fit(start).center
    except ValueError:
        return start


def save_centers(path: Path, centers: list[np.ndarray]) -> None:
    """Store fixed camera centres (m, field frame) as JSON, atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    doc = {"centers_m": [[float(v) for v in c] for c in centers]}
    tmp.write_text(json.dumps(doc) + "\n")
    tmp.replace(path)


def load_centers(path: Path) -> list[np.ndarray]:
    """Camera centres stored by :func:`save_centers`; ValueError naming the file if bad."""
    try:
        c = np.asarray(json.loads(path.read_text())["centers_m"], dtype=np.float64)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"cannot read camera centre file {path}: {exc}") from exc
    if c.size == 0:  # {"centers_m": []}: no centres stored yet
        return []
    if c.ndim != 2 or c.shape[1] != 3 or not np.all(np.isfinite(c)):
        raise ValueError(f"camera centre file {path}: centers_m must be a list of 3 finite "
                         f"numbers each")
    return list(c)
