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

Everything is batched over B candidate cameras (numpy arrays with a leading B axis), so the
coarse level refines every retrieved candidate at once; the best few continue to finer levels.
Two parametrisations share the residuals: the PTZ camera (log f, pan, tilt, roll, and from
the second level the centre; H stays physical) and, for a final polish at the finest level,
a free 8-parameter compositional homography update. Homographies are H_field_to_image of the
full-resolution frame in continuous pixel coordinates (pixel i covers [i, i+1), as the
metrics and the principal point w/2 assume); each level works on a resized copy and scales H
accordingly.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from .alignment_kernel import align_batch, points_near_view, ptz_homographies
from .camera import PTZCamera
from .engine import truncated_distance
from .fields import FieldTemplate

FIELD_MAP_RESOLUTION_M = 0.05
POINT_SPACING_M = 0.5
"""Spacing of the template marking points of :func:`template_model`."""
FIELD_MAP_MARGIN_M = 20.0


@dataclass(frozen=True)
class RefineConfig:
    """Refinement settings; pixel sizes are for a 1280-wide frame and scale with each level."""

    level_widths: tuple[int, ...] = (160, 320)
    """Working widths, coarse to fine (a 640 level costs ~15 ms more per frame and gains
    ~0.1 % IoU on the WorldCup benchmark)."""
    truncation_px: tuple[float, ...] = (160.0, 48.0)
    """Distance truncation of each level, px of a 1280-wide frame: wide on coarse levels for
    a wide basin, the paper's 30-50 px on the finest."""
    schedule: tuple[tuple[int, int, int, bool], ...] = ((0, 3, 4, False), (0, 5, 2, False),
                                                         (1, 6, 1, True))
    """Camera stages (level index, most LM iterations, candidates kept after it, centre
    free): every start is refined briefly on the coarsest level with its centre fixed, the
    best few further, the best on the finer level with its centre free (freeing it on the
    coarse level too made no difference on ``bench synthetic``)."""
    polish_iterations: int = 3
    """8-parameter homography iterations at the finest level (0: camera only)."""
    max_model_points: tuple[int, ...] = (150, 600)
    """Template marking points used at each level: those near the view, evenly thinned to at
    most this many (zoomed views keep the full 0.5 m spacing). 250 on the coarse level
    scored the same on ``bench worldcup``, slower; fewer on the finest loses precision."""
    max_observed_points: tuple[int, ...] = (150, 800)
    """Observed edge pixels kept at each level (evenly subsampled) for the backward term."""
    inlier_px: float = 4.0
    """A point within this distance (px at 1280 width) counts as aligned."""
    backward_weight: float = 1.0
    """Weight of the backward term relative to the forward term."""
    free_center: bool = True
    """Let the camera centre move in the stages that free it (False: never)."""


@dataclass(frozen=True)
class DistanceLevel:
    """One pyramid level of an observed edge image."""

    scale: float           # level px per full-res px
    size: tuple[int, int]  # (w, h) level px
    maps: np.ndarray       # (h, w, 3) float32: truncated distance (level px), d/dx, d/dy
    edge_px: np.ndarray    # (M, 3) homogeneous observed edge pixel centres, level px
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

    def __len__(self) -> int:
        return len(self._levels)

    def __getitem__(self, index: int) -> DistanceLevel:
        index = range(len(self._levels))[index]
        if self._levels[index] is None:
            self._levels[index] = self._compute(index)
        return self._levels[index]

    def computed(self) -> "DistancePyramid":
        """This pyramid with every level computed now (for per-stage timing)."""
        for i in range(len(self)):
            self[i]
        return self

    def _compute(self, index: int) -> DistanceLevel:
        cfg, edges = self.config, self.edges
        h, w = edges.shape
        lw = min(cfg.level_widths[index], w)
        lh = max(1, round(h * lw / w))
        small = edges if lw == w else cv2.resize(edges, (lw, lh), interpolation=cv2.INTER_AREA)
        binary = (small >= 48).astype(np.uint8) * 255
        trunc = cfg.truncation_px[index] * lw / 1280.0
        dist = truncated_distance(binary, trunc)
        maps = cv2.merge([dist, cv2.Sobel(dist, cv2.CV_32F, 1, 0, ksize=3, scale=0.125),
                          cv2.Sobel(dist, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)])
        ys, xs = np.nonzero(binary)
        step = max(1, -(-len(xs) // cfg.max_observed_points[index]))
        pts = np.stack([xs[::step] + 0.5, ys[::step] + 0.5, np.ones(len(xs[::step]))], axis=1)
        return DistanceLevel(lw / w, (lw, lh), maps, pts.astype(np.float64), trunc)


@dataclass(frozen=True)
class TemplateModel:
    """What the refinement needs of a template, computed once per template."""

    points: np.ndarray  # (N, 3) homogeneous marking points, field metres
    owner: np.ndarray   # (N,) polyline index of each point
    structure: np.ndarray  # (P,) what each polyline pins down: 0 spot, 1 straight, 2 curved
    maps: np.ndarray    # (h, w, 3) float32 top-down distance to the markings (m), d/dX, d/dY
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
    maps = cv2.merge([dist, cv2.Sobel(dist, cv2.CV_32F, 1, 0, ksize=3, scale=0.125 / res),
                      cv2.Sobel(dist, cv2.CV_32F, 0, 1, ksize=3, scale=0.125 / res)])
    model = TemplateModel(np.concatenate([pts, np.ones((len(pts), 1))], axis=1), owner,
                          structure, maps, to_map)
    for a in (model.points, model.owner, model.structure, model.maps, model.to_map):
        a.setflags(write=False)
    return model


class _LevelProblem:
    """Batched robust residuals at one pyramid level for level homographies M (B, 3, 3)
    (field metres -> level px), with normal equations w.r.t. vec(M) (compiled kernel)."""

    def __init__(self, level: DistanceLevel, model: TemplateModel, config: RefineConfig,
                 index: int):
        self.level, self.model, self.config = level, model, config
        self.sigma2 = (level.truncation / 3.0) ** 2
        self.max_points = config.max_model_points[index]
        self.points, self.owner = model.points, model.owner
        self.spacing_m = POINT_SPACING_M
        self.to_map = np.array([model.to_map[0, 0], model.to_map[0, 2], model.to_map[1, 2]])
        self.n_reference: np.ndarray | None = None
        """(B,) model points in view at the start; fewer in view later count as unaligned."""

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

    def align(self, m: np.ndarray, idx: np.ndarray | None = None,
              with_normal: bool = False) -> "_Residuals":
        """Residuals, cost and (``with_normal``) normal equations of M (b, 3, 3), the
        candidates ``idx`` (default: all) of the batch."""
        n_ref = np.full(len(m), -1, np.int64) if self.n_reference is None else \
            self.n_reference if idx is None else self.n_reference[idx]
        out = align_batch(np.ascontiguousarray(m, dtype=np.float64), self.points,
                          self.level.maps, self.level.edge_px, self.model.maps, self.to_map,
                          float(self.level.truncation), float(self.sigma2),
                          float(self.config.backward_weight), n_ref, with_normal)
        return _Residuals(*out)

    def quality(self, res: "_Residuals", min_length_m: float = 3.0) -> tuple[np.ndarray, ...]:
        """(precision, recall, visible points, markings structure) per candidate; structure
        sums what the aligned polylines (>= ``min_length_m`` aligned) pin down: 1 per
        straight line, 2 per curve (a homography needs about 3)."""
        inlier = self.config.inlier_px * self.level.size[0] / 1280.0
        aligned = res.rf < inlier
        prec = aligned.sum(1) / np.maximum(res.n_in, 1)
        rec = (res.rb < inlier).mean(1) if res.rb.shape[1] else np.zeros(len(res.n_in))
        n_poly = len(self.model.structure)
        counts = np.stack([np.bincount(self.owner[a], minlength=n_poly) for a in aligned])
        min_points = max(1, round(min_length_m / self.spacing_m))
        structure = ((counts >= min_points) * self.model.structure).sum(1)
        return prec, rec, res.n_in, structure


@dataclass(frozen=True)
class _Residuals:
    """What :func:`align_batch` returns for B homographies."""

    cost: np.ndarray  # (B,) robust cost in [0, 1]
    n_in: np.ndarray  # (B,) template points in view
    rf: np.ndarray    # (B, N) forward residuals, inf outside the view
    rb: np.ndarray    # (B, K) backward residuals
    jtj: np.ndarray   # (B, 9, 9) J^T W J w.r.t. vec(M)
    jtr: np.ndarray   # (B, 9) J^T W r


def _lm(prob: _LevelProblem, params: np.ndarray, to_m, dm_dp, iterations: int):
    """Batched Levenberg-Marquardt: params (B, P); M = to_m(params[idx], idx) (b, 3, 3) and
    its Jacobian dm_dp(params[idx], idx) (b, 9, P) for candidates idx. Each step evaluates
    only the candidates still searching. Returns (params, cost (B,))."""
    params = np.array(params, dtype=np.float64)
    everyone = np.arange(len(params))
    prob.n_reference = None
    res = prob.align(to_m(params, everyone), with_normal=iterations > 0)
    prob.n_reference = res.n_in
    cost = res.cost.copy()
    mu = np.full(len(params), 1e-3)
    active = np.flatnonzero(np.isfinite(cost) & (cost < 1.0))
    eye = np.eye(params.shape[1])
    jtj_m, jtr_m = res.jtj[active], res.jtr[active]
    for it in range(iterations):
        if not len(active):
            break
        if it:
            res = prob.align(to_m(params[active], active), active, with_normal=True)
            jtj_m, jtr_m = res.jtj, res.jtr
        d = dm_dp(params[active], active)
        dt = d.transpose(0, 2, 1)
        jtj = dt @ jtj_m @ d
        jtr = (dt @ jtr_m[..., None])[..., 0]
        diag = np.einsum("bii->bi", jtj)[:, :, None] * eye + 1e-12 * eye
        pending = np.arange(len(active))  # positions in ``active`` without a better step yet
        gain = np.zeros(len(active))
        for _ in range(4):
            idx = active[pending]
            try:
                delta = np.linalg.solve(jtj[pending] + mu[idx, None, None] * diag[pending],
                                        -jtr[pending, :, None])[..., 0]
            except np.linalg.LinAlgError:
                break
            finite = np.isfinite(delta).all(1)
            trial = params[idx] + np.where(finite[:, None], delta, 0.0)
            cost_t = prob.align(to_m(trial, idx), idx).cost
            better = finite & (cost_t < cost[idx])
            gain[pending[better]] = cost[idx[better]] - cost_t[better]
            params[idx[better]] = trial[better]
            cost[idx[better]] = cost_t[better]
            mu[idx] = np.where(better, np.maximum(mu[idx] * 0.3, 1e-7), mu[idx] * 8)
            pending = pending[~better]
            if not len(pending):
                break
        active = active[gain > 1e-3 * cost[active]]
    return params, cost


_CAMERA_STEPS = np.array([1e-6, 1e-7, 1e-7, 1e-7, 1e-5, 1e-5, 1e-5])


def _camera_arrays(cams: list[PTZCamera], free_center: bool) -> np.ndarray:
    """(B, 4 or 7) parameters log f, pan, tilt, roll [, cx, cy, cz]."""
    p = [[np.log(c.focal_length), c.pan, c.tilt, c.roll] + (list(c.center) if free_center else [])
         for c in cams]
    return np.array(p, dtype=np.float64)


def _camera_fns(centers: np.ndarray, image_size, base_tilt: float, scale: float):
    """M(p, idx) (b, 3, 3) and dvec(M)/dp (b, 9, P) of camera parameters p (b, P) of the
    candidates idx at one level; ``centers`` (B, 3) is used when p has no centre columns."""
    cx, cy = image_size[0] / 2.0, image_size[1] / 2.0

    def to_m(p: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return ptz_homographies(p, centers[idx], cx, cy, scale, base_tilt)

    def dm_dp(p: np.ndarray, idx: np.ndarray) -> np.ndarray:
        b, n = p.shape
        steps = _CAMERA_STEPS[:n]
        probe = np.concatenate([p[:, None, :] + np.diag(steps), p[:, None, :] - np.diag(steps)],
                               axis=1).reshape(-1, n)
        hp = ptz_homographies(probe, np.repeat(centers[idx], 2 * n, axis=0), cx, cy, scale,
                              base_tilt).reshape(b, 2 * n, 9)
        return ((hp[:, :n] - hp[:, n:]) / (2 * steps[None, :, None])).transpose(0, 2, 1)

    return to_m, dm_dp


def _homography_fns(m0: np.ndarray):
    """M(d, idx) = M0[idx] (I + A(d)) with 8 free entries (batched), and its constant
    Jacobian."""
    basis = np.zeros((8, 9))
    basis[np.arange(8), np.arange(8)] = 1.0
    jac = np.einsum("bij,kjl->bkil", m0, basis.reshape(8, 3, 3)).reshape(len(m0), 8, 9)
    jac = jac.transpose(0, 2, 1)

    def to_m(d: np.ndarray, idx: np.ndarray) -> np.ndarray:
        a = np.concatenate([d, np.zeros((len(d), 1))], axis=1).reshape(-1, 3, 3)
        return m0[idx] @ (np.eye(3) + a)

    return to_m, lambda d, idx: jac[idx]


def refine_level(levels: Sequence[DistanceLevel], template: FieldTemplate,
                 cams: list[PTZCamera], index: int, iterations: int, config: RefineConfig = RefineConfig(),
                 free_center: bool = True) -> tuple[list[PTZCamera], np.ndarray]:
    """Refine cameras (all at once) at pyramid level ``index``; returns them and their costs."""
    level = levels[index]
    prob = _LevelProblem(level, template_model(template), config, index)
    free = config.free_center and free_center
    centers = np.array([c.center for c in cams])
    to_m, dm_dp = _camera_fns(centers, cams[0].image_size, cams[0].base_tilt, level.scale)
    prob.restrict_to_view(to_m(_camera_arrays(cams, free), np.arange(len(cams))))
    p, cost = _lm(prob, _camera_arrays(cams, free), to_m, dm_dp, iterations)
    out = [PTZCamera(float(np.exp(r[0])), float(r[1]), float(r[2]),
                     r[4:7] if free else c.center, c.image_size, float(r[3]), c.base_tilt)
           for r, c in zip(p, cams)]
    return out, cost


def evaluate(levels: Sequence[DistanceLevel], template: FieldTemplate, hs: np.ndarray,
             index: int = 0, config: RefineConfig = RefineConfig()) -> np.ndarray:
    """Robust alignment cost (B,) of full-res homographies (B, 3, 3) at one level, unrefined."""
    level = levels[index]
    prob = _LevelProblem(level, template_model(template), config, index)
    m = np.diag([level.scale, level.scale, 1.0]) @ hs
    prob.restrict_to_view(m)
    return prob.align(m).cost


def refine(levels: Sequence[DistanceLevel], template: FieldTemplate, cams: list[PTZCamera],
           config: RefineConfig = RefineConfig()) -> Alignment:
    """Multi-start refinement along ``config.schedule`` (all starts on the coarsest level, the
    best few on, ...), then the homography polish of the best. Cameras are for the
    full-resolution frame."""
    if not cams:
        raise ValueError("refine needs at least one starting camera")
    finest = len(levels) - 1
    for index, iterations, keep, free in config.schedule:
        cams, cost = refine_level(levels, template, cams, index, iterations, config, free)
        if keep < len(cams):
            # rank on the finest level: the coarse level's wide truncation gives the basin,
            # not the evidence to choose between candidates that both roughly fit
            if index != finest:
                cost = evaluate(levels, template, np.stack([c.homography for c in cams]),
                                finest, config)
            cams = [cams[i] for i in np.argsort(cost)[:keep]]
    cam = cams[0]
    level = levels[finest]
    prob = _LevelProblem(level, template_model(template), config, finest)
    s = np.diag([level.scale, level.scale, 1.0])
    m = (s @ cam.homography)[None]
    prob.restrict_to_view(m)
    if config.polish_iterations:
        to_m, dm_dp = _homography_fns(m)
        d, _ = _lm(prob, np.zeros((1, 8)), to_m, dm_dp, config.polish_iterations)
        m = to_m(d, np.arange(1))
    prob.n_reference = None
    res = prob.align(m)
    precision, recall, n_vis, structure = prob.quality(res)
    h = np.linalg.inv(s) @ m[0]
    return Alignment(h / np.linalg.norm(h), cam, float(precision[0]), float(recall[0]),
                     float(res.cost[0]), int(n_vis[0]), int(structure[0]))


def visible_structure(template: FieldTemplate, h_full: np.ndarray, image_size: tuple[int, int],
                      min_length_m: float = 3.0) -> int:
    """What the markings in view pin down (1 per straight line, 2 per curve with at least
    ``min_length_m`` of marking inside the image): below about 3 a single image cannot
    determine the camera."""
    model = template_model(template)
    q = model.points @ np.asarray(h_full, dtype=np.float64).T
    with np.errstate(divide="ignore", invalid="ignore"):
        u = q[:, :2] / q[:, 2:3]
    w, h = image_size
    inside = (q[:, 2] > 1e-12) & (u[:, 0] >= 0) & (u[:, 0] <= w) & (u[:, 1] >= 0) & (u[:, 1] <= h)
    counts = np.bincount(model.owner[inside], minlength=len(model.structure))
    min_points = max(1, round(min_length_m / POINT_SPACING_M))
    return int(((counts >= min_points) * model.structure).sum())
