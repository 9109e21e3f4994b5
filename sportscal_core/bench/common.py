"""Shared pieces of the benchmarks: the calibrator under test, synthetic frames, summaries.

Every bench calibrates through :class:`~sportscal_core.pipeline.Calibrator`, the same code
path as ``sportscal calibrate``."""
from __future__ import annotations

import argparse

import numpy as np

from ..camera import ImageSize
from ..engine import render_edges
from ..features.pairs import augment_edges
from ..fields import FieldTemplate
from .noise import LEVELS, noise_model

FRAME_SIZE: ImageSize = (1280, 720)
EDGE_WIDTH_PX = 4
"""Line width of synthetic 1280x720 edge images (a detector's output is ~3-6 px wide)."""


def add_common_arguments(p: argparse.ArgumentParser) -> None:
    """--sport, --feature, --seed and --out options shared by the accuracy benches."""
    p.add_argument("--feature", help="deep | hog | hog-pca | weights.pt (default: the sport's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="results/bench", help="folder for plots and tables")


def add_noise_argument(p: argparse.ArgumentParser, many: bool = True) -> None:
    """--noise LEVEL [LEVEL ...]: evaluation noise measured on real detections (``noise``)."""
    p.add_argument("--noise", nargs="+" if many else None, choices=list(LEVELS), default=None,
                   help="also run on edges with the measured real-detection noise at these "
                        "levels (bench/noise.py; not the training's augmentation)"
                   if many else "draw the edges with the measured real-detection noise at this "
                                "level (bench/noise.py) instead of clean")


def synthetic_edges(h: np.ndarray, template: FieldTemplate, corrupt: bool = False,
                    rng: np.random.Generator | None = None, strength: float = 3.0,
                    noise: str | None = None) -> np.ndarray:
    """A 1280x720 edge image of a homography, optionally with occlusions, dropped stretches
    and clutter (the feature training's corruption, ``strength`` times as often), or drawn by
    the evaluation noise model at level ``noise`` (then ``corrupt`` is ignored)."""
    rng = rng if rng is not None else np.random.default_rng(0)
    if noise is not None:
        return noise_model(noise).render(h, template, FRAME_SIZE, rng)
    edges = render_edges(h, template, FRAME_SIZE, line_width_px=EDGE_WIDTH_PX)
    if corrupt:
        augment_edges(edges, rng, strength)
    return edges


def stats(values: np.ndarray) -> str:
    """``mean / median / std`` in percent."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return "   n/a"
    return f"{100 * v.mean():6.2f} / {100 * np.median(v):6.2f} / {100 * v.std():5.2f}"


def outcome_line(iou: np.ndarray, ok: np.ndarray) -> str:
    """Shares of frames whose best answer (trusted or not) is right (IoU_part >= 0.95), that
    are trusted, and that are trusted but wrong (IoU_part < 0.95; and < 0.8)."""
    iou, ok = np.asarray(iou, np.float64), np.asarray(ok, bool)
    n = max(len(iou), 1)
    return (f"best answer right (IoU_part >= 95 %) {100 * (iou >= 0.95).sum() / n:.1f} %, "
            f"trusted {100 * ok.sum() / n:.1f} %, trusted wrong {100 * (ok & (iou < 0.95)).sum() / n:.2f} % "
            f"(IoU_part < 80 %: {100 * (ok & (iou < 0.8)).sum() / n:.2f} %) of {len(iou)} frames")


def timing_table(timings: list[dict]) -> list[str]:
    """Median and p95 per stage (ms) over frames."""
    lines = [f"{'stage':>10} {'median ms':>10} {'p95 ms':>8}"]
    for k in timings[0] if timings else []:
        v = np.array([t[k] for t in timings if k in t])
        lines.append(f"{k:>10} {np.median(v):10.2f} {np.percentile(v, 95):8.2f}")
    return lines


def describe_databases(cal) -> str:
    """``database N poses (feature, D-D)[, fallback ...]`` of a calibrator, for bench headers."""
    def one(c) -> str:
        return f"{len(c.database)} poses ({c.feature.name} feature, {c.database.dim}-D)"
    fallback = "" if cal.fallback is None else f", fallback {one(cal.fallback)}"
    return f"database {one(cal)}{fallback}"
