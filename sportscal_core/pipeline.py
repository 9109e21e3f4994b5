"""The calibrator: an edge image in, a trusted camera (or an honest refusal) out.

Retrieve the k nearest database poses by edge feature, refine them all at once on the coarse
truncated distance image and the best through the finer levels (Lucas-Kanade,
:mod:`sportscal_core.refine`), and keep the best aligned; when that answer is not trusted and
a fallback database (another feature) is given, do the same with it and keep the better;
when the answer is still not trusted, do the same with camera hypotheses from the straight
lines of the edge image (:mod:`sportscal_core.candidates`), which do not depend on the
image's global look (``CalibratorConfig.line_hypotheses``).
Confidence comes from the alignment itself: the share of model marking points on an observed
edge (precision) and of observed edge pixels on the model (recall).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from .camera import CameraBatch, PTZCamera
from .candidates import CandidateSource, LineHypothesisSource, RetrievalSource
from .database import FeatureDatabase
from .detect import MAX_SIDE, MIN_HEIGHT, MIN_WIDTH, MarkingDetector
from .engine import render_edges
from .features import EdgeFeature
from .fields import FieldTemplate
from .image_support import frame_support
from .letterbox import ASPECT_TOLERANCE, Letterbox
from .mount import DEFAULT_TOLERANCE_M, Mount
from .prior import VenuePrior
from .refine import (RELOCALISE_TIGHT_PX, Alignment, DistancePyramid, RefineConfig, observe,
                     refine)
from .trust import NOT_IN_IMAGE, TrustRules, confidence

MIN_EDGE_PIXELS = 200
"""An edge image with fewer lit pixels (at 1280x720, scaled with the area) has no field."""


@dataclass(frozen=True)
class CalibratorConfig:
    """Search and trust settings of :class:`Calibrator`."""

    top_k: int = 16
    """Database neighbours retrieved per frame; all are refined at the coarsest level."""
    confidence_threshold: float = 0.5
    """Below this confidence the frame is not calibrated (``ok`` false)."""
    refine: RefineConfig = field(
        default_factory=lambda: RefineConfig(tight_truncation_px=RELOCALISE_TIGHT_PX))
    min_image_support: float = 0.2
    """Where the frame itself is at hand (``calibrate_frame``, tracking with ``image``), a
    trusted pose needs at least this share of its template points on a thin bright ridge of
    the picture (:func:`~sportscal_core.image_support.image_support`, which does not use the
    detector's edges); 0: no image check. Right poses on the real-footage dev part score a
    median of 0.5, the same poses 2 m off 0.05 (95th percentile 0.14)."""
    line_hypotheses: str = "untrusted"
    """When cameras from the edge image's straight lines are refined as well: ``never``,
    ``untrusted`` (after the retrieval and the fallback gave no trusted answer) or
    ``always`` (with the retrieved candidates)."""

    def __post_init__(self) -> None:
        if self.line_hypotheses not in LINE_HYPOTHESES:
            raise ValueError(f"line_hypotheses must be one of {LINE_HYPOTHESES}, got "
                             f"{self.line_hypotheses!r}")


LINE_HYPOTHESES = ("never", "untrusted", "always")
DATABASE, FALLBACK, LINES = "database", "fallback", "lines"
SEARCHES = (DATABASE, FALLBACK, LINES)
"""The candidate searches of :meth:`Calibrator.relocalise`, in the order it runs them."""


@dataclass(frozen=True)
class CameraEstimate:
    """One frame's result. Pixels refer to the frame as received."""

    ok: bool
    reason: str                         # "" when ok, else why the frame is not trusted
    confidence: float                   # 0..1
    homography: np.ndarray | None       # H_field_to_image (3, 3), best image alignment
    camera: PTZCamera | None            # physical camera (f px, pan/tilt/roll rad, centre m)
    precision: float = 0.0
    recall: float = 0.0
    timing_ms: dict = field(default_factory=dict)
    state: str = "relocalising"         # how it was found (single frames: relocalising)
    position: str = ""                  # the camera position it belongs to (prior or mount)
    covariance: np.ndarray | None = None
    """(7, 7) covariance of the camera's (pan, tilt, roll, ln f, centre x, y, z): rad^2 for
    the angles, relative for the focal length (the variance of ln f is (sigma_f / f)^2, the
    same at any image size), m^2 for the centre; from the refinement's normal equations
    scaled by the residual variance (:mod:`~sportscal_core.uncertainty`), with the centre
    free or held as the frame was solved (held: its rows and columns are 0). None without a
    camera."""

    @property
    def ptz_covariance(self) -> np.ndarray | None:
        """(3, 3) covariance of (pan rad, tilt rad, ln f) (:attr:`covariance`)."""
        return None if self.covariance is None else self.covariance[np.ix_(PTZ, PTZ)]

    @property
    def ptz_sigma(self) -> tuple[float, float, float] | None:
        """Standard deviations of pan (rad), tilt (rad) and the focal length (relative,
        sigma_f / f)."""
        c = self.ptz_covariance
        return None if c is None else tuple(float(v) for v in np.sqrt(np.diag(c)))


PTZ = [0, 1, 3]
"""Indices of pan, tilt and ln f in :attr:`CameraEstimate.covariance`."""
CAMERA_ORDER = [1, 2, 3, 0]
"""Alignment covariance order (log f, pan, tilt, roll) -> (pan, tilt, roll, ln f)."""


def estimate_covariance(alignment_covariance: np.ndarray | None) -> np.ndarray | None:
    """The :attr:`CameraEstimate.covariance` (7, 7) of an :attr:`Alignment.covariance`
    ((P, P) over log f, pan, tilt, roll [, centre])."""
    if alignment_covariance is None:
        return None
    c = np.asarray(alignment_covariance, dtype=np.float64)
    order = CAMERA_ORDER + list(range(4, len(c)))
    out = np.zeros((7, 7))
    out[:len(c), :len(c)] = c[np.ix_(order, order)]
    return out


class Calibrator:
    """Calibrates edge images of one sport against a feature-pose database.

    Holds the loaded database, feature network, template and (for RGB frames) the marking
    detector, so nothing is reloaded per frame.
    """

    def __init__(self, database: FeatureDatabase, feature: EdgeFeature,
                 template: FieldTemplate, config: CalibratorConfig = CalibratorConfig(),
                 detector: MarkingDetector | None = None,
                 fallback: "Calibrator | None" = None, mount: Mount | None = None):
        """``fallback``: a calibrator of the same sport with another feature's database,
        searched as well when this one's answer is not trusted (the better answer is kept).
        ``mount``: the camera's surveyed position (:mod:`~sportscal_core.mount`): every
        candidate is moved to it and refined with the centre held there, then freed within
        its tolerance."""
        self.database, self.feature, self.template = database, feature, template
        self.mount = mount
        """The surveyed camera position, or None (the fallback should be given the same)."""
        self.prior = VenuePrior.from_dict(database.prior, "database")
        """The database's venue prior: its camera positions."""
        self.config = config
        self.detector = detector
        if fallback is not None and fallback.sport != database.sport:
            raise ValueError(f"fallback database is for {fallback.sport}, not "
                             f"{database.sport}")
        self.fallback = fallback
        self.sport = database.sport
        self._cameras = database.camera_batch()
        # a database whose poses share one centre gets the single-centre schedule
        one_center = np.ptp(self._cameras.center, axis=0).max() < 1e-6
        self.refine_config = (replace(config.refine, free_center=False) if mount is not None
                              else replace(config.refine,
                                           schedule=config.refine.single_center_schedule)
                              if one_center else config.refine)
        self.max_roll = TrustRules.for_prior(database.prior).max_roll
        """Largest |horizon roll| (rad) of a trusted pose (the venue prior's range widened by
        :data:`~sportscal_core.trust.ROLL_MARGIN_DEG`)."""

    @property
    def config(self) -> CalibratorConfig:
        """Search and trust settings; setting them (e.g. a ROS parameter changed at run
        time) sets up the candidate sources again."""
        return self._config

    @config.setter
    def config(self, config: CalibratorConfig) -> None:
        self._config = config
        self.retrieval = RetrievalSource(self.database, self.feature, config.top_k)
        lines_from = self.prior.main if self.mount is None else \
            self.mount.position(self.prior)
        self.lines: CandidateSource | None = None if config.line_hypotheses == "never" else \
            LineHypothesisSource(self.template, lines_from, config.refine)

    def at_center(self, center: np.ndarray, tolerance_m: float = DEFAULT_TOLERANCE_M,
                  name: str = "fitted") -> "Calibrator":
        """This calibrator (its fallback too) searching as if a mount stood at ``center``
        (m, field frame) within ``tolerance_m``: a tracked camera's fitted centre, searched
        again when a cut comes back to that camera. Shares the databases and the detector."""
        fallback = None if self.fallback is None else \
            self.fallback.at_center(center, tolerance_m, name)
        return Calibrator(self.database, self.feature, self.template, self.config,
                          self.detector, fallback, Mount(center, tolerance_m, name))

    def warm_up(self) -> None:
        """Calibrate one frame rendered from the database's first pose: compiles the
        alignment kernel (seconds on a cold numba cache) and runs the first network call,
        so that the first real frame is not slow (the fallback's too)."""
        cam = self._cameras[0]
        self.calibrate(render_edges(cam.homography, self.template, cam.image_size,
                                    line_width_px=3.0))
        if self.fallback is not None:
            self.fallback.warm_up()

    def candidates(self, edges: np.ndarray, image_size: tuple[int, int]) -> CameraBatch:
        """Retrieved cameras (nearest first), scaled to ``image_size`` (moved to the mount,
        if there is one)."""
        return self._at_mount(self.retrieval.retrieve(edges, image_size))

    def _at_mount(self, cams: CameraBatch) -> CameraBatch:
        """Candidates moved to the mount (:meth:`Mount.aimed`); as they are without one."""
        if self.mount is None:
            return cams
        return self.mount.aimed(cams, (self.template.length, self.template.width))

    def _refine(self, levels: DistancePyramid, cams: CameraBatch) -> Alignment:
        """Refine candidates; with a mount of some tolerance, the best once more on the
        finest level with its centre free, kept when the centre stays within the tolerance
        (else refined with the centre at the nearest point of the tolerance ball)."""
        a = refine(levels, self.template, cams, self.refine_config)
        if self.mount is None or self.mount.tolerance_m <= 0:
            return a
        free = refine(levels, self.template, [a.camera], self._mount_stage(True))
        offset = free.camera.center - self.mount.center
        if np.linalg.norm(offset) > self.mount.tolerance_m:
            ball = self.mount.center + offset * self.mount.tolerance_m / np.linalg.norm(offset)
            free = refine(levels, self.template, [replace(free.camera, center=ball)],
                          self._mount_stage(False))
        return free if free.cost <= a.cost else a

    def _mount_stage(self, free: bool) -> RefineConfig:
        """One finest-level camera stage, centre free or held, then the usual polish."""
        cfg = self.refine_config
        return replace(cfg, schedule=((len(cfg.level_widths) - 1, 5, 1, True),),
                       free_center=free)

    def check_edges(self, edges: np.ndarray) -> None:
        """Raise ValueError for input that is not an edge image: 2-D uint8, 64 x 36 to
        8192 px a side (the detectors' limits), and, once letterboxed (:meth:`letterbox`),
        of the database's aspect."""
        self._check_shape(edges)
        h, w = edges.shape
        db_w, db_h = self.database.image_size
        if abs(w / h - db_w / db_h) > ASPECT_TOLERANCE * db_w / db_h:
            raise ValueError(f"edge image {w}x{h} has another aspect ratio than the "
                             f"database ({db_w}x{db_h}); letterbox it (Calibrator.letterbox)")

    @staticmethod
    def _check_shape(edges: np.ndarray) -> None:
        if edges.ndim != 2 or edges.dtype != np.uint8 or edges.size == 0:
            raise ValueError(f"edge image must be a non-empty 2-D uint8 array, got "
                             f"{edges.dtype} {edges.shape}")
        h, w = edges.shape
        if w < MIN_WIDTH or h < MIN_HEIGHT or max(w, h) > MAX_SIDE:
            raise ValueError(f"edge image {w}x{h} is outside {MIN_WIDTH}x{MIN_HEIGHT} .. "
                             f"{MAX_SIDE} px a side")

    @staticmethod
    def has_markings(levels: DistancePyramid) -> bool:
        """Enough lit pixels in an edge image (its distance pyramid) to hold field markings."""
        h, w = levels.edges.shape
        return levels.lit_pixels() >= MIN_EDGE_PIXELS * (w * h) / (1280 * 720)

    @property
    def trust(self) -> TrustRules:
        """The trust rules of this calibrator (:mod:`~sportscal_core.trust`), from its venue
        prior and its current configuration (thresholds may change at run time)."""
        return TrustRules(self.config.confidence_threshold, self.max_roll,
                          self.config.min_image_support)

    def judge(self, a: Alignment) -> tuple[bool, str, float]:
        """(ok, reason, confidence) of an alignment (:meth:`TrustRules.judge`)."""
        return self.trust.judge(a)

    def estimate(self, a: Alignment, timing: dict, state: str,
                 previous: PTZCamera | None = None, anchored: bool = False) -> CameraEstimate:
        """The CameraEstimate of an alignment; ``previous``: the last trusted pose of a
        tracked stream, ``anchored``: whether one was trusted on full confidence a few frames
        before (:meth:`TrustRules.judge_tracked`)."""
        ok, reason, conf = (self.judge(a) if previous is None
                            else self.trust.judge_tracked(a, previous, anchored))
        return CameraEstimate(ok, reason, conf, a.homography, a.camera, a.precision, a.recall,
                              timing, state, self.position_name(a.camera),
                              estimate_covariance(a.covariance))

    def position_name(self, camera: PTZCamera) -> str:
        """The camera position ``camera`` belongs to: the mount's name, else the prior's
        position nearest its centre (:meth:`VenuePrior.position_of`)."""
        if self.mount is not None:
            return self.mount.name
        return self.prior.position_names[int(self.prior.position_of(camera.center)[0])]

    def searches(self) -> tuple[str, ...]:
        """The candidate searches :meth:`relocalise` can run here, in its order: ``database``
        (this one's), ``fallback`` (with a fallback) and ``lines`` (line hypotheses refined
        on their own: ``config.line_hypotheses`` ``untrusted``)."""
        return ((DATABASE,) + ((FALLBACK,) if self.fallback is not None else ())
                + ((LINES,) if self.config.line_hypotheses == "untrusted" else ()))

    def relocalise(self, edges: np.ndarray, levels: DistancePyramid,
                   searches: tuple[str, ...] | None = None) -> tuple[Alignment | None, float]:
        """Retrieve candidates and refine them: the ``searches`` (default: all of
        :meth:`searches`) in that order while the answer is not trusted, keeping the better
        answer (trusted first, then confidence). ``lines`` refines the line hypotheses on
        their own; with ``config.line_hypotheses`` ``always`` they join the candidates of
        ``database`` and ``fallback`` instead. Returns the alignment (None if no search ran)
        and the ms spent proposing candidates.

        Refining the line hypotheses with the fallback's candidates in one search costs a
        third less on untrusted frames but picks worse (WorldCup edges with issue 15's
        corruption: IoU_part 79.8 against 82.5): the refinement ranks by cost, this by
        confidence."""
        wanted = self.searches() if searches is None else searches
        unknown = set(wanted) - set(SEARCHES)
        if unknown:
            raise ValueError(f"unknown searches {sorted(unknown)}: choose from {SEARCHES}")
        lines, retrieve_ms = (self._line_candidates(levels)
                              if self.config.line_hypotheses == "always"
                              and {DATABASE, FALLBACK} & set(wanted) else (None, 0.0))
        run = {DATABASE: lambda: self._search(edges, levels, lines),
               FALLBACK: lambda: self.fallback._search(edges, levels, lines),
               LINES: lambda: self._line_search(levels)}
        best = None
        for name in (n for n in self.searches() if n in wanted):
            if best is not None and self.judge(best)[0]:
                break
            other, ms = run[name]()
            retrieve_ms += ms
            if other is not None and (best is None or (self.judge(other)[0], confidence(other)
                                                       ) > (False, confidence(best))):
                best = other
        return best, retrieve_ms

    def _line_search(self, levels: DistancePyramid) -> tuple[Alignment | None, float]:
        """The line hypotheses, refined: (alignment, or None without any hypothesis; ms
        proposing them)."""
        cams, ms = self._line_candidates(levels)
        if not len(cams):
            return None, ms
        return self._refine(levels, cams), ms

    def _line_candidates(self, levels: DistancePyramid) -> tuple[CameraBatch, float]:
        """The line hypotheses and the ms proposing them."""
        t0 = time.perf_counter()
        cams = self.lines.propose(levels)
        return cams, 1e3 * (time.perf_counter() - t0)

    def _search(self, edges: np.ndarray, levels: DistancePyramid,
                extra: CameraBatch | None = None) -> tuple[Alignment, float]:
        """This database's candidates and ``extra`` ones, refined together: (alignment, ms
        proposing the database's candidates)."""
        t0 = time.perf_counter()
        cams = self._at_mount(self.retrieval.propose(levels))
        t1 = time.perf_counter()
        if extra is not None and len(extra):
            cams = CameraBatch.from_array(np.concatenate([cams.as_array(), extra.as_array()]),
                                          cams.image_size)
        return self._refine(levels, cams), 1e3 * (t1 - t0)

    def letterbox(self, size: tuple[int, int]) -> Letterbox | None:
        """The black bars that bring a (w, h) frame to the database's aspect (None: none
        needed)."""
        w, h = self.database.image_size
        return Letterbox.fit(size, w / h)

    def letterboxed(self, edges: np.ndarray) -> Letterbox | None:
        """:meth:`letterbox` of an edge image (ValueError if it is no edge image at all)."""
        self._check_shape(edges)
        return self.letterbox(edges.shape[::-1])

    def calibrate(self, edges: np.ndarray) -> CameraEstimate:
        """Calibrate one edge image (uint8, white markings on black, any size; another aspect
        ratio than the database's is calibrated inside black bars, :mod:`letterbox`)."""
        t0 = time.perf_counter()
        box = self.letterboxed(edges)
        if box is not None:
            return box.unpad(self.calibrate(box.pad(edges)))
        self.check_edges(edges)
        levels = observe(edges, self.config.refine)
        if not self.has_markings(levels):
            return CameraEstimate(False, "no field markings", 0.0, None, None,
                                  timing_ms={"total": 1e3 * (time.perf_counter() - t0)})
        levels.computed()
        t1 = time.perf_counter()
        best, retrieve_ms = self.relocalise(edges, levels)
        t2 = time.perf_counter()
        timing = {"observe": 1e3 * (t1 - t0), "retrieve": retrieve_ms,
                  "refine": 1e3 * (t2 - t1) - retrieve_ms, "total": 1e3 * (t2 - t0)}
        return self.estimate(best, timing, "relocalising")

    def calibrate_frame(self, image: np.ndarray) -> CameraEstimate:
        """Detect the markings of a frame ((h, w, 3) BGR or (h, w) mono uint8), calibrate,
        and check a trusted pose against the picture (:meth:`check_image`)."""
        if self.detector is None:
            raise ValueError("this calibrator has no marking detector: give edge images")
        detection = self.detector.detect(image)
        est = self.check_image(self.calibrate(detection.edges), image)
        return with_detect_time(est, detection)

    def check_image(self, est: CameraEstimate, image: np.ndarray,
                    region: tuple[int, int, int, int] | None = None) -> CameraEstimate:
        """``est``, refused (:data:`NOT_IN_IMAGE`) when it is trusted but the frame (BGR or
        mono, the size the pose refers to) shows too few of its markings
        (``config.min_image_support``; only inside ``region`` (x0, y0, x1, y1) px when given:
        a letterboxed frame's picture); the check's ms are added as ``timing_ms["image"]``."""
        if not est.ok or self.config.min_image_support <= 0:
            return est
        t0 = time.perf_counter()
        support = frame_support(image, est.homography, self.template, region=region)
        ms = 1e3 * (time.perf_counter() - t0)
        timing = {**est.timing_ms, "image": ms,
                  "total": est.timing_ms.get("total", 0.0) + ms}
        if self.trust.picture_shows(support):
            return replace(est, timing_ms=timing)
        return replace(est, ok=False, reason=NOT_IN_IMAGE, timing_ms=timing)


def with_detect_time(estimate: CameraEstimate, detection) -> CameraEstimate:
    """``estimate`` with the marking detector's time (ms) as ``timing_ms["detect"]``, included
    in ``timing_ms["total"]``."""
    timing = {"detect": detection.timing_ms.get("total", 0.0), **estimate.timing_ms}
    timing["total"] = timing["detect"] + estimate.timing_ms.get("total", 0.0)
    return replace(estimate, timing_ms=timing)
