"""HOG edge feature: the strong baseline of Chen & Little (Table 2), after Sharma et al.

Sharma et al. describe an edge image by HOG of its chamfer (distance) transform: gradients of a
distance image exist everywhere near a line, so small shifts change the descriptor smoothly.
Here: the 320 x 180 edge image -> truncated L2 distance to the nearest marking
(``truncation_px``, 0 = HOG of the raw edge image) mapped to 0..255 (255 on a marking) ->
``cv2.HOGDescriptor`` over the whole image (cells 20 x 20 px, blocks 2 x 2 cells, block stride
one cell, 9 unsigned orientation bins: 15 x 8 blocks x 36 = 4,320 dims) -> L2 normalised float32.
"""
from __future__ import annotations

import cv2
import numpy as np

from .base import l2_normalise, prepare_edges

__all__ = ["HogFeature"]


class HogFeature:
    """:class:`~sportscal_core.features.base.EdgeFeature` by HOG of the distance image."""

    name = "hog"

    def __init__(self, input_size: tuple[int, int] = (320, 180), cell: int = 20,
                 block_cells: int = 2, bins: int = 9, truncation_px: float = 10.0,
                 threshold: int = 128) -> None:
        w, h = int(input_size[0]), int(input_size[1])
        block = cell * block_cells
        if cell < 1 or block_cells < 1 or w < block or h < block or (w - block) % cell \
                or (h - block) % cell:
            raise ValueError(f"HOG: image {w}x{h} must tile into {cell} px cells with "
                             f"{block_cells}x{block_cells}-cell blocks")
        self.input_size = (w, h)
        self.cell, self.block_cells, self.bins = int(cell), int(block_cells), int(bins)
        self.truncation_px = float(truncation_px)
        self.threshold = int(threshold)
        self._hog = cv2.HOGDescriptor((w, h), (block, block), (cell, cell), (cell, cell), bins)
        self.dim = int(self._hog.getDescriptorSize())

    def _image(self, e: np.ndarray) -> np.ndarray:
        if self.truncation_px <= 0:
            return e
        d = cv2.distanceTransform((e < self.threshold).astype(np.uint8), cv2.DIST_L2, 3)
        np.minimum(d, self.truncation_px, out=d)
        return np.rint(255.0 * (1.0 - d / self.truncation_px)).astype(np.uint8)

    def embed(self, edges: np.ndarray) -> np.ndarray:
        """(N, dim) float32 unit features (all-zero rows for images without markings)."""
        e = prepare_edges(edges, self.input_size)
        out = np.empty((len(e), self.dim), dtype=np.float32)
        for i in range(len(e)):
            out[i] = self._hog.compute(self._image(e[i])).reshape(-1)
        return l2_normalise(out)

    @classmethod
    def from_description(cls, info: dict) -> "HogFeature":
        """The HOG feature of a :meth:`describe` dict."""
        keys = ("cell", "block_cells", "bins", "truncation_px", "threshold")
        return cls(tuple(info.get("input_size", (320, 180))),
                   **{k: info[k] for k in keys if k in info})

    def describe(self) -> dict:
        return {"name": self.name, "kind": "hog", "dim": self.dim,
                "input_size": list(self.input_size), "cell": self.cell,
                "block_cells": self.block_cells, "bins": self.bins,
                "truncation_px": self.truncation_px, "threshold": self.threshold}
