"""Training the siamese edge feature (Chen & Little, Sec. III-B) on pairs from the pose engine.

Pairs
    A pivot camera is drawn from the venue prior. Its partner is, in equal shares,
    (a) a *positive*: pan, tilt and focal length moved within the paper's similarity thresholds
    (|dpan| < 1 deg, |dtilt| < 0.5 deg, |df| < 30 px at 1280 px width), (b) a *hard negative*:
    moved further (|dpan| <= 4 deg, |dtilt| <= 2 deg, |df| <= 10 % of f), or (c) a *random
    negative*: an independent camera from the prior. Partners of (a) and (b) get the pivot's
    centre jittered by ``center_jitter`` x the prior's centre std per axis. Every label is
    recomputed from the actual parameter differences by :func:`similar`, so labels always follow
    the thresholds (a hard negative that lands inside them is a positive).

Images
    Rendered on the fly at 320 x 180 with :func:`sportscal_core.engine.render_edges` (1 px
    antialiased, 1 px aliased or 2 px lines), then lightly corrupted like real detected edges
    (:func:`augment_edges`): occluded blobs and erased stretches of the markings (players,
    shadows, missed detections), a few clutter lines and blobs (players' outlines, boards),
    weaker responses.

Loss
    Contrastive, margin m = 1: ``y D + (1 - y) max(0, m - D)`` with D the squared distance of
    the two unit features.

Training is seeded and resumable: the pairs of step ``k`` come from
``np.random.default_rng([seed, k])``, so a resumed run sees the same data as an uninterrupted
one. The checkpoint (next to the output, ``<out>.ckpt``) is read with
``torch.load(weights_only=True)``.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np
import torch

from ..camera import REFERENCE_WIDTH_PX, CameraBatch, at_width
from ..engine import render_edges
from .siamese import DEFAULT_CHANNELS, INPUT_SIZE
from .siamese_net import SiameseBranch, images_to_tensor, save_siamese
from ..torch_files import load_torch_dict

__all__ = ["SIMILAR_PAN_DEG", "SIMILAR_TILT_DEG", "SIMILAR_FOCAL_PX", "similar",
           "PairBatch", "PairSampler", "augment_edges", "contrastive_loss", "TrainConfig",
           "train_siamese", "checkpoint_path"]

SIMILAR_PAN_DEG = 1.0
SIMILAR_TILT_DEG = 0.5
SIMILAR_FOCAL_PX = 30.0
"""Similarity thresholds of the paper (Sec. IV); the focal one is px at 1280 px image width."""


def similar(a: np.ndarray, b: np.ndarray, image_width: float = REFERENCE_WIDTH_PX,
            pan_deg: float = SIMILAR_PAN_DEG, tilt_deg: float = SIMILAR_TILT_DEG,
            focal_px: float = SIMILAR_FOCAL_PX) -> np.ndarray:
    """(N,) bool: cameras ``a`` and ``b`` (N, 7) (``CameraBatch.as_array``) count as similar.

    Similar means |dpan| < ``pan_deg``, |dtilt| < ``tilt_deg`` and |df| < ``focal_px`` (px at
    1280 px width, scaled to ``image_width``, the width the focal lengths refer to). The
    centres do not enter (the paper's definition).
    """
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    dpan = np.abs(np.angle(np.exp(1j * (a[:, 1] - b[:, 1]))))
    dtilt = np.abs(a[:, 2] - b[:, 2])
    df = np.abs(a[:, 0] - b[:, 0])
    return ((dpan < np.radians(pan_deg)) & (dtilt < np.radians(tilt_deg))
            & (df < at_width(focal_px, image_width)))


# --------------------------------------------------------------------------- augmentation


def augment_edges(img: np.ndarray, rng: np.random.Generator, strength: float = 1.0) -> None:
    """Corrupt one uint8 (h, w) edge image in place like a real field-marking detection.

    Occlusion blobs and erased stretches centred on marking pixels, clutter lines and blobs
    anywhere, and now and then weaker (dimmer) markings. ``strength`` scales the counts.
    """
    h, w = img.shape
    s = h / 180.0  # sizes are given for 320 x 180
    on = np.flatnonzero(img > 127)
    if len(on):
        for _ in range(rng.poisson(2.0 * strength)):  # occluded blobs (players, ball, shadow)
            c = on[rng.integers(len(on))]
            ax = (int(rng.integers(2, 10) * s), int(rng.integers(3, 16) * s))
            cv2.ellipse(img, (int(c % w), int(c // w)), ax, 0.0, 0.0, 360.0, 0, -1)
        for _ in range(rng.poisson(1.0 * strength)):  # erased stretches (missed detections)
            c = on[rng.integers(len(on))]
            ang, length = rng.uniform(0, np.pi), rng.uniform(10, 60) * s
            dx, dy = 0.5 * length * np.cos(ang), 0.5 * length * np.sin(ang)
            x, y = c % w, c // w
            cv2.line(img, (int(x - dx), int(y - dy)), (int(x + dx), int(y + dy)), 0,
                     max(2, int(rng.integers(3, 8) * s)))
        if rng.random() < 0.05 * strength:  # a large missed region (heavy shadow)
            x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
            cv2.rectangle(img, (x0, y0), (x0 + int(rng.integers(30, 120) * s),
                                          y0 + int(rng.integers(20, 80) * s)), 0, -1)
    for _ in range(rng.poisson(1.0 * strength)):  # clutter lines (boards, shirts, goal posts)
        x, y = rng.uniform(0, w), rng.uniform(0, h)
        ang, length = rng.uniform(0, np.pi), rng.uniform(5, 80) * s
        cv2.line(img, (int(x), int(y)), (int(x + length * np.cos(ang)),
                                         int(y + length * np.sin(ang))), 255, 1, cv2.LINE_AA)
    for _ in range(rng.poisson(1.5 * strength)):  # clutter blobs (players' outlines)
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        ax = (max(1, int(rng.integers(1, 4) * s)), max(1, int(rng.integers(2, 8) * s)))
        cv2.ellipse(img, (x, y), ax, 0.0, 0.0, 360.0, 255, 1, cv2.LINE_AA)
    if rng.random() < 0.2 * strength:  # weak responses
        np.multiply(img, rng.uniform(0.5, 1.0), out=img, casting="unsafe")


# --------------------------------------------------------------------------- pairs


@dataclass
class PairBatch:
    """Pairs of edge images with labels (1 similar, 0 dissimilar) and their cameras."""

    x1: np.ndarray  # (N, h, w) uint8
    x2: np.ndarray  # (N, h, w) uint8
    labels: np.ndarray  # (N,) float32
    cams1: np.ndarray  # (N, 7) CameraBatch.as_array()
    cams2: np.ndarray  # (N, 7)
    kind: np.ndarray  # (N,) int8: 0 positive, 1 hard negative, 2 random negative (as drawn)


class PairSampler:
    """Draws labelled image pairs from a venue prior and renders them (see module docstring)."""

    def __init__(self, prior: Any, template: Any, image_size: tuple[int, int] = INPUT_SIZE,
                 positive_fraction: float = 0.5, hard_fraction: float = 0.5,
                 center_jitter: float = 0.25, hard_pan_deg: float = 4.0,
                 hard_tilt_deg: float = 2.0, hard_focal_frac: float = 0.1,
                 augment: bool = True, augment_prob: tuple[float, float] = (0.5, 0.9),
                 thick_prob: float = 0.25, aliased_prob: float = 0.25) -> None:
        if not 0.0 <= positive_fraction <= 1.0 or not 0.0 <= hard_fraction <= 1.0:
            raise ValueError("positive_fraction and hard_fraction must lie in [0, 1]")
        self.prior, self.template = prior, template
        self.image_size = (int(image_size[0]), int(image_size[1]))
        self.positive_fraction, self.hard_fraction = positive_fraction, hard_fraction
        self.center_jitter = float(center_jitter)
        self.hard = (np.radians(hard_pan_deg), np.radians(hard_tilt_deg), float(hard_focal_frac))
        self.augment, self.augment_prob = augment, augment_prob
        self.thick_prob, self.aliased_prob = thick_prob, aliased_prob
        self.width = float(prior.image_size[0])
        self.thresholds = (np.radians(SIMILAR_PAN_DEG), np.radians(SIMILAR_TILT_DEG),
                           at_width(SIMILAR_FOCAL_PX, self.width))

    def cameras(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray]:
        """(cams1, cams2, kind) for ``n`` pairs, as (n, 7) arrays."""
        batch, where = self.prior.sample_positions(n, seed=int(rng.integers(2**63)))
        a = batch.as_array()
        std = np.array([p.center_std for p in self.prior.positions])[where]
        n_pos = int(round(n * self.positive_fraction))
        n_hard = int(round((n - n_pos) * self.hard_fraction))
        kind = np.repeat(np.array([0, 1, 2], dtype=np.int8), [n_pos, n_hard, n - n_pos - n_hard])
        b = a.copy()
        near = kind < 2
        m = int(near.sum())
        pan_t, tilt_t, f_t = self.thresholds
        box = np.where(kind[near, None] == 0,
                       np.array([pan_t, tilt_t, f_t]) * 0.999,
                       np.column_stack([np.full(m, self.hard[0]), np.full(m, self.hard[1]),
                                        self.hard[2] * a[near, 0]]))
        d = rng.uniform(-1.0, 1.0, (m, 3)) * box
        b[near, 1] += d[:, 0]
        b[near, 2] += d[:, 1]
        b[near, 0] = np.maximum(b[near, 0] + d[:, 2], 0.2 * a[near, 0])
        b[near, 4:7] += rng.normal(0.0, 1.0, (m, 3)) * self.center_jitter * std[near]
        far = ~near
        if far.any():
            b[far] = self.prior.sample(int(far.sum()), seed=int(rng.integers(2**63))).as_array()
        return a, b, kind

    def render(self, cams: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N, h, w) uint8 edge images of (N, 7) cameras, with random line styles."""
        batch = CameraBatch.from_array(cams, self.prior.image_size)
        hs = batch.homographies(self.image_size)
        w, h = self.image_size
        out = np.empty((len(cams), h, w), dtype=np.uint8)
        u = rng.random(len(cams))
        styles = ((u < self.thick_prob, 2, True),
                  ((u >= self.thick_prob) & (u < self.thick_prob + self.aliased_prob), 1, False),
                  (u >= self.thick_prob + self.aliased_prob, 1, True))
        for sel, width, aa in styles:
            if sel.any():
                out[sel] = render_edges(hs[sel], self.template, self.image_size,
                                        line_width_px=width, antialias=aa, workers=1)
        return out

    def sample(self, n: int, rng: np.random.Generator) -> PairBatch:
        """``n`` labelled, rendered (and augmented) pairs."""
        a, b, kind = self.cameras(n, rng)
        x = self.render(np.concatenate([a, b]), rng)
        x1, x2 = x[:n], x[n:]
        if self.augment:
            for imgs, p in zip((x1, x2), self.augment_prob):
                for i in np.flatnonzero(rng.random(n) < p):
                    augment_edges(imgs[i], rng)
        labels = similar(a, b, self.width).astype(np.float32)
        return PairBatch(x1, x2, labels, a, b, kind)


# --------------------------------------------------------------------------- loss


def contrastive_loss(f1: torch.Tensor, f2: torch.Tensor, y: torch.Tensor,
                     margin: float = 1.0, reduction: str = "mean") -> torch.Tensor:
    """Hadsell et al.'s contrastive loss in the paper's form: ``y D + (1-y) max(0, m - D)``.

    ``D = ||f1 - f2||^2`` (squared Euclidean distance per row), ``y`` 1 for similar pairs.
    """
    d = (f1 - f2).pow(2).sum(dim=1)
    loss = y * d + (1.0 - y) * torch.clamp(margin - d, min=0.0)
    if reduction == "mean":
        return loss.mean()
    if reduction == "sum":
        return loss.sum()
    if reduction == "none":
        return loss
    raise ValueError(f"unknown reduction {reduction!r}")


# --------------------------------------------------------------------------- training


@dataclass
class TrainConfig:
    """Everything that determines a training run (stored in checkpoints and weights)."""

    sport: str = "soccer"
    prior: str = "worldcup"
    steps: int = 6000
    batch: int = 64  # pairs per step
    seed: int = 0
    lr: float = 1e-3
    lr_final_frac: float = 0.05  # cosine decay to lr * this
    warmup_steps: int = 100
    weight_decay: float = 1e-6
    margin: float = 1.0
    channels: tuple[int, ...] = DEFAULT_CHANNELS
    positive_fraction: float = 0.5
    hard_fraction: float = 0.5
    center_jitter: float = 0.25
    augment: bool = True
    chunk: int = 16  # pairs per forward/backward pass (gradients accumulated; cache friendly)
    checkpoint_every: int = 250
    val_pairs: int = 256

    def key(self) -> dict:
        """The fields a resumed run must share with its checkpoint (all but ``steps``)."""
        d = asdict(self)
        d.pop("steps")
        d.pop("checkpoint_every")
        d["channels"] = list(d["channels"])
        return d


def checkpoint_path(out: str | Path) -> Path:
    """Where :func:`train_siamese` keeps its resumable state for output ``out``."""
    out = Path(out)
    return out.with_name(out.name + ".ckpt")


def _lr_at(cfg: TrainConfig, step: int) -> float:
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    t = (step - cfg.warmup_steps) / max(1, cfg.steps - cfg.warmup_steps)
    lo = cfg.lr * cfg.lr_final_frac
    return lo + 0.5 * (cfg.lr - lo) * (1.0 + math.cos(math.pi * min(1.0, t)))


@dataclass
class TrainResult:
    """What :func:`train_siamese` reports (also stored as the weights' metadata)."""

    out: str
    steps: int
    final_loss: float  # mean training loss over the last <= 100 steps
    val_loss: float  # loss on the fixed validation pairs at the end
    val_pos_dist: float  # mean squared distance of similar validation pairs
    val_neg_dist: float  # ... of dissimilar ones
    wall_s: float  # training time of this invocation (excludes earlier resumed parts)
    total_wall_s: float  # over all parts of a resumed run
    history: list[dict] = field(default_factory=list)


def _validate(net: SiameseBranch, val: PairBatch, margin: float) -> tuple[float, float, float]:
    with torch.inference_mode():
        f1 = torch.cat([net(images_to_tensor(val.x1[s:s + 32])) for s in range(0, len(val.x1), 32)])
        f2 = torch.cat([net(images_to_tensor(val.x2[s:s + 32])) for s in range(0, len(val.x2), 32)])
        y = torch.from_numpy(val.labels)
        loss = float(contrastive_loss(f1, f2, y, margin))
        d = (f1 - f2).pow(2).sum(1).numpy()
    pos = val.labels > 0.5
    return loss, float(d[pos].mean()) if pos.any() else math.nan, \
        float(d[~pos].mean()) if (~pos).any() else math.nan


def _load_checkpoint(path: Path) -> dict:
    return load_torch_dict(path, "sportscal-siamese-ckpt-v1", "training checkpoint")


def train_siamese(out: str | Path, cfg: TrainConfig, prior: Any, template: Any,
                  resume: bool = False, progress: bool = True,
                  log: Callable[[str], None] | None = None) -> TrainResult:
    """Train the siamese branch network and write its weights to ``out``.

    ``prior`` is a :class:`~sportscal_core.prior.VenuePrior` (``cfg.prior`` is its recorded
    name), ``template`` the field template. With ``resume`` the run continues from
    ``checkpoint_path(out)`` when it exists (its configuration, except ``steps``, must match).
    Returns a :class:`TrainResult`; the weights carry it as metadata.
    """
    out = Path(out)
    ckpt = checkpoint_path(out)
    torch.manual_seed(cfg.seed)
    net = SiameseBranch(tuple(cfg.channels))
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sampler = PairSampler(prior, template, INPUT_SIZE, cfg.positive_fraction, cfg.hard_fraction,
                          cfg.center_jitter, augment=cfg.augment)
    start, history, losses, wall_before = 0, [], [], 0.0
    if resume and ckpt.is_file():
        ck = _load_checkpoint(ckpt)
        if ck.get("config") != cfg.key():
            raise ValueError(f"{ckpt}: checkpoint was made with another configuration "
                             f"({ck.get('config')}); remove it or repeat the original options")
        net.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        start, history = int(ck["step"]), list(ck.get("history", []))
        losses, wall_before = list(ck.get("recent_losses", [])), float(ck.get("wall_s", 0.0))
        if log:
            log(f"resuming from {ckpt} at step {start}")
    val = sampler.sample(cfg.val_pairs, np.random.default_rng([cfg.seed, 2**31]))
    t0 = time.perf_counter()

    def save_ckpt(step: int) -> None:
        tmp = ckpt.with_name(ckpt.name + ".tmp")
        torch.save({"format": "sportscal-siamese-ckpt-v1", "config": cfg.key(), "step": step,
                    "model": net.state_dict(), "optimizer": opt.state_dict(),
                    "history": history, "recent_losses": losses[-100:],
                    "wall_s": wall_before + time.perf_counter() - t0}, tmp)
        tmp.replace(ckpt)

    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=cfg.steps, initial=start, desc="train-features", unit="step",
                   dynamic_ncols=True)
    net.train()
    step = start
    try:
        for step in range(start, cfg.steps):
            for g in opt.param_groups:
                g["lr"] = _lr_at(cfg, step)
            pairs = sampler.sample(cfg.batch, np.random.default_rng([cfg.seed, step]))
            opt.zero_grad(set_to_none=True)
            total = 0.0
            for s in range(0, cfg.batch, cfg.chunk):
                e = min(s + cfg.chunk, cfg.batch)
                x = images_to_tensor(np.concatenate([pairs.x1[s:e], pairs.x2[s:e]]))
                f = net(x)
                y = torch.from_numpy(pairs.labels[s:e])
                loss = contrastive_loss(f[: e - s], f[e - s:], y, cfg.margin, "sum") / cfg.batch
                loss.backward()
                total += float(loss.detach())
            opt.step()
            losses.append(total)
            losses = losses[-100:]
            if bar is not None:
                bar.update(1)
                if step % 10 == 0:
                    bar.set_postfix(loss=f"{np.mean(losses):.4f}", lr=f"{_lr_at(cfg, step):.1e}")
            done = step + 1
            if done % cfg.checkpoint_every == 0 or done == cfg.steps:
                vl, vp, vn = _validate(net, val, cfg.margin)
                net.train()
                history.append({"step": done, "train_loss": float(np.mean(losses)),
                                "val_loss": vl, "val_pos_dist": vp, "val_neg_dist": vn,
                                "wall_s": round(wall_before + time.perf_counter() - t0, 1)})
                save_ckpt(done)
                if log:
                    msg = (f"step {done}: train {np.mean(losses):.4f}, val {vl:.4f} "
                           f"(D pos {vp:.3f}, neg {vn:.3f})")
                    if bar is not None:
                        with bar.external_write_mode():
                            log(msg)
                    else:
                        log(msg)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    if not history or history[-1]["step"] != cfg.steps:  # nothing to do (already trained)
        vl, vp, vn = _validate(net, val, cfg.margin)
        history.append({"step": cfg.steps, "train_loss": float(np.mean(losses)) if losses
                        else math.nan, "val_loss": vl, "val_pos_dist": vp, "val_neg_dist": vn,
                        "wall_s": round(wall_before + wall, 1)})
    last = history[-1]
    result = TrainResult(str(out), cfg.steps, last["train_loss"], last["val_loss"],
                         last["val_pos_dist"], last["val_neg_dist"], round(wall, 1),
                         round(wall_before + wall, 1), history)
    meta = {"sport": cfg.sport, "prior": cfg.prior, "steps": cfg.steps, "seed": cfg.seed,
            "batch": cfg.batch, "final_loss": result.final_loss, "val_loss": result.val_loss,
            "val_pos_dist": result.val_pos_dist, "val_neg_dist": result.val_neg_dist,
            "train_wall_s": result.total_wall_s, "config": cfg.key(),
            "torch": str(torch.__version__), "history": history}
    save_siamese(out, net.eval(), meta)
    return result
