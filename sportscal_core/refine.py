"""Lucas-Kanade refinement on truncated distance images (paper, Sec. III-D).

The observed edge image becomes a pyramid of truncated L2 distance images. The model is the
field template under a homography H. Levenberg-Marquardt with robust (Geman-McClure, IRLS)
weights minimises two terms:

* forward: the observed distance image sampled at the template's marking points warped by H
  (the LK residual between the retrieved and the observed distance images, evaluated where
  the retrieved edge image has edges);
* backward: each observed edge pixel mapped onto the field by H^-1 and sampled in the
  template's top-down distance map, converted to image pixels by the local scale across the
  nearest marking, so observed edges the model does not explain cost as much as model edges
  that nothing observed explains.

Truncation makes both terms ignore what the other image lacks (occluded or faded lines,
players, ad boards): past the truncation a residual is constant and has no gradient. A step
is accepted only if the full robust cost drops.

Every retrieved candidate is refined on the coarse level, the best few (ranked on the finest
level) continue to finer levels. The residuals, their normal equations and the LM search run
compiled (:mod:`sportscal_core.alignment_kernel`); this module sets up the levels, the
template model and the schedule. Two parametrisations share the residuals: the PTZ camera
(log f, pan, tilt, roll, and in the stages that free it the centre; H stays physical) and,
for a final polish at the finest level, a free 8-parameter compositional homography update.
Homographies are H_field_to_image of the full-resolution frame in continuous pixel
coordinates (pixel i covers [i, i+1), as the metrics and the principal point w/2 assume);
each level works on a resized copy and scales H accordingly.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from .alignment_kernel import (CAMERA, HOMOGRAPHY, align_batch, lm_batch,
                               points_near_view, ptz_homographies)
from .camera import (CameraBatch, PTZCamera, apply_homography, at_width, front_of_camera,
                     to_image)
from .engine import render_edges, truncated_distance
from .fields import FieldTemplate
from .uncertainty import camera_covariance

FIELD_MAP_RESOLUTION_M = 0.05
POINT_SPACING_M = 0.5
"""Spacing of the template marking points of :func:`template_model`."""
FIELD_MAP_MARGIN_M = 20.0
GRADIENT_SCALE = 0.125
"""Scale of the 3x3 Sobel filter of the template's distance-map gradient (as the observed
levels': the [1, 2, 1] x [-1, 0, 1] sum is 8 times the slope per pixel)."""


RELOCALISE_TIGHT_PX = (16.0,)
"""The tight pass of a relocalisation (``RefineConfig.tight_truncation_px``). From 42
WorldCup ground-truth cameras (every 5th of 209) perturbed by 4 % focal, 0.6 deg pan,
0.3 deg tilt and 1-2 m centre, on edges with occluders, missing regions, clutter strokes and
board edges: IoU_part 92.83 -> 93.02 (share >= 95: 64.3 -> 66.7 %); tracking leaves it out
(its 3 ms)."""


@dataclass(frozen=True)
class RefineConfig:
    """Refinement settings; pixel sizes are for a 1280-wide frame and scale with each level."""

    level_widths: tuple[int, ...] = (160, 320)
    """Working widths, coarse to fine (a 640 level costs ~15 ms more per frame and gains
    ~0.1 % IoU on the WorldCup benchmark)."""
    truncation_px: tuple[float, ...] = (160.0, 48.0)
    """Distance truncation of each level, px of a 1280-wide frame: wide on coarse levels for
    a wide basin, the paper's 30-50 px on the finest."""
    schedule: tuple[tuple[int, int, int, bool], ...] = ((0, 3, 4, False), (0, 4, 2, False),
                                                         (1, 5, 1, True))
    """Camera stages (level index, most LM iterations, candidates kept after it, centre
    free): every start is refined briefly on the coarsest level with its centre fixed, the
    best few further, the best on the finer level with its centre free. For starts whose
    centres were drawn from the venue prior: a free centre on the blurred coarse level
    drifts from good starts (WorldCup-prior test frames, corrupted edges, 100k database:
    8 wrong trusted poses of 388 against 3)."""
    single_center_schedule: tuple[tuple[int, int, int, bool], ...] = (
        (0, 3, 4, True), (0, 4, 2, True), (1, 5, 1, True))
    """The stages for starts that all share one centre (a database built at one camera
    position): nothing says how far the real camera is from it, so the centre is free from
    the first stage (``bench synthetic`` at 9-10 m: 91.2 % IoU_part against 86 %)."""
    tight_truncation_px: tuple[float, ...] = ()
    """After the schedule, the best camera is refined again on the finest level with each of
    these truncations in turn (px of a 1280-wide frame), ``tight_iterations`` LM steps each:
    the schedule's wide truncation gives the basin, but a clutter stroke or board edge within
    it still pulls the pose, and a missing marking drags its points to the nearest other
    edge; past the tight truncation they have no weight (outlier rejection). Empty: none
    (the calibrator's relocalisation uses one pass: :data:`RELOCALISE_TIGHT_PX`)."""
    tight_iterations: int = 3
    robust_scale: float = 1.0 / 3.0
    """Geman-McClure scale as a share of the truncation: a residual of this much weighs half
    as much as a perfect one in the normal equations and a few times it almost nothing, so
    clutter beside a marking and a missing marking's points pull little (a large value
    gives plain truncated least squares)."""
    polish_iterations: int = 3
    """8-parameter homography iterations at the finest level (0: camera only)."""
    polish_max_area_change: float = 4.0
    """The polish may change the homography's area scale (|det| of H / |H|^3) at most by
    this factor either way, and must keep every template point in view in front of the
    camera; otherwise the camera's homography is kept. It corrects what no pinhole camera
    explains (the hand-made WorldCup homographies are tens of px off any in places), but
    with a single line in view it can fold the view onto that line (a singular H)."""
    max_model_points: tuple[int, ...] = (100, 600)
    """Template marking points used at each level: those near the view, evenly thinned to at
    most this many (zoomed views keep the full 0.5 m spacing). 100 or 250 on the coarse level
    score the same on ``bench worldcup`` (within 0.15 %); fewer on the finest loses
    precision."""
    max_observed_points: tuple[int, ...] = (100, 800)
    """Observed edge pixels used at each level (evenly subsampled) for the backward term."""
    rank_points: tuple[int, int] = (300, 300)
    """Template points and observed edge pixels that rank candidates on the finest level
    between stages (the ranking needs the evidence of the fine level, not all its
    points)."""
    inlier_px: float = 4.0
    """A point within this distance (px at 1280 width) counts as aligned."""
    backward_weight: float = 1.0
    """Weight of the backward term relative to the forward term."""
    free_center: bool = True
    """Let the camera centre move in the stages that free it (False: never)."""
    missing_support: float = 0.2
    missing_line_px: float = 150.0
    unexplained_px: float = 200.0
    unexplained_tol_px: float = 8.0
    """A pose contradicts its edges (``Alignment.contradicted``) when a template marking at
    least ``missing_line_px`` long in view has under ``missing_support`` of its points on
    an observed edge and, at the same time, observed edges farther than
    ``unexplained_tol_px`` from every template marking run ``unexplained_px`` or more (px of
    a 1280-wide frame): the lines were matched to the wrong ones (a tennis alley or a
    volleyball court shifted by one line). Either alone is common on right poses: a net
    hides the volleyball centre line from the camera at the net, clutter and ad boards make
    unexplained edges."""


@dataclass(frozen=True)
class DistanceLevel:
    """One pyramid level of an observed edge image."""

    scale: float           # level px per full-res px
    size: tuple[int, int]  # (w, h) level px
    maps: np.ndarray       # (h, w, 3) float32: truncated distance (level px), d/dx, d/dy
    edge_px: np.ndarray    # (M, 3) homogeneous centres of all observed edge pixels, level px
    truncation: float      # level px


@dataclass(frozen=True)
class Alignment:
    """Result of :func:`refine`: full-res H, its camera, and how well they explain the edges."""

    homography: np.ndarray  # polished H_field_to_image (best image alignment)
    camera: PTZCamera       # physical camera of the camera stage
    precision: float        # share of visible template points within inlier_px of an edge
    recall: float           # share of observed edge pixels within inlier_px of the model
    cost: float             # final robust cost (0 perfect, 1 nothing aligned)
    visible_points: int     # template marking points in view
    structure: int          # aligned markings: 1 per straight line, 2 per curve
    missing_line_px: float = 0.0  # longest template marking in view nothing observed
    #                               supports (px at 1280 wide; see RefineConfig)
    unexplained_px: float = 0.0   # longest stretch of observed edges no marking explains,
    #                               measured only when a missing line is long enough
    contradicted: bool = False    # both long enough: matched to the wrong lines
    covariance: np.ndarray | None = None
    """(P, P) covariance of the camera's log f, pan, tilt, roll (rad) and, when its last
    stage freed the centre, centre (m) (P = 7, else 4), on the finest level
    (:func:`~sportscal_core.uncertainty.camera_covariance`)."""


def observe(edges: np.ndarray, config: RefineConfig = RefineConfig()) -> "DistancePyramid":
    """Distance pyramid (coarse to fine) of a uint8 edge image (white markings on black)."""
    return DistancePyramid(edges, config)


class DistancePyramid(Sequence[DistanceLevel]):
    """The distance levels of one edge image, coarse to fine, each computed on first use
    (tracking needs only the finest)."""

    def __init__(self, edges: np.ndarray, config: RefineConfig = RefineConfig()):
        if edges.ndim != 2 or edges.size == 0 or edges.dtype != np.uint8:
            raise ValueError(f"edge image must be non-empty 2-D uint8, got {edges.dtype} "
                             f"{edges.shape}")
        self.edges, self.config = edges, config
        self._levels: list[DistanceLevel | None] = [None] * len(config.level_widths)
        self._resized: dict[tuple[int, int], np.ndarray] = {}

    def __len__(self) -> int:
        return len(self._levels)

    def __getitem__(self, index: int) -> DistanceLevel:
        index = range(len(self._levels))[index]
        if self._levels[index] is None:
            self._levels[index] = self._compute(index)
        return self._levels[index]

    def computed(self) -> "DistancePyramid":
        """This pyramid with every level computed now, finest first (for per-stage timing;
        coarser levels are then resized from finer ones)."""
        for i in reversed(range(len(self))):
            self[i]
        return self

    def resized(self, size: tuple[int, int]) -> np.ndarray:
        """The edge image resized to ``size`` (w, h) with INTER_AREA, cached. Made by
        halving a copy twice as large when that fits in the image (area averaging composes,
        and OpenCV's 2x path is ~6x faster than a direct 4x: 0.07 vs 0.44 ms at 1280x720)."""
        size = (int(size[0]), int(size[1]))
        h, w = self.edges.shape
        if size == (w, h):
            return self.edges
        if size not in self._resized:
            double = (2 * size[0], 2 * size[1])
            src = self.resized(double) if double[0] <= w and double[1] <= h else self.edges
            self._resized[size] = cv2.resize(src, size, interpolation=cv2.INTER_AREA)
        return self._resized[size]

    def lit_pixels(self) -> float:
        """Lit (white) area of the edge image in its own pixels, from the finest level's
        copy (area resizing keeps the sum, so this is sum(edges) / 255 without a full-size
        pass)."""
        h, w = self.edges.shape
        lw = min(self.config.level_widths[-1], w)
        small = self.resized((lw, max(1, round(h * lw / w))))
        return cv2.sumElems(small)[0] / 255.0 * (w * h) / small.size

    def _compute(self, index: int) -> DistanceLevel:
        cfg, edges = self.config, self.edges
        h, w = edges.shape
        lw = min(cfg.level_widths[index], w)
        lh = max(1, round(h * lw / w))
        small = self.resized((lw, lh))
        binary = (small >= 48).astype(np.uint8) * 255
        trunc = at_width(cfg.truncation_px[index], lw)
        # the 5x5 chamfer distance is within ~2 % of the exact one (< 0.3 px inside the
        # truncation) and runs in half the time on one thread
        dist = truncated_distance(binary, trunc, precise=False)
        maps = cv2.merge([dist, cv2.Sobel(dist, cv2.CV_32F, 1, 0, ksize=3, scale=GRADIENT_SCALE),
                          cv2.Sobel(dist, cv2.CV_32F, 0, 1, ksize=3, scale=GRADIENT_SCALE)])
        lit = cv2.findNonZero(binary)  # (x, y) in row-major order
        xy = np.zeros((0, 2)) if lit is None else lit.reshape(-1, 2) + 0.5
        pts = np.column_stack([xy, np.ones(len(xy))]).astype(np.float64)
        return DistanceLevel(lw / w, (lw, lh), maps, pts, trunc)


@dataclass(frozen=True)
class TemplateModel:
    """What the refinement needs of a template, computed once per template."""

    points: np.ndarray  # (N, 3) homogeneous marking points, field metres
    owner: np.ndarray   # (N,) polyline index of each point
    structure: np.ndarray  # (P,) what each polyline pins down: 0 spot, 1 straight, 2 curved
    distance: np.ndarray  # (h, w) float32 top-down distance to the markings (m); the kernels
    #                       compute its gradient where they sample it (d/dX, d/dY: 25 MB of
    #                       soccer's 75 MB as three channels)
    to_map: np.ndarray  # (3, 3) field metres -> distance-map pixels


@lru_cache(maxsize=16)
def template_model(template: FieldTemplate, spacing_m: float = POINT_SPACING_M) -> TemplateModel:
    """Marking points and the top-down distance map of a template (cached)."""
    pts, owner = template.sample_points_with_ids(spacing_m)
    lengths = np.array([np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
                        for p in template.polylines])
    structure = np.where(lengths < 2.0, 0, np.where([len(p) > 2 for p in template.polylines],
                                                     2, 1))
    res, margin = FIELD_MAP_RESOLUTION_M, FIELD_MAP_MARGIN_M
    to_map = np.array([[1 / res, 0, margin / res], [0, 1 / res, margin / res], [0, 0, 1.0]])
    wpx = int(np.ceil((template.length + 2 * margin) / res))
    hpx = int(np.ceil((template.width + 2 * margin) / res))
    canvas = np.full((hpx, wpx), 255, np.uint8)
    shift = 4
    lines = [np.round((p + margin) / res * (1 << shift)).astype(np.int32)
             for p in template.polylines]
    cv2.polylines(canvas, lines, False, 0, 1, cv2.LINE_8, shift)
    dist = cv2.distanceTransform(canvas, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * res
    model = TemplateModel(np.concatenate([pts, np.ones((len(pts), 1))], axis=1), owner,
                          structure, dist, to_map)
    for a in (model.points, model.owner, model.structure, model.distance, model.to_map):
        a.setflags(write=False)
    return model


class _LevelProblem:
    """The robust alignment problem at one pyramid level for level homographies M
    (field metres -> level px), evaluated and searched by the compiled kernels."""

    def __init__(self, level: DistanceLevel, model: TemplateModel, config: RefineConfig,
                 index: int, budget: tuple[int, int] | None = None,
                 truncation_px: float | None = None):
        """``budget``: (template points, observed edge pixels) instead of the level's
        ``max_model_points`` and ``max_observed_points``; ``truncation_px`` (px of a
        1280-wide frame, at most the level's): a tighter truncation than the level's."""
        self.level, self.model, self.config = level, model, config
        self.truncation = level.truncation if truncation_px is None else \
            min(level.truncation, at_width(truncation_px, level.size[0]))
        if budget is None:
            budget = (config.max_model_points[index], config.max_observed_points[index])
        self.max_points = budget[0]
        self.points, self.owner = model.points, model.owner
        self.spacing_m = POINT_SPACING_M
        edges = level.edge_px  # evenly thinned (row-major order) to the budget
        self.edge_px = edges if len(edges) <= budget[1] else \
            np.ascontiguousarray(edges[::-(-len(edges) // budget[1])])

    def restrict_to_view(self, m: np.ndarray, margin: float = 0.25) -> None:
        """Drop marking points far outside the view of every start M (B, 3, 3): at most a
        ``margin`` share of the image size beyond its border (zoomed views see few points)."""
        w, h = self.level.size
        keep = np.flatnonzero(points_near_view(np.ascontiguousarray(m, dtype=np.float64),
                                               self.points, float(w), float(h), margin))
        stride = max(1, -(-len(keep) // self.max_points))
        keep = keep[::stride]
        self.points = np.ascontiguousarray(self.points[keep])
        self.owner = self.owner[keep]
        self.spacing_m = stride * POINT_SPACING_M

    @property
    def problem(self) -> tuple:
        """The kernels' view of this level (see :func:`align_batch`)."""
        lv, md = self.level, self.model
        return (self.points, lv.maps, self.edge_px, md.distance,
                np.array([md.to_map[0, 0], md.to_map[0, 2], md.to_map[1, 2],
                          GRADIENT_SCALE / FIELD_MAP_RESOLUTION_M]),
                float(self.truncation), float((self.truncation * self.config.robust_scale) ** 2),
                float(self.config.backward_weight))

    def align(self, m: np.ndarray) -> "_Residuals":
        """Residuals and cost of M (B, 3, 3)."""
        return _Residuals(*align_batch(np.ascontiguousarray(m, dtype=np.float64),
                                       self.problem))

    def search(self, kind: int, params: np.ndarray, iterations: int,
               centers: np.ndarray = np.zeros((0, 3)), m0: np.ndarray = np.zeros((0, 3, 3)),
               camera: tuple = (0.0, 0.0, 1.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """Levenberg-Marquardt from each start (see :func:`lm_batch`): (params, cost)."""
        return lm_batch(kind, np.array(params, dtype=np.float64),
                        np.ascontiguousarray(centers, dtype=np.float64),
                        np.ascontiguousarray(m0, dtype=np.float64),
                        np.array(camera, dtype=np.float64), self.problem, iterations)

    def quality(self, res: "_Residuals", min_length_m: float = 3.0,
                counted: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """(precision, recall, visible points, markings structure) per candidate; structure
        sums what the aligned polylines (>= ``min_length_m`` aligned) pin down: 1 per
        straight line, 2 per curve (a homography needs about 3). ``counted``: which observed
        edge pixels the recall counts (default all; not those on a goal or net)."""
        inlier = at_width(self.config.inlier_px, self.level.size[0])
        aligned = res.rf < inlier
        prec = aligned.sum(1) / np.maximum(res.n_in, 1)
        rb = res.rb if counted is None else res.rb[:, counted]
        rec = (rb < inlier).mean(1) if rb.shape[1] else np.zeros(len(res.n_in))
        n_poly = len(self.model.structure)
        counts = np.stack([np.bincount(self.owner[a], minlength=n_poly) for a in aligned])
        min_points = max(1, round(min_length_m / self.spacing_m))
        structure = ((counts >= min_points) * self.model.structure).sum(1)
        return prec, rec, res.n_in, structure

    def missing_line(self, res: "_Residuals", m: np.ndarray) -> float:
        """Longest template marking in view (bounding-box diagonal of its visible points,
        px at 1280 wide) with under ``config.missing_support`` of them on an observed edge,
        for the first homography of ``res`` (level homography ``m``); 0 if none."""
        rf = res.rf[0]
        vis = np.isfinite(rf)
        owner = self.owner[vis]
        n_poly = len(self.model.structure)
        seen = np.bincount(owner, minlength=n_poly)
        inlier = at_width(self.config.inlier_px, self.level.size[0])
        on_edge = np.bincount(owner[rf[vis] < inlier], minlength=n_poly)
        weak = np.flatnonzero((seen > 1) & (on_edge < self.config.missing_support * seen))
        if not len(weak):
            return 0.0
        u = apply_homography(m, self.points[vis])
        return float(max(np.hypot(*np.ptp(u[owner == k], axis=0)) for k in weak)
                     / at_width(1.0, self.level.size[0]))


@dataclass(frozen=True)
class _Residuals:
    """What :func:`align_batch` returns for B homographies."""

    cost: np.ndarray  # (B,) robust cost in [0, 1]
    n_in: np.ndarray  # (B,) template points in view
    rf: np.ndarray    # (B, N) forward residuals, inf outside the view
    rb: np.ndarray    # (B, K) backward residuals


def _refine_stage(levels: Sequence[DistanceLevel], model: TemplateModel, params: np.ndarray,
                  frame: tuple, index: int, iterations: int, config: RefineConfig,
                  free_center: bool, truncation_px: float | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Refine cameras (B, 7: log f px, pan, tilt, roll rad, centre m; full-res ``frame`` =
    (width, height, base tilt)), each from its own start, at pyramid level ``index``
    (``truncation_px``: see :class:`_LevelProblem`); returns them and their costs."""
    level = levels[index]
    prob = _LevelProblem(level, model, config, index, truncation_px=truncation_px)
    camera = (frame[0] / 2.0, frame[1] / 2.0, level.scale, frame[2])
    prob.restrict_to_view(ptz_homographies(params, np.zeros((0, 3)), *camera))
    if config.free_center and free_center:
        return prob.search(CAMERA, params, iterations, camera=camera)
    p, cost = prob.search(CAMERA, params[:, :4], iterations, params[:, 4:], camera=camera)
    return np.concatenate([p, params[:, 4:]], axis=1), cost


def evaluate(levels: Sequence[DistanceLevel], template: FieldTemplate, hs: np.ndarray,
             index: int = 0, config: RefineConfig = RefineConfig(),
             budget: tuple[int, int] | None = None) -> np.ndarray:
    """Robust alignment cost (B,) of full-res homographies (B, 3, 3) at one level, unrefined
    (``budget``: see :class:`_LevelProblem`)."""
    level = levels[index]
    prob = _LevelProblem(level, template_model(template), config, index, budget)
    m = np.diag([level.scale, level.scale, 1.0]) @ hs
    prob.restrict_to_view(m)
    return prob.align(m).cost


@dataclass(frozen=True)
class ViewProblem:
    """One frame's alignment problem on the finest level around a camera's view, as the
    compiled kernels take it (for fits over several frames: :mod:`~sportscal_core.center_fit`)."""

    problem: tuple  # the kernels' view of the level (see :func:`align_batch`)
    camera: np.ndarray  # (4,) cx, cy (px of the camera's image), level scale, base tilt (rad)


def view_problem(levels: Sequence[DistanceLevel], template: FieldTemplate, cam: PTZCamera,
                 config: RefineConfig = RefineConfig()) -> ViewProblem:
    """The finest level's problem of an edge image (its pyramid) with the template points
    near ``cam``'s view (a camera for the edge image's size)."""
    finest = len(levels) - 1
    level = levels[finest]
    prob = _LevelProblem(level, template_model(template), config, finest)
    camera = np.array([cam.image_size[0] / 2.0, cam.image_size[1] / 2.0, level.scale,
                       cam.base_tilt])
    params = np.array([[np.log(cam.focal_length), cam.pan, cam.tilt, cam.roll, *cam.center]])
    prob.restrict_to_view(ptz_homographies(params, np.zeros((0, 3)), *camera))
    return ViewProblem(prob.problem, camera)


def _polish_acceptable(polished: np.ndarray, camera: np.ndarray, points: np.ndarray,
                       size: tuple[int, int], max_area_change: float) -> bool:
    """Whether a polished homography (3, 3) still describes the camera's view: the points
    (N, 3) that ``camera`` shows inside the image of ``size`` (w, h) stay in front of the
    camera, and the area scale changes at most ``max_area_change`` times."""
    def area(h: np.ndarray) -> float:
        return abs(np.linalg.det(h)) / np.linalg.norm(h) ** 3

    seen = _in_view(camera, points, size)
    if not np.all(np.isfinite(polished)) or not front_of_camera(polished, points[seen]).all():
        return False
    ratio = area(polished) / area(camera)
    return 1.0 / max_area_change <= ratio <= max_area_change


def refine(levels: Sequence[DistanceLevel], template: FieldTemplate,
           cams: Sequence[PTZCamera] | CameraBatch,
           config: RefineConfig = RefineConfig()) -> Alignment:
    """Multi-start refinement along ``config.schedule`` (all starts on the coarsest level, the
    best few on, ...), then the homography polish of the best. Cameras are for the
    full-resolution frame (one image size and base tilt)."""
    if not len(cams):
        raise ValueError("refine needs at least one starting camera")
    model = template_model(template)
    if not isinstance(cams, CameraBatch):
        cams = CameraBatch.from_array(np.array([[c.focal_length, c.pan, c.tilt, c.roll,
                                                 *c.center] for c in cams]),
                                      cams[0].image_size, cams[0].base_tilt)
    frame = (cams.image_size[0], cams.image_size[1], cams.base_tilt)
    params = cams.as_array()
    params[:, 0] = np.log(params[:, 0])
    finest = len(levels) - 1
    for index, iterations, keep, free in config.schedule:
        params, cost = _refine_stage(levels, model, params, frame, index, iterations, config,
                                     free)
        if keep < len(params):
            # rank on the finest level: the coarse level's wide truncation gives the basin,
            # not the evidence to choose between candidates that both roughly fit
            if index != finest:
                hs = ptz_homographies(params, np.zeros((0, 3)), frame[0] / 2.0,
                                      frame[1] / 2.0, 1.0, frame[2])
                cost = evaluate(levels, template, hs, finest, config, config.rank_points)
            params = params[np.argsort(cost)[:keep]]
    for truncation in config.tight_truncation_px:
        params, _ = _refine_stage(levels, model, params[:1], frame, finest,
                                  config.tight_iterations, config, True, truncation)
    p = params[0]
    cam = PTZCamera(float(np.exp(p[0])), float(p[1]), float(p[2]), p[4:7],
                    cams.image_size, float(p[3]), frame[2])
    level = levels[finest]
    prob = _LevelProblem(level, model, config, finest)
    s = np.diag([level.scale, level.scale, 1.0])
    camera = (frame[0] / 2.0, frame[1] / 2.0, level.scale, frame[2])
    m = ptz_homographies(params[:1], np.zeros((0, 3)), *camera)
    prob.restrict_to_view(m)
    # the centre free or held as the last stage solved it (a tight pass frees it)
    last_free = bool(config.tight_truncation_px or not config.schedule or config.schedule[-1][3])
    covariance = camera_covariance(prob.problem, p, camera, config.free_center and last_free)
    if config.polish_iterations:
        d, _ = prob.search(HOMOGRAPHY, np.zeros((1, 8)), config.polish_iterations, m0=m)
        polished = m @ (np.eye(3) + np.append(d[0], 0.0).reshape(3, 3))
        if _polish_acceptable(polished[0], m[0], prob.points, level.size,
                              config.polish_max_area_change):
            m = polished
    res = prob.align(m)
    solids = _structure_mask(cam, template, level, config)
    px = np.floor(prob.edge_px[:, :2]).astype(np.int64)
    precision, recall, n_vis, structure = prob.quality(res, counted=solids[px[:, 1],
                                                                          px[:, 0]] == 0)
    missing = prob.missing_line(res, m[0])
    unexplained = (_unexplained_stretch(level, template, m[0], config, solids)
                   if missing >= config.missing_line_px else 0.0)
    h = np.linalg.inv(s) @ m[0]
    return Alignment(h / np.linalg.norm(h), cam, float(precision[0]), float(recall[0]),
                     float(res.cost[0]), int(n_vis[0]), int(structure[0]), missing,
                     unexplained, bool(missing >= config.missing_line_px
                                       and unexplained >= config.unexplained_px), covariance)


def _structure_mask(cam: PTZCamera, template: FieldTemplate, level: DistanceLevel,
                    config: RefineConfig) -> np.ndarray:
    """(h, w) uint8 of the level: 1 where ``cam`` sees a goal or the net
    (:meth:`FieldTemplate.structures`, each its projected corners' convex hull, grown by
    the unexplained-stretch tolerance), 0 elsewhere and for one with a corner behind the
    camera."""
    w, h = level.size
    mask = np.zeros((h, w), np.uint8)
    tol = max(1, int(np.ceil(at_width(config.unexplained_tol_px, w))))
    for corners in template.structures():
        u, front = to_image(cam.P, corners)
        if not front.all():
            continue
        hull = cv2.convexHull(np.round(u * level.scale).astype(np.int32))
        cv2.fillConvexPoly(mask, hull, 1)
        cv2.polylines(mask, [hull], True, 1, 2 * tol)
    return mask


def _unexplained_stretch(level: DistanceLevel, template: FieldTemplate, m: np.ndarray,
                         config: RefineConfig, solids: np.ndarray | None = None) -> float:
    """Longest connected stretch (bounding-box diagonal, px at 1280 wide) of observed edge
    pixels farther than ``config.unexplained_tol_px`` from every marking of the template
    under the level homography ``m``, not counting those on a goal or the net (``solids``:
    :func:`_structure_mask`)."""
    w, h = level.size
    to_1280 = 1.0 / at_width(1.0, w)
    model = render_edges(m, template, (w, h), line_width_px=1.0, antialias=False)
    far = truncated_distance(model, 255.0) > config.unexplained_tol_px / to_1280
    if solids is not None:
        far &= solids == 0
    lit = np.zeros((h, w), np.uint8)
    xy = np.floor(level.edge_px[:, :2]).astype(np.int64)
    lit[xy[:, 1], xy[:, 0]] = 1
    # grow by the tolerance, so a stretch that crosses a marking (and loses the pixels near
    # it) stays one stretch
    grow = int(np.ceil(config.unexplained_tol_px / to_1280))
    lit = cv2.dilate(lit * far.astype(np.uint8), np.ones((2 * grow + 1,) * 2, np.uint8))
    n, _, box, _ = cv2.connectedComponentsWithStats(lit, connectivity=8)
    if n <= 1:
        return 0.0
    return float(np.hypot(box[1:, 2] - 2 * grow, box[1:, 3] - 2 * grow).max() * to_1280)


def _in_view(h: np.ndarray, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(N,) bool: homogeneous field points (N, 3) in front of the camera of H and inside the
    picture of ``size`` (w, h) px."""
    u, front = to_image(h, points)
    return front & (u[:, 0] >= 0) & (u[:, 0] <= size[0]) & (u[:, 1] >= 0) & (u[:, 1] <= size[1])


def visible_structure(template: FieldTemplate, h_full: np.ndarray, image_size: tuple[int, int],
                      min_length_m: float = 3.0) -> int:
    """What the markings in view pin down (1 per straight line, 2 per curve with at least
    ``min_length_m`` of marking inside the image): below about 3 a single image cannot
    determine the camera."""
    model = template_model(template)
    inside = _in_view(np.asarray(h_full, dtype=np.float64), model.points, image_size)
    counts = np.bincount(model.owner[inside], minlength=len(model.structure))
    min_points = max(1, round(min_length_m / POINT_SPACING_M))
    return int(((counts >= min_points) * model.structure).sum())
