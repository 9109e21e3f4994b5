"""Issue 15's edge corruption for tests, written apart from the feature training's
augmentation (``features/training.py``, ``synth/``) so that the tests do not measure what
the features were trained on: 10-30 occluders on the markings, 1-3 large missing regions,
5-15 clutter strokes 2-4 px wide and up to 3 full-width board edges near the top, on a
1280x720 edge image (white markings on black). Until ``sportscal bench noise`` levels exist."""
from __future__ import annotations

import cv2
import numpy as np


def corrupt_edges(edges: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A corrupted copy of a uint8 edge image (sizes in px of a 1280-wide frame)."""
    out = edges.copy()
    h, w = out.shape
    s = w / 1280.0
    lit = np.argwhere(out > 0)
    if len(lit):  # occluders (players) sitting on the markings
        for y, x in lit[rng.integers(0, len(lit), rng.integers(10, 31))]:
            half = (rng.uniform(6, 20) * s, rng.uniform(15, 45) * s)
            cv2.rectangle(out, (int(x - half[0]), int(y - half[1])),
                          (int(x + half[0]), int(y + half[1])), 0, -1)
    for _ in range(rng.integers(1, 4)):  # large missing regions (graphics, shadow, detector)
        cw, ch = rng.uniform(150, 400) * s, rng.uniform(100, 300) * s
        x0, y0 = rng.uniform(-0.1 * w, w - 0.5 * cw), rng.uniform(-0.1 * h, h - 0.5 * ch)
        cv2.rectangle(out, (int(x0), int(y0)), (int(x0 + cw), int(y0 + ch)), 0, -1)
    for _ in range(rng.integers(5, 16)):  # clutter strokes: players' edges, graphics
        x0, y0 = rng.uniform(0, w), rng.uniform(0, h)
        length, angle = rng.uniform(40, 300) * s, rng.uniform(0, np.pi)
        x1, y1 = x0 + length * np.cos(angle), y0 + length * np.sin(angle)
        cv2.line(out, (int(x0), int(y0)), (int(x1), int(y1)), 255,
                 max(1, int(round(rng.uniform(2, 4) * s))), cv2.LINE_AA)
    for _ in range(rng.integers(0, 4)):  # board edges across the whole width near the top
        y0 = rng.uniform(0.0, 0.3) * h
        y1 = y0 + rng.uniform(-0.04, 0.04) * h
        cv2.line(out, (0, int(y0)), (w - 1, int(y1)), 255,
                 max(1, int(round(rng.uniform(2, 4) * s))), cv2.LINE_AA)
    return out
