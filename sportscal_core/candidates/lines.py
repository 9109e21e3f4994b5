"""Straight lines of an edge image: a Hough transform of the observed edge pixels, peaks
refitted by total least squares on the pixels near them."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..camera import at_width
from ..refine import DistancePyramid

ANGLES = 180
"""Hough angle bins over 180 deg (1 deg each); peaks are refitted, so the bin only has to
separate lines."""


@dataclass(frozen=True)
class ImageLines:
    """Straight lines of one edge image, in full-resolution continuous pixel coordinates
    (pixel i covers [i, i+1)), most supported first."""

    lines: np.ndarray     # (L, 3) a, b, c with a x + b y + c = 0 and a^2 + b^2 = 1
    ends: np.ndarray      # (L, 2, 2) ends (x, y) px of the longest supported run
    support: np.ndarray   # (L,) observed edge length on the line, px

    def __len__(self) -> int:
        return len(self.lines)


def find_lines(levels: DistancePyramid, max_lines: int = 10, min_length_px: float = 80.0,
               band_px: float = 6.0, max_gap_px: float = 48.0,
               max_pixels: int = 1500, width: int = 640) -> ImageLines:
    """The ``max_lines`` best supported straight lines of the edge image.

    The edge pixels of the pyramid's copy ``width`` px wide (at most ``max_pixels``, evenly
    thinned: the cost does not grow with the width, the precision does) vote in
    a (angle, offset) accumulator; each peak, best first, takes the pixels within
    ``band_px`` of it that no earlier line took, is refitted to them by total least squares
    and keeps the longest run of them with gaps under ``max_gap_px``; a run shorter than
    ``min_length_px`` is no line. Lengths in px of a 1280-wide frame."""
    h, w = levels.edges.shape
    lw = min(width, w)
    s = lw / w
    size = (lw, max(1, round(h * lw / w)))
    lit = cv2.findNonZero((levels.resized(size) >= 48).astype(np.uint8))
    if lit is None:
        return ImageLines(np.zeros((0, 3)), np.zeros((0, 2, 2)), np.zeros(0))
    pts = lit.reshape(-1, 2).astype(np.float64) + 0.5
    to_level = at_width(1.0, lw)
    if len(pts) > max_pixels:
        pts = pts[::-(-len(pts) // max_pixels)]
    theta = (np.arange(ANGLES) + 0.5) * np.pi / ANGLES
    normals = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    diag = float(np.hypot(*size))
    rho = (pts @ normals.T + diag).astype(np.float32)  # (P, A), offsets shifted to be >= 0
    bins = int(np.ceil(2 * diag)) + 1
    votes = np.bincount((np.arange(ANGLES) * bins + rho.astype(np.int64)).ravel(),
                        minlength=ANGLES * bins).reshape(ANGLES, bins).astype(np.float64)
    votes += np.roll(votes, 1, axis=1)  # a 1-px-wide line spreads over two offset bins
    free = np.ones(len(pts), bool)
    band, gap, min_len = band_px * to_level, max_gap_px * to_level, min_length_px * to_level
    lines, ends, support = [], [], []
    flat = votes.ravel()
    top = np.argpartition(-flat, 8 * max_lines)[:8 * max_lines]
    for peak in top[np.argsort(-flat[top])]:
        if len(lines) == max_lines:
            break
        a, r = divmod(int(peak), bins)
        if votes[a, r] < min_len / 2:
            break
        near = free & (np.abs(rho[:, a] - r) < band)
        if near.sum() < min_len / 2:
            continue
        line = _fit(pts[near])
        near = free & (np.abs(pts @ line[:2] + line[2]) < band)
        run = _longest_run(pts, near, line, gap)
        if run is None or np.hypot(*(run[1] - run[0])) < min_len:
            continue
        free &= ~near
        lines.append(line / np.array([1.0, 1.0, s]))
        ends.append(run / s)
        support.append(near.sum() / to_level)
    if not lines:
        return ImageLines(np.zeros((0, 3)), np.zeros((0, 2, 2)), np.zeros(0))
    return ImageLines(np.array(lines), np.array(ends), np.array(support))


def _fit(pts: np.ndarray) -> np.ndarray:
    """Total least squares line (a, b, c), a^2 + b^2 = 1, through points (P, 2)."""
    mean = pts.mean(0)
    d = pts - mean
    normal = np.linalg.eigh(d.T @ d)[1][:, 0]
    return np.array([normal[0], normal[1], -normal @ mean])


def _longest_run(pts: np.ndarray, near: np.ndarray, line: np.ndarray,
                 gap: float) -> np.ndarray | None:
    """Ends (2, 2) on ``line`` of the longest run of the ``near`` points whose consecutive
    gaps along the line are under ``gap``; None without points."""
    if not near.any():
        return None
    direction = np.array([-line[1], line[0]])
    t = np.sort(pts[near] @ direction)
    breaks = np.flatnonzero(np.diff(t) >= gap)
    starts = np.concatenate([[0], breaks + 1])
    stops = np.concatenate([breaks, [len(t) - 1]])
    k = np.argmax(t[stops] - t[starts])
    foot = -line[2] * line[:2]
    return np.array([foot + t[starts[k]] * direction, foot + t[stops[k]] * direction])
