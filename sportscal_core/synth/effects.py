"""Camera and transmission effects of a synthetic frame: colour response (white balance, gamma,
contrast), blur (motion or defocus), sensor noise, JPEG round trip.

The colour response is a per-channel curve (``ColourMap``).  Being pointwise, it is applied where
it is cheapest: to the half-resolution canvas before upsampling, to textures and colours before
they are drawn, and to the composited line pixels; the result equals applying it to the finished
frame up to antialiased edges and interpolation.
"""
from __future__ import annotations

import cv2
import numpy as np

from .style import FrameStyle
from .surface import noise_crop


class ColourMap:
    """The camera's per-channel colour curve of a style: x -> clip(255 g_c ((x/255)^gamma - 0.5)
    contrast + 0.5 g_c), as an OpenCV LUT (256, 1, 3)."""

    def __init__(self, style: FrameStyle) -> None:
        x = np.arange(256, dtype=np.float64) / 255.0
        lut = np.empty((256, 1, 3), np.uint8)
        for ch in range(3):
            y = 0.5 + (x ** style.gamma - 0.5) * style.contrast
            lut[:, 0, ch] = np.clip(np.rint(255 * y * style.colour_gains[ch]), 0, 255)
        self.lut = lut
        self._rows = lut[:, 0, :].tolist()

    def image(self, img: np.ndarray) -> np.ndarray:
        """The curve applied to a uint8 (..., 3) array (any leading shape)."""
        shp = img.shape
        return cv2.LUT(np.ascontiguousarray(img).reshape(-1, 1, 3), self.lut).reshape(shp)

    def colour(self, c) -> tuple[float, float, float]:
        """The curve applied to one BGR colour (floats 0..255)."""
        r = self._rows
        return tuple(float(r[min(255, max(0, int(round(float(c[i])))))][i]) for i in range(3))


def blur(img: np.ndarray, style: FrameStyle, scale: float) -> np.ndarray:
    """Motion blur (a line kernel ``blur_px`` long at ``blur_angle``) or defocus (gaussian of
    std ``blur_px``), both scaled with the frame width; or nothing."""
    if style.blur_kind == "motion":
        n = max(2.0, style.blur_px * scale)
        k = int(np.ceil(n)) | 1
        ker = np.zeros((k, k), np.float32)
        c = (k - 1) / 2
        dx, dy = np.cos(style.blur_angle) * (n - 1) / 2, np.sin(style.blur_angle) * (n - 1) / 2
        cv2.line(ker, (int(round((c - dx) * 16)), int(round((c - dy) * 16))),
                 (int(round((c + dx) * 16)), int(round((c + dy) * 16))), 1.0, 1, cv2.LINE_AA, 4)
        ker /= max(float(ker.sum()), 1e-6)
        return cv2.filter2D(img, -1, ker, borderType=cv2.BORDER_REFLECT)
    if style.blur_kind == "defocus":
        sigma = max(0.3, style.blur_px * scale)
        k = 2 * int(np.ceil(2.5 * sigma)) + 1
        return cv2.GaussianBlur(img, (k, k), sigma)
    return img


def add_noise(img: np.ndarray, style: FrameStyle, rng: np.random.Generator) -> None:
    """Gaussian sensor noise of std ``style.noise_sigma`` (per channel), in place."""
    if style.noise_sigma > 0:
        cv2.add(img, noise_crop(rng, img.shape[:2], style.noise_sigma), dst=img, dtype=cv2.CV_8U)


def jpeg(img: np.ndarray, quality: int) -> np.ndarray:
    """JPEG encode/decode round trip at ``quality`` (0 = unchanged)."""
    if quality <= 0:
        return img
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    return cv2.imdecode(buf, cv2.IMREAD_COLOR) if ok else img
