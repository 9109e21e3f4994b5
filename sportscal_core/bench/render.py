"""``sportscal bench render``: throughput of the edge-image renderer (``sportscal_core.engine``).

Samples broadcast PTZ cameras from the WorldCup venue prior (105 x 68 m soccer pitch), renders their edge images (``render_edges`` into a
reused buffer, ``--batch`` cameras per call) at each size with each worker count and prints
images/s over the whole run plus the median over calls of the time per image.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from sportscal_core import engine
from sportscal_core.fields import load_template
from sportscal_core.prior import load_prior

def sample_broadcast_homographies(n: int, image_size: Sequence[int], seed: int = 0) -> np.ndarray:
    """(n, 3, 3) homographies of soccer broadcast cameras from the WorldCup prior at ``image_size``."""
    return load_prior("worldcup").sample(n, seed).homographies(tuple(image_size))


# --------------------------------------------------------------------------- bench


def _bench(H: np.ndarray, template: Any, size: tuple[int, int], workers: int, batch: int,
           physical: bool) -> tuple[float, float]:
    """Returns (images per second over the whole run, median ms per image over batches)."""
    w, h = size
    buf = np.zeros((batch, h, w), dtype=np.uint8)
    kw = dict(workers=workers, physical_width=physical)
    engine.render_edges(H[:64], template, size, out=buf[: len(H[:64])], **kw)  # warm-up, cache
    per_image: list[float] = []
    t_all = time.perf_counter()
    for s in range(0, len(H), batch):
        e = min(s + batch, len(H))
        t0 = time.perf_counter()
        engine.render_edges(H[s:e], template, size, out=buf[: e - s], **kw)
        per_image.append((time.perf_counter() - t0) / (e - s))
    total = time.perf_counter() - t_all
    return len(H) / total, 1e3 * float(np.median(per_image))


def _parse_size(s: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in s.lower().split("x"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"size must look like 320x180, got {s!r}") from exc
    return w, h


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """Options of ``sportscal bench render``."""
    ap.add_argument("--n", type=int, default=5000, help="cameras per configuration (default 5000)")
    ap.add_argument("--size", type=_parse_size, action="append",
                    help="WxH, repeatable (default 320x180 and 1280x720)")
    ap.add_argument("--workers", type=int, action="append", help="thread counts, repeatable (default 1 and 2)")
    ap.add_argument("--batch", type=int, default=500, help="cameras per render_edges call (default 500)")
    ap.add_argument("--physical-width", action="store_true", help="render painted widths (strip polygons)")
    ap.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    """Print the throughput table."""
    sizes = args.size or [(320, 180), (1280, 720)]
    workers = args.workers or [1, 2]
    template = load_template("soccer")
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"template: soccer, {len(template.polylines)} polylines, {engine.template_points(template)} points "
          f"after thinning to {engine.SIMPLIFY_TOL_M * 1e3:g} mm")
    print(f"cameras: {args.n} broadcast PTZ (seed {args.seed}), {args.batch} per call; line width: "
          f"{'physical (strips)' if args.physical_width else 'constant px'}; {cpus} CPUs; "
          f"python {platform.python_version()}")
    print(f"{'size':>10} {'workers':>7} {'images/s':>10} {'median ms/img':>14} {'lit px/img':>11}")
    for size in sizes:
        H = sample_broadcast_homographies(args.n, size, args.seed)
        probe = engine.render_edges(H[:200], template, size, physical_width=args.physical_width)
        lit = float((probe >= 128).sum(axis=(1, 2)).mean())
        for wk in workers:
            rate, med = _bench(H, template, size, wk, args.batch, args.physical_width)
            print(f"{size[0]:>5}x{size[1]:<4} {wk:>7} {rate:>10.0f} {med:>14.4f} {lit:>11.0f}")
    return 0
