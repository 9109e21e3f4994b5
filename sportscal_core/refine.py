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

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from .camera import PTZCamera, homographies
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
    max_model_points: tuple[int, ...] = (250, 600)
    """Template marking points used at each level: those near the view, evenly thinned to at
    most this many (zoomed views keep the full 0.5 m spacing)."""
    max_observed_points: tuple[int, ...] = (250, 800)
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


def observe(edges: np.ndarray, config: RefineConfig = RefineConfig()) -> list[DistanceLevel]:
    """Distance pyramid (coarse to fine) of a uint8 edge image (white markings on black)."""
    if edges.ndim != 2 or edges.size == 0 or edges.dtype != np.uint8:
        raise ValueError(f"edge image must be non-empty 2-D uint8, got {edges.dtype} "
                         f"{edges.shape}")
    h, w = edges.shape
    levels = []
    for lw, trunc_full, n_obs in zip(config.level_widths, config.truncation_px,
                                     config.max_observed_points):
        lw = min(lw, w)
        lh = max(1, round(h * lw / w))
        small = edges if lw == w else cv2.resize(edges, (lw, lh), interpolation=cv2.INTER_AREA)
        binary = (small >= 48).astype(np.uint8) * 255
        trunc = trunc_full * lw / 1280.0
        dist = truncated_distance(binary, trunc)
        maps = cv2.merge([dist, cv2.Sobel(dist, cv2.CV_32F, 1, 0, ksize=3, scale=0.125),
                          cv2.Sobel(dist, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)])
        ys, xs = np.nonzero(binary)
        step = max(1, -(-len(xs) // n_obs))
        pts = np.stack([xs[::step] + 0.5, ys[::step] + 0.5, np.ones(len(xs[::step]))], axis=1)
        levels.append(DistanceLevel(lw / w, (lw, lh), maps, pts.astype(np.float64), trunc))
    return levels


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


def _sample(maps: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples (..., C) float64 of an (h, w, C) float32 map at float pixel coords of
    any shape (OpenCV remap: 1/32 px weights, border replicated)."""
    shape = x.shape
    n = x.size
    if n == 0:
        return np.zeros(shape + (maps.shape[2],))
    cols = min(n, 8192)
    rows = -(-n // cols)
    mx = np.zeros(rows * cols, np.float32)
    my = np.zeros(rows * cols, np.float32)
    mx[:n], my[:n] = x.ravel(), y.ravel()
    out = cv2.remap(maps, mx.reshape(rows, cols), my.reshape(rows, cols), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(rows * cols, -1)[:n].astype(np.float64).reshape(shape + (-1,))


class _LevelProblem:
    """Batched robust residuals at one pyramid level for level homographies M (B, 3, 3)
    (field metres -> level px), with Jacobians w.r.t. vec(M)."""

    def __init__(self, level: DistanceLevel, model: TemplateModel, config: RefineConfig,
                 index: int):
        self.level, self.model, self.config = level, model, config
        self.sigma2 = (level.truncation / 3.0) ** 2
        self.backward_weight = config.backward_weight
        self.max_points = config.max_model_points[index]
        self.points, self.owner = model.points, model.owner
        self.spacing_m = POINT_SPACING_M
        self.n_reference: np.ndarray | None = None
        """(B,) model points in view at the start; fewer in view later count as unaligned."""

    def restrict_to_view(self, m: np.ndarray, margin: float = 0.25) -> None:
        """Drop marking points far outside the view of every start M (B, 3, 3): at most a
        ``margin`` share of the image size beyond its border (zoomed views see few points)."""
        q = self.points @ m.transpose(0, 2, 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = q[..., :2] / q[..., 2:3]
        w, h = self.level.size
        near = (q[..., 2] > 0) & (u[..., 0] > -margin * w) & (u[..., 0] < (1 + margin) * w) & \
            (u[..., 1] > -margin * h) & (u[..., 1] < (1 + margin) * h)
        keep = np.flatnonzero(near.any(0))
        stride = max(1, -(-len(keep) // self.max_points))
        keep = keep[::stride]
        self.points, self.owner = self.points[keep], self.owner[keep]
        self.spacing_m = stride * POINT_SPACING_M

    def _rho(self, r: np.ndarray) -> np.ndarray:
        """Geman-McClure, scaled to 1 at the truncation."""
        t2 = self.level.truncation ** 2
        return r * r / (r * r + self.sigma2) * (t2 + self.sigma2) / t2

    def residuals(self, m: np.ndarray) -> dict:
        """Residuals of homographies M (B, 3, 3); invalid entries are marked in masks."""
        lv, md, t = self.level, self.model, self.level.truncation
        det = np.linalg.det(m)
        m = np.where(np.abs(det)[:, None, None] > 1e-300, m, np.eye(3))
        m_inv = np.linalg.inv(m)
        # forward: template marking points in view
        q = self.points @ m.transpose(0, 2, 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = q[..., :2] / q[..., 2:3]
        w, h = lv.size
        # continuous pixel coordinates (pixel i covers [i, i+1)); maps are sampled at indices
        inside = (q[..., 2] > 1e-12) & (u[..., 0] >= 0.5) & (u[..., 0] <= w - 0.5) & \
            (u[..., 1] >= 0.5) & (u[..., 1] <= h - 0.5)
        u = np.where(inside[..., None], u, 0.5)
        sf = _sample(lv.maps, u[..., 0] - 0.5, u[..., 1] - 0.5)
        rf = np.where(inside, sf[..., 0], t)
        # backward: observed edge pixels onto the field, distance to the nearest marking
        y = lv.edge_px @ m_inv.transpose(0, 2, 1)
        front = y[..., 2] > 1e-12
        with np.errstate(divide="ignore", invalid="ignore"):
            y = y / y[..., 2:3]
        mx = y[..., 0] * md.to_map[0, 0] + md.to_map[0, 2]
        my = y[..., 1] * md.to_map[1, 1] + md.to_map[1, 2]
        hm, wm = md.maps.shape[:2]
        on = front & (mx >= 0) & (mx < wm - 1) & (my >= 0) & (my < hm - 1)
        y = np.where(on[..., None], y, 0.0)
        mx, my = np.where(on, mx, 0.0), np.where(on, my, 0.0)
        sb = _sample(md.maps, mx, my)
        # image distance = field distance / |d(field distance)/d(pixel)| = F / |J^-T grad F|,
        # J = d pixel / d field (2x2); isotropic scale where the gradient is undefined (ridges)
        qb = y @ m.transpose(0, 2, 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            izb = 1.0 / qb[..., 2]
            ub = qb[..., :2] * izb[..., None]
            jm = (m[:, None, :2, :2] - ub[..., :, None] * m[:, None, 2:3, :2]) * \
                izb[..., None, None]
            g = sb[..., 1:]
            g_norm = np.linalg.norm(g, axis=-1)
            det_j = jm[..., 0, 0] * jm[..., 1, 1] - jm[..., 0, 1] * jm[..., 1, 0]
            n = g / np.maximum(g_norm, 1e-9)[..., None]
            jit = np.stack([jm[..., 1, 1] * n[..., 0] - jm[..., 1, 0] * n[..., 1],
                            jm[..., 0, 0] * n[..., 1] - jm[..., 0, 1] * n[..., 0]], axis=-1)
            scale = np.where(g_norm > 0.3, np.abs(det_j) / np.linalg.norm(jit, axis=-1),
                             np.sqrt(np.abs(det_j)))
            rb = np.where(on, np.minimum(np.nan_to_num(sb[..., 0] * scale, nan=t, posinf=t), t),
                          t)
        return {"m": m, "m_inv": m_inv, "rf": rf, "inside": inside, "u": u, "gf": sf[..., 1:],
                "rb": rb, "y": y, "gb": g, "scale": np.nan_to_num(scale)}

    def cost(self, res: dict) -> np.ndarray:
        """(B,) normalised robust cost in [0, 1]."""
        n_in = res["inside"].sum(1)
        n_ref = n_in if self.n_reference is None else np.maximum(self.n_reference, n_in)
        f = (np.where(res["inside"], self._rho(res["rf"]), 0.0).sum(1) + n_ref - n_in) / \
            np.maximum(n_ref, 1)
        f = np.where(n_in >= 8, f, 1.0)
        b = self._rho(res["rb"]).mean(1) if res["rb"].shape[1] else np.ones(len(f))
        wb = self.backward_weight
        return (f + wb * b) / (1 + wb)

    def normal_equations(self, res: dict, dm_dp: np.ndarray):
        """J^T W J (B, P, P) and J^T W r (B, P) for parameters with dvec(M)/dp (B, 9, P)."""
        t, s2, wb = self.level.truncation, self.sigma2, self.backward_weight
        rf, rb = res["rf"], res["rb"]
        # forward: d r / d m_ij = (grad . dproject(q))_i p_j
        q = self.points @ res["m"].transpose(0, 2, 1)
        iz = np.where(res["inside"], 1.0 / np.where(res["inside"], q[..., 2], 1.0), 0.0)
        gf = res["gf"]
        c = np.concatenate([gf * iz[..., None], (-(gf * res["u"]).sum(-1) * iz)[..., None]], -1)
        jf = (c[..., :, None] * self.points[None, :, None, :]).reshape(*rf.shape, 9)
        wf = np.where(rf < t, s2 / (rf * rf + s2) ** 2, 0.0) / \
            np.maximum(res["inside"].sum(1), 1)[:, None]
        # backward: x = pi(M^-1 q), dy/dm_ij = -M^-1[:, i] y_j (y normalised)
        y, gb = res["y"], res["gb"]
        cb = np.concatenate([gb, -(gb * y[..., :2]).sum(-1, keepdims=True)], -1) @ res["m_inv"]
        jb = -(cb[..., :, None] * y[..., None, :]).reshape(*rb.shape, 9) * res["scale"][..., None]
        wbk = np.where(rb < t, s2 / (rb * rb + s2) ** 2, 0.0) * wb / max(rb.shape[1], 1)
        jfp, jbp = jf @ dm_dp, jb @ dm_dp
        jf_w = jfp.transpose(0, 2, 1) * wf[:, None, :]
        jb_w = jbp.transpose(0, 2, 1) * wbk[:, None, :]
        jtj = jf_w @ jfp + jb_w @ jbp
        jtr = (jf_w @ rf[..., None] + jb_w @ rb[..., None])[..., 0]
        return jtj, jtr

    def quality(self, res: dict, min_length_m: float = 3.0) -> tuple[np.ndarray, ...]:
        """(precision, recall, visible points, markings structure) per candidate; structure
        sums what the aligned polylines (>= ``min_length_m`` aligned) pin down: 1 per
        straight line, 2 per curve (a homography needs about 3)."""
        inlier = self.config.inlier_px * self.level.size[0] / 1280.0
        n_in = res["inside"].sum(1)
        aligned = res["inside"] & (res["rf"] < inlier)
        prec = aligned.sum(1) / np.maximum(n_in, 1)
        rec = (res["rb"] < inlier).mean(1) if res["rb"].shape[1] else np.zeros(len(n_in))
        n_poly = len(self.model.structure)
        counts = np.stack([np.bincount(self.owner[a], minlength=n_poly) for a in aligned])
        min_points = max(1, round(min_length_m / self.spacing_m))
        structure = ((counts >= min_points) * self.model.structure).sum(1)
        return prec, rec, n_in, structure


def _lm(prob: _LevelProblem, params: np.ndarray, to_m, dm_dp, iterations: int):
    """Batched Levenberg-Marquardt: params (B, P); M = to_m(params) (B, 3, 3), Jacobian
    dm_dp(params) (B, 9, P). Returns (params, cost (B,), residuals)."""
    res = prob.residuals(to_m(params))
    prob.n_reference = res["inside"].sum(1)
    cost = prob.cost(res)
    mu = np.full(len(params), 1e-3)
    active = np.isfinite(cost) & (cost < 1.0)
    eye = np.eye(params.shape[1])
    for _ in range(iterations):
        if not active.any():
            break
        jtj, jtr = prob.normal_equations(res, dm_dp(params))
        diag = np.einsum("bii->bi", jtj)[:, :, None] * eye + 1e-12 * eye
        improved = np.zeros(len(params), bool)
        for _ in range(4):
            try:
                delta = np.linalg.solve(jtj + mu[:, None, None] * diag, -jtr[..., None])[..., 0]
            except np.linalg.LinAlgError:
                break
            delta = np.where((active & ~improved)[:, None] & np.isfinite(delta), delta, 0.0)
            trial = params + delta
            res_t = prob.residuals(to_m(trial))
            cost_t = prob.cost(res_t)
            better = (cost_t < cost) & active & ~improved
            gain = np.where(better, cost - cost_t, 0.0)
            params = np.where(better[:, None], trial, params)
            res = {k: np.where(better.reshape((-1,) + (1,) * (v.ndim - 1)), res_t[k], v)
                   for k, v in res.items()}
            cost = np.where(better, cost_t, cost)
            mu = np.where(better, np.maximum(mu * 0.3, 1e-7), np.where(active & ~improved,
                                                                        mu * 8, mu))
            improved |= better
            if improved[active].all():
                break
        active &= improved & (gain > 1e-3 * cost)
    return params, cost, res


_CAMERA_STEPS = np.array([1e-6, 1e-7, 1e-7, 1e-7, 1e-5, 1e-5, 1e-5])


def _camera_arrays(cams: list[PTZCamera], free_center: bool) -> np.ndarray:
    """(B, 4 or 7) parameters log f, pan, tilt, roll [, cx, cy, cz]."""
    p = [[np.log(c.focal_length), c.pan, c.tilt, c.roll] + (list(c.center) if free_center else [])
         for c in cams]
    return np.array(p, dtype=np.float64)


def _camera_fns(centers: np.ndarray, image_size, base_tilt: float, scale: float):
    """M(p) (B, 3, 3) and dvec(M)/dp (B, 9, P) of camera parameters at one level; ``centers``
    (B, 3) is used when p has no centre columns."""
    s = np.diag([scale, scale, 1.0])

    def hs(p: np.ndarray, c: np.ndarray) -> np.ndarray:
        center = p[:, 4:7] if p.shape[1] > 4 else c
        return s @ homographies(np.exp(p[:, 0]), p[:, 1], p[:, 2], p[:, 3], center, image_size,
                                base_tilt)

    def to_m(p: np.ndarray) -> np.ndarray:
        return hs(p, centers)

    def dm_dp(p: np.ndarray) -> np.ndarray:
        b, n = p.shape
        steps = _CAMERA_STEPS[:n]
        probe = np.concatenate([p[:, None, :] + np.diag(steps), p[:, None, :] - np.diag(steps)],
                               axis=1).reshape(-1, n)
        hp = hs(probe, np.repeat(centers, 2 * n, axis=0)).reshape(b, 2 * n, 9)
        return ((hp[:, :n] - hp[:, n:]) / (2 * steps[None, :, None])).transpose(0, 2, 1)

    return to_m, dm_dp


def _homography_fns(m0: np.ndarray):
    """M(d) = M0 (I + A(d)) with 8 free entries (batched), and its constant Jacobian."""
    basis = np.zeros((8, 9))
    basis[np.arange(8), np.arange(8)] = 1.0
    jac = np.einsum("bij,kjl->bkil", m0, basis.reshape(8, 3, 3)).reshape(len(m0), 8, 9)
    jac = jac.transpose(0, 2, 1)

    def to_m(d: np.ndarray) -> np.ndarray:
        a = np.concatenate([d, np.zeros((len(d), 1))], axis=1).reshape(-1, 3, 3)
        return m0 @ (np.eye(3) + a)

    return to_m, lambda d: jac


def refine_level(levels: list[DistanceLevel], template: FieldTemplate, cams: list[PTZCamera],
                 index: int, iterations: int, config: RefineConfig = RefineConfig(),
                 free_center: bool = True) -> tuple[list[PTZCamera], np.ndarray]:
    """Refine cameras (all at once) at pyramid level ``index``; returns them and their costs."""
    level = levels[index]
    prob = _LevelProblem(level, template_model(template), config, index)
    free = config.free_center and free_center
    centers = np.array([c.center for c in cams])
    to_m, dm_dp = _camera_fns(centers, cams[0].image_size, cams[0].base_tilt, level.scale)
    prob.restrict_to_view(to_m(_camera_arrays(cams, free)))
    p, cost, _ = _lm(prob, _camera_arrays(cams, free), to_m, dm_dp, iterations)
    out = [PTZCamera(float(np.exp(r[0])), float(r[1]), float(r[2]),
                     r[4:7] if free else c.center, c.image_size, float(r[3]), c.base_tilt)
           for r, c in zip(p, cams)]
    return out, cost


def evaluate(levels: list[DistanceLevel], template: FieldTemplate, hs: np.ndarray,
             index: int = 0, config: RefineConfig = RefineConfig()) -> np.ndarray:
    """Robust alignment cost (B,) of full-res homographies (B, 3, 3) at one level, unrefined."""
    level = levels[index]
    prob = _LevelProblem(level, template_model(template), config, index)
    m = np.diag([level.scale, level.scale, 1.0]) @ hs
    prob.restrict_to_view(m)
    return prob.cost(prob.residuals(m))


def refine(levels: list[DistanceLevel], template: FieldTemplate, cams: list[PTZCamera],
           config: RefineConfig = RefineConfig()) -> Alignment:
    """Multi-start refinement along ``config.schedule`` (all starts on the coarsest level, the
    best few on, ...), then the homography polish of the best. Cameras are for the
    full-resolution frame."""
    if not cams:
        raise ValueError("refine needs at least one starting camera")
    for index, iterations, keep, free in config.schedule:
        cams, cost = refine_level(levels, template, cams, index, iterations, config, free)
        order = np.argsort(cost)[:keep]
        cams = [cams[i] for i in order]
    cam = cams[0]
    finest = levels[-1]
    model = template_model(template)
    prob = _LevelProblem(finest, model, config, len(levels) - 1)
    s = np.diag([finest.scale, finest.scale, 1.0])
    m = (s @ cam.homography)[None]
    prob.restrict_to_view(m)
    if config.polish_iterations:
        to_m, dm_dp = _homography_fns(m)
        d, _, res = _lm(prob, np.zeros((1, 8)), to_m, dm_dp, config.polish_iterations)
        m = to_m(d)
    prob.n_reference = None
    res = prob.residuals(m)
    precision, recall, n_vis, structure = prob.quality(res)
    h = np.linalg.inv(s) @ m[0]
    return Alignment(h / np.linalg.norm(h), cam, float(precision[0]), float(recall[0]),
                     float(prob.cost(res)[0]), int(n_vis[0]), int(structure[0]))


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
