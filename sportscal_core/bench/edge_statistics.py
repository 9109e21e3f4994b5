"""What an edge image holds against its true pose: per-marking coverage and gaps, line width and
position, and clutter components away from every marking.

All lengths are in px of a 1280-wide frame (``REF_WIDTH_PX``; an image of width W is scaled by
1280 / W), positions in the frame as fractions of width and height (0..1, origin top-left).

Markings are sampled every ``FIELD_STEP_M`` along the template, projected with the true
H_field_to_image and cut into *runs* (the stretch of one polyline inside the frame). At every
sample the edge image is read along the marking's normal within +-``SEARCH_PX``:

* a sample is *present* when an edge pixel (> 127) lies in that window; the window is wide enough
  to hold a line whose true position is off by a few px (hand-labelled keypoints);
* of the edge run nearest the sample: its *width* (ink along the normal, px) and its *offset*
  (ink centroid along the normal, px) where the run does not touch the window's ends (a crossing
  marking or a blob would);
* per run a straight trend offset = a + b * arc length is fitted (least squares); a wrong
  homography from noisy labels displaces a marking smoothly, so the trend is counted as label
  error and only the *residual* about it as the detector's position noise.

Clutter: edge pixels farther than ``SEARCH_PX`` + 2 px from every true marking, as 8-connected
components of at least ``MIN_CLUTTER_AREA_PX`` px; each with its length (a bar of the same
second moments) and mean thickness (area / length), its widest stroke (from the distance inside
it: a thin outline is long but thin-stroked), its axis angle, its centroid and whether it lies on
the projected playing surface (players, shadows) or off it (boards, crowd, score graphics).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..camera import ImageSize, to_image
from ..engine import render_edges, render_surface_mask
from ..fields import FieldTemplate

REF_WIDTH_PX = 1280
"""Lengths are reported in px of a frame this wide."""
FIELD_STEP_M = 0.1
"""Spacing of marking samples along the template, m."""
SEARCH_PX = 8.0
"""Half-width of the window read along a marking's normal, px at 1280 (label error + width)."""
MIN_RUN_PX = 30.0
"""Shortest visible run of a marking that is measured, px at 1280."""
MIN_CLUTTER_AREA_PX = 4
"""Smallest clutter component counted, px (native resolution)."""
STROKE_ELONGATION = 4.0
"""Clutter components at least this elongated (length / thickness) are strokes, else blobs."""


CLUTTER_COLUMNS = ("length_px", "thickness_px", "angle_deg", "x", "y", "on_surface", "stroke_px")
"""Columns of :attr:`FrameStatistics.clutter`."""


@dataclass(frozen=True)
class MarkingRun:
    """One polyline's stretch inside the frame: samples in image px with their unit normals."""

    marking: int
    points: np.ndarray
    """(K, 2) image px."""
    normals: np.ndarray
    """(K, 2) unit normals."""
    arc: np.ndarray
    """(K,) image arc length from the run's start, px (native)."""

    @property
    def length(self) -> float:
        return float(self.arc[-1])


def marking_runs(h: np.ndarray, template: FieldTemplate, size: ImageSize,
                 step_m: float = FIELD_STEP_M) -> list[MarkingRun]:
    """Every visible stretch of every template polyline through H_field_to_image ``h``."""
    w, hgt = size
    pts, ids = template.sample_points_with_ids(step_m)
    xy, front = to_image(np.asarray(h, np.float64), pts)
    xy[~front] = 0.0  # finite, and cut below as outside
    inside = front & (xy[:, 0] >= 0) & (xy[:, 0] <= w - 1) & (xy[:, 1] >= 0) & (xy[:, 1] <= hgt - 1)
    runs = []
    for marking in np.unique(ids):
        idx = np.flatnonzero(ids == marking)
        keep = inside[idx]
        step = np.r_[0.0, np.hypot(*np.diff(xy[idx], axis=0).T)]
        # a break where a sample leaves the frame or consecutive samples jump (behind camera)
        cut = ~keep | (step > 0.25 * w)
        seg_id = np.cumsum(cut)
        for s in np.unique(seg_id[keep]):
            sel = idx[keep & (seg_id == s)]
            if len(sel) < 5:
                continue
            p = xy[sel]
            tangent = np.gradient(p, axis=0)
            norm = np.hypot(*tangent.T)
            good = norm > 1e-9
            if good.sum() < 5:
                continue
            p, tangent = p[good], tangent[good] / norm[good, None]
            arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(p, axis=0).T))]
            if arc[-1] * REF_WIDTH_PX / w < MIN_RUN_PX:
                continue
            runs.append(MarkingRun(int(marking), p, np.c_[-tangent[:, 1], tangent[:, 0]], arc))
    return runs


@dataclass
class Profiles:
    """Readings of an edge image across one run's samples (native px)."""

    present: np.ndarray
    """(K,) bool: an edge pixel within the window."""
    width: np.ndarray
    """(K,) ink width of the nearest edge run along the normal, px; NaN where not clean."""
    offset: np.ndarray
    """(K,) ink centroid along the normal, px; NaN where not clean."""


def read_profiles(edges: np.ndarray, run: MarkingRun, half_px: float) -> Profiles:
    """Edge image read along the normal of every sample of ``run`` within +-``half_px``."""
    s = max(2, int(round(half_px)))
    o = np.arange(-s, s + 1, dtype=np.float32)
    coords = run.points[:, None, :] + o[None, :, None] * run.normals[:, None, :]
    prof = cv2.remap(edges, coords[..., 0].astype(np.float32), coords[..., 1].astype(np.float32),
                     cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    prof = prof.astype(np.float32) / 255.0
    on = prof > 0.5
    present = on.any(axis=1)
    start = on & ~np.c_[np.zeros((len(on), 1), bool), on[:, :-1]]
    run_id = np.cumsum(start, axis=1) * on
    nearest = np.argmin(np.where(on, np.abs(o)[None, :], np.inf), axis=1)
    rid = run_id[np.arange(len(on)), nearest]
    mask = (run_id == rid[:, None]) & on
    # the ink of the run and its anti-aliased fringe (one sample either side)
    fringe = mask | np.c_[mask[:, 1:], np.zeros((len(on), 1), bool)] \
        | np.c_[np.zeros((len(on), 1), bool), mask[:, :-1]]
    ink = prof * fringe
    total = ink.sum(axis=1)
    clean = present & ~mask[:, 0] & ~mask[:, -1]
    with np.errstate(invalid="ignore", divide="ignore"):
        offset = (ink * o[None, :]).sum(axis=1) / total
    return Profiles(present, np.where(clean, total, np.nan), np.where(clean, offset, np.nan))


@dataclass
class FrameStatistics:
    """Everything measured on one edge image, px at 1280 (see module doc)."""

    run_missing: list[float] = field(default_factory=list)
    """Per run: share of its length with no edge (0..1)."""
    run_length: list[float] = field(default_factory=list)
    gap_length: list[float] = field(default_factory=list)
    """Every gap (stretch of absent samples), px."""
    width: list[float] = field(default_factory=list)
    """Per clean sample: ink width, px."""
    offset_raw: list[float] = field(default_factory=list)
    """Per clean sample: offset from the labelled marking, px."""
    offset_trend: list[float] = field(default_factory=list)
    """Per clean sample: the run's straight-trend offset (label error), px."""
    offset_residual: list[float] = field(default_factory=list)
    """Per clean sample: offset minus trend (detector position noise), px."""
    clutter: np.ndarray = field(default_factory=lambda: np.zeros((0, len(CLUTTER_COLUMNS))))
    """(C, 7), :data:`CLUTTER_COLUMNS`: length px, thickness px (area / length), angle deg
    (0..180, image x axis, clockwise), centroid x, y (fractions of the frame), on the playing
    surface (1) or off (0), stroke px (the widest stroke: 2 x the largest distance inside - 1)."""
    clutter_area_share: float = 0.0
    """Clutter px / frame px."""




def _fit_trend(arc: np.ndarray, offset: np.ndarray) -> np.ndarray | None:
    ok = ~np.isnan(offset)
    if ok.sum() < 10:
        return None
    a = np.c_[np.ones(ok.sum()), arc[ok]]
    coef, *_ = np.linalg.lstsq(a, offset[ok], rcond=None)
    return coef[0] + coef[1] * arc


def _gaps(present: np.ndarray, arc: np.ndarray) -> list[float]:
    """Lengths (native px) of the stretches of absent samples, each counted to the midpoints
    between its end samples and their present neighbours."""
    mid = np.r_[arc[0], 0.5 * (arc[1:] + arc[:-1]), arc[-1]]
    absent = np.r_[False, ~present, False].astype(np.int8)
    d = np.diff(absent)
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [float(mid[b] - mid[a]) for a, b in zip(starts, stops)]


def _sample_weights(arc: np.ndarray) -> np.ndarray:
    mid = np.r_[arc[0], 0.5 * (arc[1:] + arc[:-1]), arc[-1]]
    return np.diff(mid)


def clutter_components(edges: np.ndarray, h: np.ndarray, template: FieldTemplate,
                       near_px: float) -> tuple[np.ndarray, float]:
    """(C, 7) clutter components (:data:`CLUTTER_COLUMNS`, native px) and their area share."""
    hgt, w = edges.shape
    thin = render_edges(h, template, (w, hgt), line_width_px=1, antialias=False)
    radius = int(np.ceil(near_px))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    near = cv2.dilate(thin, disc) > 0
    mask = ((edges > 127) & ~near).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    area = stats[:, cv2.CC_STAT_AREA].astype(np.float64)
    keep = np.flatnonzero(area >= MIN_CLUTTER_AREA_PX)
    keep = keep[keep > 0]
    if not len(keep):
        return np.zeros((0, len(CLUTTER_COLUMNS))), 0.0
    ys, xs = np.nonzero(labels)
    lab = labels[ys, xs]
    cnt = np.bincount(lab, minlength=n).astype(np.float64)
    mx, my = (np.bincount(lab, v, minlength=n) / np.maximum(cnt, 1) for v in (xs, ys))
    cxx = np.bincount(lab, (xs - mx[lab]) ** 2, minlength=n) / np.maximum(cnt, 1) + 1 / 12
    cyy = np.bincount(lab, (ys - my[lab]) ** 2, minlength=n) / np.maximum(cnt, 1) + 1 / 12
    cxy = np.bincount(lab, (xs - mx[lab]) * (ys - my[lab]), minlength=n) / np.maximum(cnt, 1)
    tr, det = cxx + cyy, cxx * cyy - cxy ** 2
    lam1 = 0.5 * tr + np.sqrt(np.maximum(0.25 * tr ** 2 - det, 0.0))
    length = np.sqrt(12.0 * lam1)                 # a uniform bar of the same variance
    thickness = np.maximum(area / np.maximum(length, 1e-9), 1.0)
    angle = np.degrees(0.5 * np.arctan2(2 * cxy, cxx - cyy)) % 180.0
    inner = np.zeros(n)
    np.maximum.at(inner, lab, cv2.distanceTransform(mask, cv2.DIST_L2, 3)[ys, xs])
    stroke = np.maximum(2.0 * inner - 1.0, 1.0)
    surface = render_surface_mask(h, template, (w, hgt))
    cx = np.clip(np.round(mx).astype(int), 0, w - 1)
    cy = np.clip(np.round(my).astype(int), 0, hgt - 1)
    on = (surface[cy, cx] > 0).astype(np.float64)
    k = keep
    table = np.c_[length[k], thickness[k], angle[k], mx[k] / w, my[k] / hgt, on[k], stroke[k]]
    return table, float(area[k].sum() / (w * hgt))


def measure_edges(edges: np.ndarray, h: np.ndarray, template: FieldTemplate) -> FrameStatistics:
    """Statistics (module doc) of a uint8 edge image against its true H_field_to_image ``h``."""
    hgt, w = edges.shape
    scale = REF_WIDTH_PX / w
    half = SEARCH_PX / scale
    out = FrameStatistics()
    for run in marking_runs(h, template, (w, hgt)):
        prof = read_profiles(edges, run, half)
        weights = _sample_weights(run.arc)
        out.run_length.append(run.length * scale)
        out.run_missing.append(float(weights[~prof.present].sum() / max(weights.sum(), 1e-9)))
        out.gap_length += [g * scale for g in _gaps(prof.present, run.arc)]
        ok = ~np.isnan(prof.width)
        out.width += (prof.width[ok] * scale).tolist()
        trend = _fit_trend(run.arc, prof.offset)
        if trend is None:
            continue
        out.offset_raw += (prof.offset[ok] * scale).tolist()
        out.offset_trend += (trend[ok] * scale).tolist()
        out.offset_residual += ((prof.offset[ok] - trend[ok]) * scale).tolist()
    table, share = clutter_components(edges, h, template, half + 2.0)
    table[:, [0, 1, 6]] *= scale
    out.clutter, out.clutter_area_share = table, share
    return out


QUANTILES = np.linspace(0.0, 1.0, 101)
"""Distributions are stored as these quantiles (0, 1, ..., 100 %)."""
COMPONENT_SAMPLE = 400
"""Clutter components kept per summary (evenly through the list) for resampling."""


def _q(values: list[float] | np.ndarray) -> list[float]:
    v = np.asarray(values, np.float64)
    return np.round(np.quantile(v, QUANTILES), 4).tolist() if v.size else []


def _robust_std(values: list[float]) -> float:
    v = np.asarray(values, np.float64)
    return float(1.4826 * np.median(np.abs(v - np.median(v)))) if v.size else 0.0


def summarise(frames: list[FrameStatistics]) -> dict:
    """Pooled statistics of many frames (the layout of ``noise_measured.json`` per detector):
    distributions as 101 quantiles, clutter counts per frame and class, a sample of clutter
    components (:data:`CLUTTER_COLUMNS`) and headline figures under ``headline``."""
    pool = {k: [v for f in frames for v in getattr(f, k)]
            for k in ("run_missing", "run_length", "gap_length", "width", "offset_raw",
                      "offset_trend", "offset_residual")}
    clutter = np.concatenate([f.clutter for f in frames]) if frames \
        else np.zeros((0, len(CLUTTER_COLUMNS)))
    on_counts = [int(f.clutter[:, 5].sum()) for f in frames]
    off_counts = [int(len(f.clutter) - f.clutter[:, 5].sum()) for f in frames]
    frame_width = [float(np.median(f.width)) for f in frames if f.width]
    visible = float(np.sum(pool["run_length"]))
    elong = clutter[:, 0] / clutter[:, 1] if len(clutter) else np.zeros(0)
    path_ratio = clutter[:, 1] / clutter[:, 6] if len(clutter) else np.zeros(0)
    pick = np.unique(np.linspace(0, len(clutter) - 1, min(len(clutter), COMPONENT_SAMPLE))
                     .round().astype(int)) if len(clutter) else np.zeros(0, int)
    x, y = (clutter[:, 3], clutter[:, 4]) if len(clutter) else (np.zeros(0), np.zeros(0))
    corner = ((x < 0.3) | (x > 0.7)) & ((y < 0.15) | (y > 0.85))
    grid = np.histogram2d(np.clip(y, 0, 0.999), np.clip(x, 0, 0.999), bins=3,
                          range=[[0, 1], [0, 1]])[0] / max(len(clutter), 1)
    headline = {
        "frames": len(frames),
        "runs": len(pool["run_missing"]),
        "run_missing_mean": float(np.mean(pool["run_missing"])) if frames else 0.0,
        "run_missing_median": float(np.median(pool["run_missing"])) if frames else 0.0,
        "runs_wholly_missing_share": float(np.mean(np.asarray(pool["run_missing"]) > 0.95)),
        "gaps_per_1000px": 1000.0 * len(pool["gap_length"]) / max(visible, 1e-9),
        "gap_length_median_px": float(np.median(pool["gap_length"])) if pool["gap_length"] else 0.0,
        "width_median_px": float(np.median(pool["width"])) if pool["width"] else 0.0,
        "offset_raw_abs_median_px": float(np.median(np.abs(pool["offset_raw"]))),
        "offset_trend_abs_median_px": float(np.median(np.abs(pool["offset_trend"]))),
        "offset_trend_abs_p90_px": float(np.quantile(np.abs(pool["offset_trend"]), 0.9)),
        "offset_residual_std_px": _robust_std(pool["offset_residual"]),
        "clutter_per_frame_mean": float(np.mean(np.add(on_counts, off_counts))),
        "clutter_per_frame_median": float(np.median(np.add(on_counts, off_counts))),
        "clutter_on_surface_share": float(clutter[:, 5].mean()) if len(clutter) else 0.0,
        "clutter_length_median_px": float(np.median(clutter[:, 0])) if len(clutter) else 0.0,
        "clutter_length_p90_px": float(np.quantile(clutter[:, 0], 0.9)) if len(clutter) else 0.0,
        "clutter_thickness_median_px": float(np.median(clutter[:, 1])) if len(clutter) else 0.0,
        "clutter_stroke_share": float(np.mean(elong >= STROKE_ELONGATION)) if len(elong) else 0.0,
        "clutter_stroke_px_median": float(np.median(clutter[:, 6])) if len(clutter) else 0.0,
        "clutter_path_ratio_median": float(np.median(path_ratio)) if len(clutter) else 0.0,
        "clutter_top_band_share": float(np.mean(y < 0.15)) if len(y) else 0.0,
        "clutter_corner_share": float(np.mean(corner)) if len(y) else 0.0,
        "clutter_area_share_mean": float(np.mean([f.clutter_area_share for f in frames])),
    }
    return {
        "headline": {k: round(v, 4) for k, v in headline.items()},
        "run_missing": _q(pool["run_missing"]),
        "gap_length_px": _q(pool["gap_length"]),
        "width_px": _q(pool["width"]),
        "frame_width_px": _q(frame_width),
        "offset_residual_px": _q(pool["offset_residual"]),
        "offset_trend_abs_px": _q(np.abs(pool["offset_trend"])),
        "clutter_per_frame": {"on_surface": _q(on_counts), "off_surface": _q(off_counts)},
        "clutter_length_px": _q(clutter[:, 0]),
        "clutter_thickness_px": _q(clutter[:, 1]),
        "clutter_grid_3x3": np.round(grid, 4).tolist(),
        "clutter_components": {"columns": list(CLUTTER_COLUMNS),
                               "rows": np.round(clutter[pick], 4).tolist()},
    }
