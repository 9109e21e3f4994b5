"""Does the frame itself show the markings a pose predicts?  A check independent of the
marking detector, for judging poses on real footage (``bench footage``) and for trust.

For each template point in view, the luminance's second derivative is taken *across the
marking's projected direction* (a Hessian of the Gaussian-smoothed luminance, contracted with
the predicted normal). A painted line is a thin bright ridge: strongly negative across it and
flat along it. The detector, by contrast, thresholds the min(B, G, R) whiteness against
fixed-offset neighbours in four fixed directions, inside its own surface mask; this check uses
no surface mask, no colour model and the pose's own line directions, so a detector artefact
the pose was fitted to does not pass it for free.

``support`` is the share of in-view template points that sit on such a ridge. Occluders
(players, shadows across a line) lower it on right poses; a pose off by a line width or more
gives about the share that random points on the surface would (a few per cent).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .camera import apply_homography, at_width, front_of_camera
from .fields import FieldTemplate

__all__ = ["ImageSupport", "RidgeImage", "frame_support", "image_support"]

_SPACING_M = 0.5
_EDGE_MARGIN_PX = 4


@dataclass(frozen=True)
class ImageSupport:
    """Result of :func:`image_support`."""

    support: float
    """Share of in-view template points on a bright ridge across the marking (0..1)."""
    points: int
    """Template points in view."""


class RidgeImage:
    """Second derivatives of the smoothed luminance of one BGR frame (computed once)."""

    def __init__(self, image: np.ndarray, sigma_px: float | None = None) -> None:
        """``image``: BGR (h, w, 3) or mono (h, w) uint8."""
        if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
            raise ValueError(f"need a BGR (h, w, 3) or mono (h, w) frame, got {image.shape}")
        h, w = image.shape[:2]
        self.size = (w, h)
        self.sigma = float(sigma_px or max(0.8, at_width(1.5, w)))
        lum = (image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
               ).astype(np.float32)
        lum = cv2.GaussianBlur(lum, (0, 0), self.sigma)
        s2 = self.sigma ** 2  # scale-normalised: grey levels whatever the smoothing
        self.dxx = cv2.Sobel(lum, cv2.CV_32F, 2, 0, ksize=3) * s2
        self.dyy = cv2.Sobel(lum, cv2.CV_32F, 0, 2, ksize=3) * s2
        self.dxy = cv2.Sobel(lum, cv2.CV_32F, 1, 1, ksize=3) * s2

    def across_along(self, xy: np.ndarray, tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Second derivatives across and along unit ``tangent`` (N, 2) at pixels ``xy`` (N, 2)."""
        c = np.clip(xy.astype(np.int64), 0, np.array(self.size) - 1)
        xx, yy, xy_ = (d[c[:, 1], c[:, 0]] for d in (self.dxx, self.dyy, self.dxy))
        tx, ty = tangent[:, 0], tangent[:, 1]
        along = tx * tx * xx + 2 * tx * ty * xy_ + ty * ty * yy
        across = ty * ty * xx - 2 * tx * ty * xy_ + tx * tx * yy
        return across, along


def _template_samples(template: FieldTemplate) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) points every ~0.5 m along every template segment and their unit directions."""
    seg = template.segments()
    d = seg[:, 1] - seg[:, 0]
    length = np.hypot(d[:, 0], d[:, 1])
    n = np.maximum(1, np.round(length / _SPACING_M)).astype(np.int64)
    idx = np.repeat(np.arange(len(seg)), n)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    t = ((k + 0.5) / n[idx])[:, None]
    return seg[idx, 0] + t * d[idx], d[idx] / np.maximum(length[idx], 1e-9)[:, None]


def image_support(ridges: RidgeImage, h_field_to_image: np.ndarray, template: FieldTemplate,
                  min_ridge: float = 2.0,
                  region: tuple[float, float, float, float] | None = None) -> ImageSupport:
    """Share of the template's in-view points on a bright thin ridge of the frame.

    A point passes when the luminance curves down across the projected marking by more than
    ``min_ridge`` grey levels (scale-normalised second derivative) and more than twice as much
    as along it. ``region`` (x0, y0, x1, y1) px: only points inside it count (default: the
    whole image).
    """
    pts, dirs = _template_samples(template)
    ahead = front_of_camera(h_field_to_image, pts) & front_of_camera(h_field_to_image,
                                                                       pts + 0.1 * dirs)
    pts, dirs = pts[ahead], dirs[ahead]
    xy = apply_homography(h_field_to_image, pts)
    step = apply_homography(h_field_to_image, pts + 0.1 * dirs) - xy
    x0, y0, x1, y1 = region if region is not None else (0, 0, *ridges.size)
    m = _EDGE_MARGIN_PX
    ok = (np.isfinite(xy).all(axis=1) & (xy[:, 0] >= x0 + m) & (xy[:, 0] < x1 - m)
          & (xy[:, 1] >= y0 + m) & (xy[:, 1] < y1 - m))
    xy, step = xy[ok], step[ok]
    if len(xy) == 0:
        return ImageSupport(0.0, 0)
    tangent = step / np.maximum(np.hypot(step[:, 0], step[:, 1]), 1e-9)[:, None]
    across, along = ridges.across_along(xy, tangent)
    on = (-across > min_ridge) & (-across > 2.0 * np.abs(along))
    return ImageSupport(float(on.mean()), int(len(xy)))


def frame_support(image: np.ndarray, h_field_to_image: np.ndarray,
                  template: FieldTemplate, max_width: int = 960,
                  region: tuple[int, int, int, int] | None = None) -> float:
    """:func:`image_support` of a frame (BGR or mono, the pixels ``h_field_to_image`` maps
    to; ``region`` in those pixels), checked on a copy at most ``max_width`` px wide (a few ms
    at 1280x720)."""
    w = image.shape[1]
    s = min(1.0, max_width / w)
    if s < 1.0:
        image = cv2.resize(image, (round(w * s), round(image.shape[0] * s)),
                           interpolation=cv2.INTER_AREA)
    h = np.diag([s, s, 1.0]) @ h_field_to_image
    scaled = None if region is None else tuple(v * s for v in region)
    return image_support(RidgeImage(image), h, template, region=scaled).support
