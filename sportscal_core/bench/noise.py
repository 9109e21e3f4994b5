"""Evaluation noise for edge images, measured on real detections: levels ``light``, ``real`` and
``harsh`` of the benches' ``--noise`` option.

This model is for *testing* only and shares no code or parameters with the feature training's
augmentation (``features/training.py``) or the synthetic broadcast renderer (``synth/``): the
features are trained on one noise model and judged on this other one.

Parameters come from ``noise_measured.json`` beside this module, written by
``sportscal bench noise --measure`` (the product's detectors on the labelled dev stills of the
real-footage set and the two WorldCup frames; ``edge_statistics`` says what is measured and how).
Lengths there are px of a 1280-wide frame and are scaled to the frame drawn.

A noisy edge image of a true homography is drawn as:

1. every visible marking run (``edge_statistics.marking_runs``) loses a share of its length
   drawn from the measured per-run missing shares (x ``missing_scale``), cut into gaps whose
   lengths are drawn from the measured gap lengths, placed uniformly along the run;
2. the markings' centrelines are inked at the frame's line width, drawn from the measured
   per-frame median widths (anti-aliased by distance to the centreline);
3. the inked markings are displaced by a smooth random field (isotropic, correlation length
   ``JITTER_CELL_PX``) whose std is the measured residual position noise (x ``jitter_scale``);
   the labels' own error (the per-run straight trend, see ``edge_statistics``) is *not* added;
4. clutter components are added: per frame as many on-surface and off-surface components as
   drawn from the measured per-frame counts (x ``clutter_scale``), each a measured component
   (length, thickness, angle, place in the frame) drawn again from the stored sample and
   drawn as a bar (strokes) or a filled ellipse (blobs) with its length, thickness (second
   moments) and area, kept on its side of the surface border and away from every marking.

Every draw of a distribution picks a quantile u ~ U(``quantile_range``) of the measured one.

Measured (``noise_measured.json``: 111 labelled dev stills of ``eagle_premier_league``, 960x540,
and WorldCup frames 16 and 17; the classical detector at commit 797a82c; px at 1280 wide):

* markings: a visible run misses 27 % of its length on average (median 9 %; 12 % of runs are
  missing altogether), in 4.2 gaps per 1000 px of marking, median gap 19 px;
* line width 5.3 px (median ink across the line); position noise about the per-run label trend
  0.82 px (robust std); the trend itself, i.e. the labels' error, median 0.84 px, p90 2.3 px;
* clutter: 29 components per frame (median 20), 99 % on the playing surface (players,
  shadows, the broadcaster's logo; the detector masks boards and crowd), median length 33 px,
  thickness 5.3 px, widest stroke 4.9 px, 63 % elongated (length >= 4 x thickness), 13 % in the
  frame's corners (score graphics, logos), 6 % in the top 15 % of the frame.

The network detector (stored beside) misses a little more (29 %) in shorter gaps (median 9 px),
draws thinner lines (4.0 px) and thinner, shorter clutter (median 10 px long, 2.7 px thick).

Levels (``LEVELS``), all from the product's default detector (``MEASURED_DETECTOR``):

========  =============  ==============  =============  ============  ================
level     missing_scale  quantile_range  clutter_scale  jitter_scale  meaning
========  =============  ==============  =============  ============  ================
light     0.5            0 .. 1          0.5            0.5           half the real noise
real      1              0 .. 1          1              1             as measured
harsh     1              0.5 .. 1        1              1.5           the worse half of every
                                                                      measured distribution
                                                                      (each draw as bad as a real
                                                                      frame's median or worse),
                                                                      1.5 x the position noise
========  =============  ==============  =============  ============  ================

Harsh stays within what was measured: its per-frame clutter counts are those of the worse half of
the real frames (median 19 on the surface, p90 58, the worst frame 137), not a multiple of them.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from ..camera import ImageSize
from ..engine import render_edges, render_surface_mask
from ..fields import FieldTemplate
from .edge_statistics import (CLUTTER_COLUMNS, QUANTILES, REF_WIDTH_PX, SEARCH_PX,
                              STROKE_ELONGATION, marking_runs)

MEASURED = Path(__file__).with_name("noise_measured.json")
"""Statistics measured on real detections (``sportscal bench noise --measure``)."""
MEASURED_DETECTOR = "classical"
"""Whose statistics the levels use: the product's default detector."""
JITTER_CELL_PX = 40.0
"""Correlation length of the position jitter field, px at 1280."""
_PLACE_TRIES = 20
SOLID_PATH_RATIO = 1.3
"""A clutter component no thicker (area / length) than this many strokes is drawn solid."""
_WALK_STEP_PX = 1.5
_WALK_TURN_STD = (0.0, 0.05, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.1)
"""Heading change per step (rad) of the wandering strokes tried."""


@dataclass(frozen=True)
class NoiseLevel:
    """Multipliers of the measured noise (module doc)."""

    name: str
    missing_scale: float
    quantile_range: tuple[float, float]
    clutter_scale: float
    jitter_scale: float


LEVELS: dict[str, NoiseLevel] = {
    "light": NoiseLevel("light", 0.5, (0.0, 1.0), 0.5, 0.5),
    "real": NoiseLevel("real", 1.0, (0.0, 1.0), 1.0, 1.0),
    "harsh": NoiseLevel("harsh", 1.0, (0.5, 1.0), 1.0, 1.5),
}
"""The ``--noise`` levels, mildest first."""


@lru_cache(maxsize=4)
def load_measured(path: str = str(MEASURED)) -> dict:
    """The measured statistics file (JSON, read without running code)."""
    with open(path, encoding="utf-8") as f:
        return json.load(f)


class EdgeNoiseModel:
    """Draws noisy edge images of true homographies at one level (module doc)."""

    def __init__(self, level: NoiseLevel | str, measured: dict | None = None) -> None:
        self.level = LEVELS[level] if isinstance(level, str) else level
        doc = measured if measured is not None else load_measured()
        stats = doc["detectors"][MEASURED_DETECTOR] if "detectors" in doc else doc
        self._q = {k: np.asarray(stats[k], np.float64)
                   for k in ("run_missing", "gap_length_px", "frame_width_px")}
        self._counts = {k: np.asarray(v, np.float64) for k, v in stats["clutter_per_frame"].items()}
        rows = np.asarray(stats["clutter_components"]["rows"], np.float64)
        rows = rows.reshape(-1, len(CLUTTER_COLUMNS))
        self._components = {True: rows[rows[:, 5] > 0.5], False: rows[rows[:, 5] <= 0.5]}
        self._jitter_px = float(stats["headline"]["offset_residual_std_px"])

    @property
    def name(self) -> str:
        return self.level.name

    def _draw(self, quantiles: np.ndarray, rng: np.random.Generator) -> float:
        lo, hi = self.level.quantile_range
        return float(np.interp(rng.uniform(lo, hi), QUANTILES, quantiles))

    def render(self, h: np.ndarray, template: FieldTemplate, size: ImageSize,
               rng: np.random.Generator) -> np.ndarray:
        """uint8 (height, width) noisy edge image of H_field_to_image ``h`` (field m -> px)."""
        w, hgt = size
        scale = w / REF_WIDTH_PX
        centre = render_edges(h, template, size, line_width_px=1, antialias=False)
        dist_to_marking = cv2.distanceTransform(np.where(centre > 0, 0, 255).astype(np.uint8),
                                                cv2.DIST_L2, 5)
        width = max(1.0, self._draw(self._q["frame_width_px"], rng) * scale)
        self._cut_gaps(centre, marking_runs(h, template, size), width, scale, rng)
        dist = cv2.distanceTransform(np.where(centre > 0, 0, 255).astype(np.uint8),
                                     cv2.DIST_L2, 5)
        ink = np.clip(0.5 * width + 0.5 - dist, 0.0, 1.0)
        ink = self._jitter(ink, scale, rng)
        edges = np.round(255.0 * ink).astype(np.uint8)
        surface = render_surface_mask(h, template, size) > 0
        self._add_clutter(edges, surface, dist_to_marking, scale, rng)
        return edges

    def _cut_gaps(self, centre: np.ndarray, runs: list, width: float, scale: float,
                  rng: np.random.Generator) -> None:
        """Erase gaps from the 1-px centrelines, each lengthened by the line width (the ink's
        round ends fill that much of it back)."""
        erase = max(3, int(math.ceil(width)) + 2)
        for run in runs:
            share = min(1.0, self.level.missing_scale * self._draw(self._q["run_missing"], rng))
            target = share * run.length
            gaps = np.zeros(len(run.arc), bool)
            absent = np.zeros(len(run.arc), bool)
            for _ in range(64):
                remaining = target - _covered(run.arc, gaps)
                if remaining <= 0:
                    break
                g = min(self._draw(self._q["gap_length_px"], rng) * scale, run.length)
                if g > remaining and rng.random() > remaining / g:
                    break   # the last gap kept with odds remaining / g: the share on average
                free = np.flatnonzero(~gaps)   # starts where the run is still whole
                start = min(run.arc[free[rng.integers(len(free))]], run.length - g)
                gaps |= (run.arc >= start) & (run.arc <= start + g)
                absent |= (run.arc >= start - 0.5 * width) & (run.arc <= start + g + 0.5 * width)
            if absent.any():
                _erase_samples(centre, run.points, absent, erase)

    def _jitter(self, ink: np.ndarray, scale: float, rng: np.random.Generator) -> np.ndarray:
        sigma = self.level.jitter_scale * self._jitter_px * scale
        if sigma <= 0:
            return ink
        hgt, w = ink.shape
        cell = JITTER_CELL_PX * scale
        gw, gh = int(math.ceil(w / cell)) + 3, int(math.ceil(hgt / cell)) + 3
        field = []
        for _ in range(2):
            coarse = rng.normal(size=(gh, gw)).astype(np.float32)
            fine = cv2.resize(coarse, (int(gw * cell), int(gh * cell)),
                              interpolation=cv2.INTER_CUBIC)[:hgt, :w]
            field.append(fine * np.float32(sigma / max(float(fine.std()), 1e-6)))
        gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(hgt, dtype=np.float32))
        return cv2.remap(ink.astype(np.float32), gx + field[0], gy + field[1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def _add_clutter(self, edges: np.ndarray, surface: np.ndarray, dist_to_marking: np.ndarray,
                     scale: float, rng: np.random.Generator) -> None:
        hgt, w = edges.shape
        clutter = np.zeros_like(edges)
        for on_surface, key in ((True, "on_surface"), (False, "off_surface")):
            pool = self._components[on_surface]
            count = self.level.clutter_scale * self._draw(self._counts[key], rng)
            n = int(count) + int(rng.random() < count - int(count))
            region = surface if on_surface else ~surface
            if not len(pool) or not n or not region.any():
                continue
            for _ in range(n):
                length, thick, angle, fx, fy, _, stroke = pool[rng.integers(len(pool))]
                length, thick, stroke = length * scale, thick * scale, stroke * scale
                clearance = SEARCH_PX * scale + 2.0 + 0.5 * length
                place = _place(region, dist_to_marking, clearance, (fx * w, fy * hgt), rng)
                if place is not None:
                    _draw_component(clutter, place, length, thick, angle, stroke, rng)
        np.maximum(edges, clutter, out=edges)


def _covered(arc: np.ndarray, absent: np.ndarray) -> float:
    mid = np.r_[arc[0], 0.5 * (arc[1:] + arc[:-1]), arc[-1]]
    return float(np.diff(mid)[absent].sum())


def _erase_samples(img: np.ndarray, points: np.ndarray, absent: np.ndarray, thickness: int) -> None:
    """Black out the stretches of ``points`` flagged ``absent`` (polylines, ``thickness`` px)."""
    d = np.diff(np.r_[0, absent.astype(np.int8), 0])
    for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)):
        pts = np.round(points[a:b] * 8).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [pts], False, 0, thickness, cv2.LINE_8, shift=3)
        if b - a == 1:
            cv2.circle(img, tuple(int(v) for v in pts[0, 0]), thickness * 4, 0, -1, shift=3)


def _place(region: np.ndarray, dist_to_marking: np.ndarray, clearance: float,
           wanted: tuple[float, float], rng: np.random.Generator) -> tuple[float, float] | None:
    """A centre near ``wanted`` (else anywhere) inside ``region`` and ``clearance`` px from
    every marking; None when none is found."""
    hgt, w = region.shape
    for k in range(_PLACE_TRIES):
        if k < _PLACE_TRIES // 2:
            x, y = wanted[0] + rng.normal(0, 0.03 * w), wanted[1] + rng.normal(0, 0.03 * hgt)
        else:
            x, y = rng.uniform(0, w), rng.uniform(0, hgt)
        xi, yi = int(x), int(y)
        if 0 <= xi < w and 0 <= yi < hgt and region[yi, xi] \
                and dist_to_marking[yi, xi] > clearance:
            return x, y
    return None


def _draw_component(img: np.ndarray, centre: tuple[float, float], length: float, thick: float,
                    angle_deg: float, stroke: float, rng: np.random.Generator) -> None:
    """One clutter component, white on ``img``, of the given second-moment ``length``, mean
    ``thick``ness (area / length), axis angle and widest ``stroke``: a component about as thick
    as its stroke is solid (a bar when elongated, else an ellipse); a thinner stroke wanders
    (a random walk of path length area / stroke whose extent comes closest to ``length``)."""
    a = math.radians(angle_deg)
    if thick <= SOLID_PATH_RATIO * stroke:
        if length / max(thick, 1e-6) >= STROKE_ELONGATION:
            # a filled rotated rectangle; the inclusive fill adds about 1 px to either size
            d = np.array([math.cos(a), math.sin(a)]) * 0.5 * max(length - 1.0, 1.0)
            n = np.array([-math.sin(a), math.cos(a)]) * 0.5 * max(thick - 1.0, 0.0)
            c = np.asarray(centre)
            corners = np.array([c - d - n, c + d - n, c + d + n, c - d + n])
            cv2.fillPoly(img, [np.round(corners * 8).astype(np.int32)], 255, cv2.LINE_8, shift=3)
            return
        semi_major = length / math.sqrt(3.0)            # variance a^2/4 = length^2/12
        semi_minor = length * thick / (math.pi * semi_major)
        axes = (int(round(8 * max(semi_major - 0.5, 0.5))),
                int(round(8 * max(semi_minor - 0.5, 0.5))))
        cv2.ellipse(img, (int(round(8 * centre[0])), int(round(8 * centre[1]))), axes,
                    angle_deg, 0.0, 360.0, 255, -1, cv2.LINE_8, shift=3)
        return
    pts = _wandering_path(length * thick / stroke, length, a, rng) + np.asarray(centre)
    # OpenCV strokes thickness t 1 px (t = 1) or 2 * ((t + 1) // 2) + 1 px wide
    t = 1 if stroke < 2.0 else 2 * max(1, int(round((stroke - 1.0) / 2.0)))
    cv2.polylines(img, [np.round(pts * 8).astype(np.int32).reshape(-1, 1, 2)], False, 255, t,
                  cv2.LINE_8, shift=3)


def _wandering_path(path_px: float, extent_px: float, angle: float,
                    rng: np.random.Generator) -> np.ndarray:
    """(K, 2) points, centred at 0, of a random walk ``path_px`` long whose second-moment
    extent comes closest to ``extent_px``, its axis turned to ``angle`` (rad)."""
    k = max(3, int(path_px / _WALK_STEP_PX))
    turns = rng.normal(size=k)
    best, best_err = None, np.inf
    for kappa in _WALK_TURN_STD:
        heading = np.cumsum(kappa * turns)
        p = np.cumsum(_WALK_STEP_PX * np.c_[np.cos(heading), np.sin(heading)], axis=0)
        p -= p.mean(axis=0)
        cov = p.T @ p / len(p)
        evals, evecs = np.linalg.eigh(cov)
        err = abs(math.sqrt(12.0 * evals[-1]) - extent_px)
        if err < best_err:
            axis = math.atan2(evecs[1, -1], evecs[0, -1])
            c, s = math.cos(angle - axis), math.sin(angle - axis)
            best, best_err = p @ np.array([[c, s], [-s, c]]), err
    return best


def noise_model(level: str) -> EdgeNoiseModel:
    """The model of a level name (``light``, ``real``, ``harsh``), measured parameters loaded once."""
    if level not in LEVELS:
        raise ValueError(f"unknown noise level {level!r}; choose one of {', '.join(LEVELS)}")
    return _cached_model(level)


@lru_cache(maxsize=len(LEVELS))
def _cached_model(level: str) -> EdgeNoiseModel:
    return EdgeNoiseModel(level)
