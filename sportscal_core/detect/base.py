"""The field-marking detector interface: ``MarkingDetector``, ``Detection``, input validation.

A detector turns a broadcast frame into the two images the calibrator needs (paper, Sec. 3.3):

* ``edges``: the field markings, white (255) on black (0), uint8 ``(h, w)``;
* ``surface``: the playing-surface mask, uint8 ``(h, w)``, 255 inside, 0 outside (a soft
  0..255 border where the detector works at a reduced resolution).

Both are at the resolution of the frame *as received* (``h, w`` of the input), whatever the
detector's internal working resolution, so homographies estimated from ``edges`` map field
metres to pixels of the original frame (DESIGN.md, "Homography").

Every detector validates its input with ``validate_image`` so that all of them accept and refuse
the same things: ``(h, w, 3)`` uint8 BGR (OpenCV order), ``(h, w)`` or ``(h, w, 1)`` uint8 mono,
with 64 x 36 <= (w, h) and w, h <= 8192.  Anything else (empty, tiny, huge, float, bool, NaN,
4 channels, ...) is refused with a one-line ``ValueError`` naming the problem.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = [
    "MIN_WIDTH",
    "MIN_HEIGHT",
    "MAX_SIDE",
    "MODEL_DIR",
    "Detection",
    "MarkingDetector",
    "validate_image",
]

MIN_WIDTH = 64
"""Smallest accepted image width, px."""
MIN_HEIGHT = 36
"""Smallest accepted image height, px."""
MAX_SIDE = 8192
"""Largest accepted width or height, px."""
MODEL_DIR = Path(__file__).resolve().parents[1] / "models"
"""Bundled detector weights: ``detector_<sport>.pt``."""


@dataclass(frozen=True, eq=False)
class Detection:
    """Result of ``MarkingDetector.detect`` for one frame.

    Attributes:
        edges: uint8 (h, w), field markings white (255) on black, input resolution.
        surface: uint8 (h, w) playing-surface mask, 0..255 (255 = surface), input resolution.
        timing_ms: wall time per stage in milliseconds; always has ``"total"``.
    """

    edges: np.ndarray
    surface: np.ndarray
    timing_ms: dict[str, float] = field(default_factory=dict)

    @property
    def image_size(self) -> tuple[int, int]:
        """(width, height) of the input frame, px."""
        return int(self.edges.shape[1]), int(self.edges.shape[0])


@runtime_checkable
class MarkingDetector(Protocol):
    """Anything that finds field markings and the playing surface in a frame."""

    name: str
    """Short registry name (``load_detector(name)``), e.g. ``"classical"``."""

    def detect(self, image_bgr: np.ndarray) -> Detection:
        """Detect markings in one frame: (h, w, 3) uint8 BGR or (h, w) uint8 mono.

        Raises ValueError for input ``validate_image`` refuses.
        """
        ...


def validate_image(image: object) -> np.ndarray:
    """Check a frame for a detector and return it as a C-contiguous uint8 array.

    Returns ``(h, w, 3)`` for colour (BGR) input and ``(h, w)`` for mono input (an
    ``(h, w, 1)`` array is squeezed to ``(h, w)``).  The data is not copied unless it has to be
    made contiguous.

    Raises:
        ValueError: not an array, wrong number of dimensions or channels, empty, smaller than
            64 x 36, larger than 8192 px a side, or not uint8 (floats are refused, with a word on
            NaN when they hold any, rather than guessing their range).
    """
    if not isinstance(image, np.ndarray):
        raise ValueError(f"image must be a numpy array, got {type(image).__name__}")
    if image.size == 0:
        raise ValueError(f"image is empty (shape {image.shape})")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        raise ValueError(f"image must be (h, w, 3) BGR or (h, w) mono, got shape {image.shape}")
    if image.dtype != np.uint8:
        if np.issubdtype(image.dtype, np.floating) and np.isnan(image).any():
            raise ValueError(f"image holds NaN values ({image.dtype}); expected uint8 0..255")
        raise ValueError(f"image must be uint8 (0..255), got {image.dtype}; convert it first "
                         "(e.g. np.clip(img * 255, 0, 255).astype(np.uint8) for 0..1 floats)")
    h, w = image.shape[:2]
    if w < MIN_WIDTH or h < MIN_HEIGHT:
        raise ValueError(f"image {w}x{h} is too small (at least {MIN_WIDTH}x{MIN_HEIGHT})")
    if w > MAX_SIDE or h > MAX_SIDE:
        raise ValueError(f"image {w}x{h} is too large (at most {MAX_SIDE} px a side)")
    return np.ascontiguousarray(image)
