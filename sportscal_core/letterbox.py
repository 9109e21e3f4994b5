"""Frames of another aspect ratio than the database's (a 1280x574 web clip, a 4:3 still):
calibrated inside symmetric black bars that bring them to the database's aspect.

The bars add no markings, and being symmetric they keep the principal point at the frame's
centre, so a camera found on the padded frame is the frame's own camera (same focal length,
pan, tilt, roll and centre); only the pixel origin moves by the bars' width. Pixels follow
DESIGN.md (continuous coordinates, principal point at w / 2, h / 2).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import cv2
import numpy as np

from .camera import ImageSize

if TYPE_CHECKING:  # pipeline imports this module
    from .pipeline import CameraEstimate

__all__ = ["ASPECT_TOLERANCE", "MIN_ASPECT_RATIO", "Letterbox"]

ASPECT_TOLERANCE = 0.01
"""Relative aspect-ratio difference below which a frame is used as it is."""
MIN_ASPECT_RATIO = 0.88
"""Frames narrower than this times the database's aspect are refused: bars at the sides hide
where the database's views hold markings, and retrieval then finds wrong poses it trusts
(a 4:3 view inside 16:9 bars: IoU_part 0.81, trusted). Wider frames (bars above and below,
where a broadcast shows crowd and sky) calibrate as well as full ones."""


@dataclass(frozen=True)
class Letterbox:
    """Symmetric black bars from ``size`` (w, h px) to ``padded`` (w, h px)."""

    size: ImageSize
    padded: ImageSize

    @classmethod
    def fit(cls, size: ImageSize, aspect: float) -> "Letterbox | None":
        """The bars that bring a ``size`` frame to ``aspect`` (w / h), or None when it is
        within :data:`ASPECT_TOLERANCE` of it already. Each side gets the same whole number
        of px (the total is even), so the centre stays put. ValueError for a frame narrower
        than :data:`MIN_ASPECT_RATIO` times ``aspect``."""
        w, h = size
        if abs(w / h - aspect) <= ASPECT_TOLERANCE * aspect:
            return None
        if w / h < MIN_ASPECT_RATIO * aspect:
            raise ValueError(f"a {w}x{h} frame is too narrow for a database of aspect "
                             f"{aspect:.3f} (at least {MIN_ASPECT_RATIO} of it; build a "
                             f"database at this size: sportscal build-db with a prior of "
                             f"image_size [{w}, {h}])")
        if w / h < aspect:
            return cls(size, (w + 2 * round((aspect * h - w) / 2), h))
        return cls(size, (w, h + 2 * round((w / aspect - h) / 2)))

    @property
    def offset(self) -> tuple[int, int]:
        """(dx, dy) px: where the frame's origin lies in the padded frame."""
        return (self.padded[0] - self.size[0]) // 2, (self.padded[1] - self.size[1]) // 2

    @property
    def region(self) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1) px of the frame inside the padded one."""
        dx, dy = self.offset
        return dx, dy, dx + self.size[0], dy + self.size[1]

    def pad(self, image: np.ndarray) -> np.ndarray:
        """The frame (mono or BGR) inside black bars."""
        dx, dy = self.offset
        return cv2.copyMakeBorder(image, dy, dy, dx, dx, cv2.BORDER_CONSTANT, value=0)

    def unpad(self, est: "CameraEstimate") -> "CameraEstimate":
        """An estimate of the padded frame as one of the frame itself."""
        if est.homography is None:
            return est
        dx, dy = self.offset
        h = np.array([[1.0, 0.0, -dx], [0.0, 1.0, -dy], [0.0, 0.0, 1.0]]) @ est.homography
        camera = None if est.camera is None else replace(est.camera, image_size=self.size)
        return replace(est, homography=h, camera=camera)
