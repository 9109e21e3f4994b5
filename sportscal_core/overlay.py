"""Draw a field template over a broadcast frame (for people checking a calibration)."""
from __future__ import annotations

import numpy as np

from .engine import render_edges
from .fields import FieldTemplate

OVERLAY_COLOR_BGR = (0, 0, 255)


def draw_overlay(image_bgr: np.ndarray, h_field_to_image: np.ndarray, template: FieldTemplate,
                 color_bgr: tuple[int, int, int] = OVERLAY_COLOR_BGR,
                 line_width_px: float = 2.0) -> np.ndarray:
    """A copy of a BGR (h, w, 3) frame with the template's markings drawn under H (full-res px)."""
    if image_bgr.ndim != 3 or image_bgr.shape[2] != 3 or image_bgr.size == 0:
        raise ValueError(f"overlay needs a non-empty BGR image, got shape {image_bgr.shape}")
    h, w = image_bgr.shape[:2]
    alpha = render_edges(h_field_to_image, template, (w, h),
                         line_width_px=line_width_px)[..., None].astype(np.float32) / 255.0
    out = image_bgr.astype(np.float32) * (1.0 - alpha) + np.float32(color_bgr) * alpha
    return out.round().astype(np.uint8)
