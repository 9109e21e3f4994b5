"""Two-stage network marking detector (paper, Sec. III-C): playing-surface segmentation, then
marking detection on the image masked by the surface, both small U-Nets sized for the CPU.

* Stage 1 (``surface``): the frame resized to ``surface_size`` (256x144), BGR in 0..1 ->
  one logit per pixel; its sigmoid is the soft surface mask.
* Stage 2 (``markings``): the frame resized to ``marking_size`` (512x288) times the stage-1
  soft mask (upsampled), i.e. ad boards and crowd blanked out -> one logit per pixel, the
  marking probability.

Both outputs are resized back to the input frame's size (linear), so ``Detection.edges`` is
``255 * (p_marking >= threshold)`` masked by the surface and ``Detection.surface`` the soft
mask in 0..255, pixel-aligned with the input like the classical detector.

Each U-Net folds its input 2x2 into channels (pixel unshuffle: it runs at half its input
resolution but sees every pixel, and unfolds its logits back), then has down/up levels (the
marking net three, channels 8-16-32-64, 40 k parameters; the surface net five, 8-16-32-64-64-64,
200 k parameters, to see the whole frame), 3x3 convolutions with batch norm and ReLU,
bilinear upsampling and additive skips.  Weights (``sportscal train-detector``) are a plain
dict of tensors and primitives, read only with ``torch.load(weights_only=True)``; bundled:
``sportscal_core/models/detector_soccer.pt`` (``"network"``) and
``detector_<sport>.pt`` of other sports (``"network-<sport>"``), each recording its marking
threshold.
"""
from __future__ import annotations

import hashlib
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from .base import MODEL_DIR, Detection, validate_image
from ..torch_files import load_torch_dict

__all__ = ["DEFAULT_WEIGHTS", "FORMAT", "NetworkConfig", "NetworkDetector", "TwoStageNet",
           "UNet", "frame_tensor", "load_network"]

DEFAULT_WEIGHTS = MODEL_DIR / "detector_soccer.pt"
FORMAT = "sportscal-detector-v1"


def NetworkConfig(surface_size: tuple[int, int] = (256, 144),  # noqa: N802 (a plain dict)
                  marking_size: tuple[int, int] = (512, 288),
                  channels: tuple[int, ...] = (8, 16, 32, 64),
                  surface_channels: tuple[int, ...] = (8, 16, 32, 64, 64, 64),
                  unshuffle: int = 2) -> dict:
    """The architecture as a dict of primitives (stored with the weights): ``channels`` of
    the marking U-Net, ``surface_channels`` of the surface U-Net (deeper: whether the grass
    at the bottom of a zoomed-in frame is inside the touchline depends on lines far away)."""
    for (w, h), ch in ((surface_size, surface_channels), (marking_size, channels)):
        least = unshuffle * 2 ** len(ch)
        if w % unshuffle or h % unshuffle or min(w, h) < least:
            raise ValueError(f"network size {w}x{h} must be a multiple of {unshuffle} and at "
                             f"least {least} px a side for {len(ch) - 1} down levels")
    return {"surface_size": [int(v) for v in surface_size],
            "marking_size": [int(v) for v in marking_size],
            "channels": [int(c) for c in channels],
            "surface_channels": [int(c) for c in surface_channels], "unshuffle": int(unshuffle)}


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True))


class UNet(nn.Module):
    """Small U-Net for the CPU.

    The input is first folded ``unshuffle`` x ``unshuffle`` into channels (pixel unshuffle), so
    the network runs at 1/``unshuffle`` of its input resolution yet sees every input pixel
    (thin lines survive), and the head predicts ``unshuffle**2`` logits per cell that are
    unfolded back (pixel shuffle) to the input resolution.  ``len(channels) - 1`` down/up
    levels (max pool + 3x3 conv block; bilinear upsampling, 1x1 lateral conv, additive skip,
    3x3 conv block).
    """

    def __init__(self, cin: int, cout: int, channels: tuple[int, ...] = (8, 16, 32, 64),
                 unshuffle: int = 2):
        super().__init__()
        ch = list(channels)
        self.r = int(unshuffle)
        self.stem = _block(cin * self.r ** 2, ch[0])
        self.down = nn.ModuleList(_block(a, b) for a, b in zip(ch, ch[1:]))
        self.lateral = nn.ModuleList(nn.Conv2d(b, a, 1) for a, b in zip(ch, ch[1:]))
        self.up = nn.ModuleList(_block(a, a) for a in ch[:-1])
        self.head = nn.Conv2d(ch[0], cout * self.r ** 2, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h, w = x.shape[-2:]
        r = self.r
        ph, pw = (-h) % r, (-w) % r
        if ph or pw:
            x = F.pad(x, (0, pw, 0, ph), mode="replicate")
        x = self.stem(F.pixel_unshuffle(x, r) if r > 1 else x)
        skips = []
        for d in self.down:
            skips.append(x)
            x = d(F.max_pool2d(x, 2))
        for i in reversed(range(len(self.up))):
            s = skips[i]
            x = F.interpolate(self.lateral[i](x), size=s.shape[-2:], mode="bilinear",
                              align_corners=False)
            x = self.up[i](x + s)
        x = self.head(x)
        x = F.pixel_shuffle(x, r) if r > 1 else x
        return x[..., :h, :w]


class TwoStageNet(nn.Module):
    """Stage 1 surface U-Net and stage 2 marking U-Net (logits)."""

    def __init__(self, config: dict | None = None):
        super().__init__()
        self.config = dict(config or NetworkConfig())
        ch = tuple(self.config["channels"])
        r = int(self.config.get("unshuffle", 2))
        self.surface = UNet(3, 1, tuple(self.config.get("surface_channels", ch)), r)
        self.markings = UNet(3, 1, ch, r)

    def surface_logits(self, x_small: torch.Tensor) -> torch.Tensor:
        return self.surface(x_small)

    def marking_logits(self, x_big: torch.Tensor, surface_prob: torch.Tensor) -> torch.Tensor:
        """Markings from the stage-2 image and a soft surface mask (any size, resized)."""
        m = F.interpolate(surface_prob, size=x_big.shape[-2:], mode="bilinear",
                          align_corners=False)
        return self.markings(x_big * m)

    def forward(self, x_small: torch.Tensor, x_big: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        s = self.surface_logits(x_small)
        return s, self.marking_logits(x_big, torch.sigmoid(s))


def frame_tensor(images: np.ndarray) -> torch.Tensor:
    """(N, h, w, 3) or (h, w, 3) uint8 BGR -> (N, 3, h, w) float32 in 0..1."""
    a = np.asarray(images)
    if a.ndim == 3:
        a = a[None]
    return torch.from_numpy(np.ascontiguousarray(a.transpose(0, 3, 1, 2))).float().div_(255.0)


def load_network(path: str | Path) -> tuple[TwoStageNet, dict]:
    """A ``TwoStageNet`` (eval mode) and the file's metadata from a weights file.

    Raises ValueError when the file is missing, unreadable or not detector weights."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no detector weights at {path} (train them with "
                         "`sportscal train-detector`)")
    blob = load_torch_dict(path, FORMAT, "detector weights")
    net = TwoStageNet(blob["config"])
    try:
        net.load_state_dict(blob["state_dict"])
    except RuntimeError as exc:
        raise ValueError(f"{path}: weights do not match their configuration: {exc}") from exc
    net.eval()
    return net, dict(blob.get("meta", {}))


class NetworkDetector:
    """Two-stage network detector (``load_detector("network")``).

    Args:
        weights: weights file; default the bundled ``models/detector_soccer.pt``.
        model: a ``TwoStageNet`` to use instead of a file (tests, training checks).
        threshold: marking probability threshold; default the one recorded with the
            weights (``meta["threshold"]``, ``train-detector --threshold``), else 0.5.
        threads: torch threads during ``detect`` (1: the nets are small enough that thread
            hand-offs cost more than they save on a shared CPU).
    """

    name = "network"

    def __init__(self, weights: str | Path | None = None, model: TwoStageNet | None = None,
                 threshold: float | None = None, threads: int = 1):
        if model is not None:
            self.net, self.meta, self.path = model.eval(), {}, None
        else:
            self.path = Path(weights) if weights is not None else DEFAULT_WEIGHTS
            self.net, self.meta = load_network(self.path)
        if threshold is None:
            threshold = float(self.meta.get("threshold", 0.5))
        if not 0.0 < threshold < 1.0:
            raise ValueError(f"threshold must be in (0, 1), got {threshold}")
        self.threshold = float(threshold)
        self._thr8 = int(round(255 * self.threshold))
        self.threads = int(threads)
        cfg = self.net.config
        self.surface_size = tuple(cfg["surface_size"])
        self.marking_size = tuple(cfg["marking_size"])

    def describe(self) -> dict[str, Any]:
        sha = (hashlib.sha256(self.path.read_bytes()).hexdigest()
               if self.path is not None else None)
        return {"name": self.name, "weights": str(self.path) if self.path else None,
                "sha256": sha, **self.net.config, "meta": self.meta}

    def detect(self, image_bgr: np.ndarray) -> Detection:
        t0 = time.perf_counter()
        img = validate_image(image_bgr)
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        h, w = img.shape[:2]
        big = cv2.resize(img, self.marking_size, interpolation=cv2.INTER_AREA)
        small = cv2.resize(big, self.surface_size, interpolation=cv2.INTER_AREA)
        t1 = time.perf_counter()
        threads = torch.get_num_threads()
        torch.set_num_threads(self.threads)
        try:
            with torch.inference_mode():
                s_prob = torch.sigmoid(self.net.surface_logits(frame_tensor(small)))
                t2 = time.perf_counter()
                m_prob = torch.sigmoid(self.net.marking_logits(frame_tensor(big), s_prob))
        finally:
            torch.set_num_threads(threads)
        t3 = time.perf_counter()
        surf8 = (s_prob[0, 0] * 255.0 + 0.5).clamp_(0, 255).to(torch.uint8).numpy()
        mark8 = (m_prob[0, 0] * 255.0 + 0.5).clamp_(0, 255).to(torch.uint8).numpy()
        surface = cv2.resize(surf8, (w, h), interpolation=cv2.INTER_LINEAR)
        mark = cv2.resize(mark8, (w, h), interpolation=cv2.INTER_LINEAR)
        edges = np.where((mark >= self._thr8) & (surface >= 128), 255, 0).astype(np.uint8)
        t4 = time.perf_counter()
        timing = {"resize": 1e3 * (t1 - t0), "surface": 1e3 * (t2 - t1),
                  "markings": 1e3 * (t3 - t2), "upsample": 1e3 * (t4 - t3),
                  "total": 1e3 * (t4 - t0)}
        return Detection(edges=edges, surface=surface, timing_ms=timing)
