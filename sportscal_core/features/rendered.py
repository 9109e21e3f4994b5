"""Features of edge images rendered from cameras: what a database and a PCA fit are made of."""
from __future__ import annotations

from typing import Any

import numpy as np

from .base import EdgeFeature


def embed_rendered(feature: EdgeFeature, cameras: Any, template: Any, batch: int = 1024,
                   workers: int | None = None, line_width_px: float | None = None,
                   progress: str | None = None) -> np.ndarray:
    """(N, dim) float32 features of the edge images of ``cameras`` (a
    :class:`~sportscal_core.camera.CameraBatch`), rendered at ``feature.input_size`` in
    batches of ``batch`` on ``workers`` threads (default: all CPUs) with ``line_width_px``
    (default 1 px at 320 px); ``progress``: the label of a progress bar (None: no bar)."""
    from ..engine import iter_render_edges

    size = tuple(feature.input_size)
    feats = np.empty((len(cameras), feature.dim), dtype=np.float32)
    bar = None
    if progress is not None:
        from tqdm import tqdm
        bar = tqdm(total=len(cameras), desc=progress, unit="image", unit_scale=True,
                   dynamic_ncols=True)
    try:
        for s, imgs in iter_render_edges(cameras.homographies(size), template, size,
                                         batch=batch, workers=workers,
                                         line_width_px=line_width_px):
            feats[s:s + len(imgs)] = feature.embed(imgs)
            if bar is not None:
                bar.update(len(imgs))
    finally:
        if bar is not None:
            bar.close()
    return feats
