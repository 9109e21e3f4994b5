"""The playing surface's own colours, estimated per frame: grass of any shade, clay, hard courts
of any colour with a surround of another, wood, vinyl.

The main camera looks down onto the playing area, so the lower part of the frame is mostly
surface. Its smooth pixels (low local luminance texture: the crowd is textured) are clustered
in CIE Lab (k-means, lightness weighted down so that sun and shadow of one colour stay one
cluster); every cluster holding a fair share of them is a surface colour (a tennis court and
its surround are two). A pixel is surface-coloured when its chroma lies within a few standard
deviations of one cluster's and its lightness within a wide band around it (shadows darker).
Painted lines are thin, so they never make a cluster of their own; white surfaces (ice) do.

Membership is a lookup table over quantised Lab (32 lightness, 64 a and b levels), so testing a whole
working-resolution image costs one colour conversion and one table gather.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["SurfaceColours", "fit_surface_colours"]

_K = 4                       # k-means clusters
_MIN_SHARE = 0.12            # a surface colour holds at least this share of the samples
_SAMPLES = 3000
_L_WEIGHT = 0.35             # lightness weight in the clustering (shadows: one colour)
_MIN_CHROMA = 12.0           # below: a grey surface, matched by chroma vector, not hue
_HUE_TOL = (np.radians(8.0), np.radians(30.0))   # clamp of the adaptive hue tolerance


@dataclass(frozen=True)
class SurfaceColours:
    """Surface colour clusters of one frame and their membership lookup table."""

    centres: np.ndarray
    """(n, 3) Lab centres (OpenCV 8-bit Lab: L 0..255, a, b offset by 128)."""
    table: np.ndarray
    """(131072,) uint8 membership (255: surface colour) of quantised Lab (L in 32 levels,
    a and b in 64)."""
    painted: np.ndarray
    """(131072,) uint8: surface colour or a mix of one with white paint (line borders)."""

    def member(self, lab: np.ndarray, painted: bool = False) -> np.ndarray:
        """uint8 (h, w) mask, 255 where a pixel of an OpenCV 8-bit Lab image (h, w, 3) has a
        surface colour (``painted``: or a surface colour mixed with white, as on the soft
        borders of painted lines)."""
        q = lab.astype(np.int32)
        table = self.painted if painted else self.table
        return table[((q[..., 0] >> 3) << 12) | ((q[..., 1] >> 2) << 6) | (q[..., 2] >> 2)]


# the quantisation bins: lightness (32 levels of 8) and chroma plane (64 x 64 levels of 4)
_LIGHT = np.arange(32, dtype=np.float32) * 8 + 4
_A, _B = (v.ravel() - 128.0 for v in np.meshgrid(np.arange(64, dtype=np.float32) * 4 + 2,
                                                 np.arange(64, dtype=np.float32) * 4 + 2,
                                                 indexing="ij"))
_CHROMA, _HUE = np.hypot(_A, _B), np.arctan2(_B, _A)


def _hue_distance(hue: np.ndarray, h0: float) -> np.ndarray:
    """|hue - h0| wrapped to [0, pi], radians."""
    return np.abs((hue - h0 + np.pi) % (2 * np.pi) - np.pi)


def _smooth_mask(lum: np.ndarray) -> np.ndarray:
    f = lum.astype(np.float32)
    mean = cv2.blur(f, (5, 5))
    std = np.sqrt(np.maximum(cv2.blur(f * f, (5, 5)) - mean * mean, 0.0))
    return std <= np.maximum(5.0, 0.08 * mean)


def fit_surface_colours(lab: np.ndarray, lower_from: float = 0.25,
                        seed: int = 0) -> SurfaceColours | None:
    """Surface colours of a (small, e.g. 320 px wide) frame given in OpenCV 8-bit Lab, or None
    when its lower part holds no smooth, dominant colour (no playing surface in view)."""
    h = lab.shape[0]
    r0 = int(h * lower_from)
    smooth = _smooth_mask(lab[:, :, 0])[r0:]
    pix = lab[r0:][smooth].astype(np.float32)
    if len(pix) < 0.25 * smooth.size:
        return None
    pix = pix[:: max(1, len(pix) // _SAMPLES)]
    data = pix * np.float32([_L_WEIGHT, 1.0, 1.0])
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 10, 1.0)
    cv2.setRNGSeed(seed)
    _, labels, _ = cv2.kmeans(data, _K, None, crit, 1, cv2.KMEANS_PP_CENTERS)
    labels = labels.ravel()
    share = np.bincount(labels, minlength=_K) / len(labels)
    keep = np.flatnonzero(share >= _MIN_SHARE)
    if keep.size == 0:
        return None
    table = np.zeros((32, 64 * 64), bool)
    painted = np.zeros((32, 64 * 64), bool)
    centres = []
    for c in keep:
        p = pix[labels == c]
        centre = np.median(p, axis=0)
        L0, a0, b0 = centre[0], centre[1] - 128.0, centre[2] - 128.0
        if np.hypot(a0, b0) >= _MIN_CHROMA:
            # a coloured surface: its hue, whatever the shade (sun, shadow, mowing stripes)
            h0 = np.arctan2(b0, a0)
            dh = _hue_distance(np.arctan2(p[:, 2] - 128.0, p[:, 1] - 128.0), h0)
            tol = np.clip(2.5 * np.percentile(dh, 90), *_HUE_TOL)
            dhue = _hue_distance(_HUE, h0)
            surface_ab = (dhue <= tol) & (_CHROMA >= 0.35 * np.hypot(a0, b0))
            surface_l = (_LIGHT >= 0.3 * L0) & (_LIGHT <= L0 + 60)
            # mixed with white paint: the hue kept (a wider tolerance: the hue of washed-out,
            # quantised, chroma-subsampled pixels is uncertain), the chroma low, lighter
            painted_ab = (dhue <= 2 * tol + np.arctan2(1.5, np.maximum(_CHROMA, 1e-3))) \
                & (_CHROMA >= 2.0)
        else:
            # a grey surface (a hard court's surround, ice): chroma near the centre's
            spread = max(6.0, 2.0 * float(np.percentile(np.hypot(p[:, 1] - centre[1],
                                                                 p[:, 2] - centre[2]), 90)))
            surface_ab = painted_ab = np.hypot(_A - a0, _B - b0) <= spread
            surface_l = (_LIGHT >= 0.5 * L0) & (_LIGHT <= L0 + 25)
        table |= np.logical_and.outer(surface_l, surface_ab)
        painted |= np.logical_and.outer(_LIGHT >= 0.45 * L0, painted_ab)
        centres.append(centre)
    u8 = np.uint8(255)
    return SurfaceColours(np.array(centres), table.ravel().view(np.uint8) * u8,
                          painted.ravel().view(np.uint8) * u8)
