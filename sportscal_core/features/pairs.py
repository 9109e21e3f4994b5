"""Training pairs of the siamese edge feature (Chen & Little, Sec. III-B): labelled camera
pairs from a venue prior and their rendered, corrupted edge images (numpy and OpenCV only;
the benches corrupt edges with :func:`augment_edges` too).

Pairs
    A pivot camera is drawn from the venue prior. Its partner is, in equal shares,
    (a) a *positive*: pan, tilt and focal length moved within the paper's similarity thresholds
    (|dpan| < 1 deg, |dtilt| < 0.5 deg, |df| < 30 px at 1280 px width), (b) a *hard negative*:
    moved further (|dpan| <= 4 deg, |dtilt| <= 2 deg, |df| <= 10 % of f), or (c) a *random
    negative*: an independent camera from the prior. Partners of (a) and (b) get the pivot's
    centre jittered by ``center_jitter`` x the prior's centre std per axis. Every label is
    recomputed from the actual parameter differences by :func:`similar`, so labels always follow
    the thresholds (a hard negative that lands inside them is a positive).

Images
    Rendered on the fly at 320 x 180 with :func:`sportscal_core.engine.render_edges` (1 px
    antialiased, 1 px aliased or 2 px lines), then lightly corrupted like real detected edges
    (:func:`augment_edges`): occluded blobs and erased stretches of the markings (players,
    shadows, missed detections), a few clutter lines and blobs (players' outlines, boards),
    weaker responses.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from ..camera import REFERENCE_WIDTH_PX, CameraBatch, at_width
from ..engine import render_edges
from .siamese import INPUT_SIZE

__all__ = ["SIMILAR_PAN_DEG", "SIMILAR_TILT_DEG", "SIMILAR_FOCAL_PX", "similar", "PairBatch",
           "PairSampler", "augment_edges"]

SIMILAR_PAN_DEG = 1.0
SIMILAR_TILT_DEG = 0.5
SIMILAR_FOCAL_PX = 30.0
"""Similarity thresholds of the paper (Sec. IV); the focal one is px at 1280 px image width."""


def similar(a: np.ndarray, b: np.ndarray, image_width: float = REFERENCE_WIDTH_PX,
            pan_deg: float = SIMILAR_PAN_DEG, tilt_deg: float = SIMILAR_TILT_DEG,
            focal_px: float = SIMILAR_FOCAL_PX) -> np.ndarray:
    """(N,) bool: cameras ``a`` and ``b`` (N, 7) (``CameraBatch.as_array``) count as similar.

    Similar means |dpan| < ``pan_deg``, |dtilt| < ``tilt_deg`` and |df| < ``focal_px`` (px at
    1280 px width, scaled to ``image_width``, the width the focal lengths refer to). The
    centres do not enter (the paper's definition).
    """
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    dpan = np.abs(np.angle(np.exp(1j * (a[:, 1] - b[:, 1]))))
    dtilt = np.abs(a[:, 2] - b[:, 2])
    df = np.abs(a[:, 0] - b[:, 0])
    return ((dpan < np.radians(pan_deg)) & (dtilt < np.radians(tilt_deg))
            & (df < at_width(focal_px, image_width)))


# --------------------------------------------------------------------------- augmentation


def augment_edges(img: np.ndarray, rng: np.random.Generator, strength: float = 1.0) -> None:
    """Corrupt one uint8 (h, w) edge image in place like a real field-marking detection.

    Occlusion blobs and erased stretches centred on marking pixels, clutter lines and blobs
    anywhere, and now and then weaker (dimmer) markings. ``strength`` scales the counts.
    """
    h, w = img.shape
    s = h / 180.0  # sizes are given for 320 x 180
    on = np.flatnonzero(img > 127)
    if len(on):
        for _ in range(rng.poisson(2.0 * strength)):  # occluded blobs (players, ball, shadow)
            c = on[rng.integers(len(on))]
            ax = (int(rng.integers(2, 10) * s), int(rng.integers(3, 16) * s))
            cv2.ellipse(img, (int(c % w), int(c // w)), ax, 0.0, 0.0, 360.0, 0, -1)
        for _ in range(rng.poisson(1.0 * strength)):  # erased stretches (missed detections)
            c = on[rng.integers(len(on))]
            ang, length = rng.uniform(0, np.pi), rng.uniform(10, 60) * s
            dx, dy = 0.5 * length * np.cos(ang), 0.5 * length * np.sin(ang)
            x, y = c % w, c // w
            cv2.line(img, (int(x - dx), int(y - dy)), (int(x + dx), int(y + dy)), 0,
                     max(2, int(rng.integers(3, 8) * s)))
        if rng.random() < 0.05 * strength:  # a large missed region (heavy shadow)
            x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
            cv2.rectangle(img, (x0, y0), (x0 + int(rng.integers(30, 120) * s),
                                          y0 + int(rng.integers(20, 80) * s)), 0, -1)
    for _ in range(rng.poisson(1.0 * strength)):  # clutter lines (boards, shirts, goal posts)
        x, y = rng.uniform(0, w), rng.uniform(0, h)
        ang, length = rng.uniform(0, np.pi), rng.uniform(5, 80) * s
        cv2.line(img, (int(x), int(y)), (int(x + length * np.cos(ang)),
                                         int(y + length * np.sin(ang))), 255, 1, cv2.LINE_AA)
    for _ in range(rng.poisson(1.5 * strength)):  # clutter blobs (players' outlines)
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        ax = (max(1, int(rng.integers(1, 4) * s)), max(1, int(rng.integers(2, 8) * s)))
        cv2.ellipse(img, (x, y), ax, 0.0, 0.0, 360.0, 255, 1, cv2.LINE_AA)
    if rng.random() < 0.2 * strength:  # weak responses
        np.multiply(img, rng.uniform(0.5, 1.0), out=img, casting="unsafe")


# --------------------------------------------------------------------------- pairs


@dataclass
class PairBatch:
    """Pairs of edge images with labels (1 similar, 0 dissimilar) and their cameras."""

    x1: np.ndarray  # (N, h, w) uint8
    x2: np.ndarray  # (N, h, w) uint8
    labels: np.ndarray  # (N,) float32
    cams1: np.ndarray  # (N, 7) CameraBatch.as_array()
    cams2: np.ndarray  # (N, 7)
    kind: np.ndarray  # (N,) int8: 0 positive, 1 hard negative, 2 random negative (as drawn)


class PairSampler:
    """Draws labelled image pairs from a venue prior and renders them (see module docstring)."""

    def __init__(self, prior: Any, template: Any, image_size: tuple[int, int] = INPUT_SIZE,
                 positive_fraction: float = 0.5, hard_fraction: float = 0.5,
                 center_jitter: float = 0.25, hard_pan_deg: float = 4.0,
                 hard_tilt_deg: float = 2.0, hard_focal_frac: float = 0.1,
                 augment: bool = True, augment_prob: tuple[float, float] = (0.5, 0.9),
                 thick_prob: float = 0.25, aliased_prob: float = 0.25) -> None:
        if not 0.0 <= positive_fraction <= 1.0 or not 0.0 <= hard_fraction <= 1.0:
            raise ValueError("positive_fraction and hard_fraction must lie in [0, 1]")
        self.prior, self.template = prior, template
        self.image_size = (int(image_size[0]), int(image_size[1]))
        self.positive_fraction, self.hard_fraction = positive_fraction, hard_fraction
        self.center_jitter = float(center_jitter)
        self.hard = (np.radians(hard_pan_deg), np.radians(hard_tilt_deg), float(hard_focal_frac))
        self.augment, self.augment_prob = augment, augment_prob
        self.thick_prob, self.aliased_prob = thick_prob, aliased_prob
        self.width = float(prior.image_size[0])
        self.thresholds = (np.radians(SIMILAR_PAN_DEG), np.radians(SIMILAR_TILT_DEG),
                           at_width(SIMILAR_FOCAL_PX, self.width))

    def cameras(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray]:
        """(cams1, cams2, kind) for ``n`` pairs, as (n, 7) arrays."""
        batch, where = self.prior.sample_positions(n, seed=int(rng.integers(2**63)))
        a = batch.as_array()
        std = np.array([p.center_std for p in self.prior.positions])[where]
        n_pos = int(round(n * self.positive_fraction))
        n_hard = int(round((n - n_pos) * self.hard_fraction))
        kind = np.repeat(np.array([0, 1, 2], dtype=np.int8), [n_pos, n_hard, n - n_pos - n_hard])
        b = a.copy()
        near = kind < 2
        m = int(near.sum())
        pan_t, tilt_t, f_t = self.thresholds
        box = np.where(kind[near, None] == 0,
                       np.array([pan_t, tilt_t, f_t]) * 0.999,
                       np.column_stack([np.full(m, self.hard[0]), np.full(m, self.hard[1]),
                                        self.hard[2] * a[near, 0]]))
        d = rng.uniform(-1.0, 1.0, (m, 3)) * box
        b[near, 1] += d[:, 0]
        b[near, 2] += d[:, 1]
        b[near, 0] = np.maximum(b[near, 0] + d[:, 2], 0.2 * a[near, 0])
        b[near, 4:7] += rng.normal(0.0, 1.0, (m, 3)) * self.center_jitter * std[near]
        far = ~near
        if far.any():
            b[far] = self.prior.sample(int(far.sum()), seed=int(rng.integers(2**63))).as_array()
        return a, b, kind

    def render(self, cams: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N, h, w) uint8 edge images of (N, 7) cameras, with random line styles."""
        batch = CameraBatch.from_array(cams, self.prior.image_size)
        hs = batch.homographies(self.image_size)
        w, h = self.image_size
        out = np.empty((len(cams), h, w), dtype=np.uint8)
        u = rng.random(len(cams))
        styles = ((u < self.thick_prob, 2, True),
                  ((u >= self.thick_prob) & (u < self.thick_prob + self.aliased_prob), 1, False),
                  (u >= self.thick_prob + self.aliased_prob, 1, True))
        for sel, width, aa in styles:
            if sel.any():
                out[sel] = render_edges(hs[sel], self.template, self.image_size,
                                        line_width_px=width, antialias=aa, workers=1)
        return out

    def sample(self, n: int, rng: np.random.Generator) -> PairBatch:
        """``n`` labelled, rendered (and augmented) pairs."""
        a, b, kind = self.cameras(n, rng)
        x = self.render(np.concatenate([a, b]), rng)
        x1, x2 = x[:n], x[n:]
        if self.augment:
            for imgs, p in zip((x1, x2), self.augment_prob):
                for i in np.flatnonzero(rng.random(n) < p):
                    augment_edges(imgs[i], rng)
        labels = similar(a, b, self.width).astype(np.float32)
        return PairBatch(x1, x2, labels, a, b, kind)
