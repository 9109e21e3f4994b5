"""The edge-feature interface: edge images (white markings on black) -> compact unit vectors.

An :class:`EdgeFeature` maps uint8 edge images of any size to L2-normalised float32 vectors,
so that similar camera poses give nearby vectors (squared distance ``2 - 2 a.b``). Every
implementation resizes its input to ``input_size`` with ``cv2.INTER_AREA`` first (a 1280x720
edge image with 4 px lines becomes a 320x180 image with ~1 px lines, as the networks were
trained on) and records in :meth:`describe` what a database needs to reload the same feature.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import cv2
import numpy as np

__all__ = ["EdgeFeature", "prepare_edges", "l2_normalise"]


@runtime_checkable
class EdgeFeature(Protocol):
    """What the database, the calibrator and the benchmarks need from an edge feature."""

    name: str
    """Short name, e.g. ``"deep"`` or ``"hog"``."""
    dim: int
    """Length of one feature vector."""
    input_size: tuple[int, int]
    """(width, height) px the images are resized to before feature extraction."""

    def embed(self, edges: np.ndarray) -> np.ndarray:
        """(N, dim) float32 unit vectors of (N, h, w) or (h, w) uint8 edge images (any size)."""
        ...

    def describe(self) -> dict:
        """JSON-able description, enough for :func:`sportscal_core.features.load_feature`."""
        ...


def prepare_edges(edges: np.ndarray, input_size: tuple[int, int]) -> np.ndarray:
    """Validate edge images and resize them to ``input_size`` (w, h) with INTER_AREA.

    Accepts uint8 (or bool, read as 0/255) arrays (h, w) or (N, h, w). Returns a C-contiguous
    uint8 (N, H, W) array (the input itself when it already has that size).
    """
    e = np.asarray(edges)
    if e.dtype == np.bool_:
        e = e.astype(np.uint8) * 255
    if e.dtype != np.uint8:
        raise ValueError(f"edge images must be uint8 (white markings on black), got {e.dtype}")
    if e.ndim == 2:
        e = e[None]
    if e.ndim != 3 or e.shape[1] < 1 or e.shape[2] < 1:
        raise ValueError(f"edge images must be (h, w) or (N, h, w), got shape {np.shape(edges)}")
    w, h = int(input_size[0]), int(input_size[1])
    if e.shape[1:] == (h, w):
        return np.ascontiguousarray(e)
    out = np.empty((len(e), h, w), dtype=np.uint8)
    for i in range(len(e)):
        out[i] = cv2.resize(e[i], (w, h), interpolation=cv2.INTER_AREA)
    return out


def l2_normalise(x: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Rows of ``x`` scaled to unit L2 norm (all-zero rows stay zero), float32."""
    x = np.asarray(x, dtype=np.float32)
    n = np.linalg.norm(x, axis=1, keepdims=True)
    return x / np.maximum(n, eps)
