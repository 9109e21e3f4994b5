"""Training of the two-stage network detector (``sportscal train-detector``) on synthetic frames.

Frames come from ``synth.sample_frame`` (camera from the venue prior, look from
``FrameStyle.sample``) rendered at the stage-2 size; a pool of ``pool`` frames is kept in
memory and one slot is replaced by a fresh frame every ``refresh_every`` steps (frame ``k`` of
a run is drawn with ``default_rng([seed, 7, k])``: seeded, and disjoint from the integer seeds
``bench detect`` uses).  Each step takes ``batch`` frames of the pool (``default_rng([seed,
step])``, random horizontal flips) and minimises

A ``grey_share`` of the frames is turned grey (mono cameras).

* stage 1: BCE of the surface logits against the soft surface mask (256x144);
* stage 2: BCE (positive weight ``pos_weight``) of the marking logits against the visible
  markings, on the image masked by the *true* soft mask (half of the batch) or by stage 1's
  detached prediction (the other half), so stage 2 learns to live with stage 1's errors.

With ``gan`` stage 2 is trained as in pix2pix instead: a PatchGAN discriminator on (masked
image, marking map) pairs and ``l1_weight`` (100) times the L1 distance to the target.

Checkpoints (``<out>.ckpt``: model, optimiser(s), step, loss history) and the weights file
(``<out>``, model only) are written every ``save_every`` steps and at the end, both plain dicts
read back with ``torch.load(weights_only=True)``; ``resume`` continues a run (same options,
``steps`` may grow) with the pool rebuilt exactly as it was.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from .network import FORMAT, NetworkConfig, TwoStageNet, frame_tensor
from ..torch_files import load_torch_dict

__all__ = ["CKPT_FORMAT", "FramePool", "PatchDiscriminator", "TrainConfig", "TrainResult",
           "checkpoint_path", "train_detector"]

CKPT_FORMAT = "sportscal-detector-ckpt-v1"


@dataclass(frozen=True)
class TrainConfig:
    sport: str = "soccer"
    prior: str = "worldcup"
    steps: int = 1000
    batch: int = 8
    seed: int = 0
    lr: float = 2e-3
    pool: int = 300
    refresh_every: int = 10
    pos_weight: float = 3.0
    threshold: float = 0.5
    """Marking probability threshold recorded with the weights for detection (training does
    not use it): thin lines (volleyball's 5 cm) keep the per-pixel probability below 0.5."""
    grey_share: float = 0.1
    """Share of frames turned to grey (mono cameras, ``mono8`` input) before training."""
    gan: bool = False
    l1_weight: float = 100.0
    save_every: int = 100
    val_frames: int = 16
    network: dict = field(default_factory=NetworkConfig)


@dataclass
class TrainResult:
    steps: int
    final_loss: float  # mean loss over the last <= 50 steps
    val_surface_loss: float
    val_marking_loss: float
    wall_s: float
    total_wall_s: float
    history: list[dict] = field(default_factory=list)


def checkpoint_path(out: str | Path) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".ckpt")


class PatchDiscriminator(nn.Module):
    """pix2pix PatchGAN (70x70-style, reduced): conditioned on the masked image."""

    def __init__(self, cin: int = 4, ch: int = 16):
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(cin, ch, 4, 2, 1), nn.LeakyReLU(0.2, True),
            nn.Conv2d(ch, 2 * ch, 4, 2, 1), nn.BatchNorm2d(2 * ch), nn.LeakyReLU(0.2, True),
            nn.Conv2d(2 * ch, 4 * ch, 4, 2, 1), nn.BatchNorm2d(4 * ch), nn.LeakyReLU(0.2, True),
            nn.Conv2d(4 * ch, 4 * ch, 4, 1, 1), nn.BatchNorm2d(4 * ch), nn.LeakyReLU(0.2, True),
            nn.Conv2d(4 * ch, 1, 4, 1, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class FramePool:
    """In-memory synthetic frames at the two network sizes (uint8)."""

    def __init__(self, cfg: TrainConfig, prior: Any, ids: list[int], salt: int = 7,
                 progress: bool = False):
        self.cfg, self.prior, self.salt = cfg, prior, salt
        self.big_size = tuple(cfg.network["marking_size"])
        self.small_size = tuple(cfg.network["surface_size"])
        bw, bh = self.big_size
        sw, sh = self.small_size
        n = len(ids)
        self.big = np.zeros((n, bh, bw, 3), np.uint8)
        self.small = np.zeros((n, sh, sw, 3), np.uint8)
        self.surf_small = np.zeros((n, sh, sw), np.uint8)
        self.surf_big = np.zeros((n, bh, bw), np.uint8)
        self.marks = np.zeros((n, bh, bw), np.uint8)
        it = range(n)
        if progress:
            from tqdm import tqdm
            it = tqdm(it, desc="frames", unit="frame", leave=False)
        for j in it:
            self.put(j, ids[j])

    def put(self, j: int, frame_id: int) -> None:
        from ..synth import sample_frame

        f = sample_frame(self.cfg.sport, self.prior,
                         np.random.default_rng([self.cfg.seed, self.salt, frame_id]),
                         image_size=self.big_size)
        image = f.image
        if np.random.default_rng([self.cfg.seed, self.salt, frame_id, 1]).random() < \
                self.cfg.grey_share:
            image = cv2.cvtColor(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
        self.big[j] = image
        self.small[j] = cv2.resize(image, self.small_size, interpolation=cv2.INTER_AREA)
        self.surf_big[j] = f.surface
        self.surf_small[j] = cv2.resize(f.surface, self.small_size, interpolation=cv2.INTER_AREA)
        self.marks[j] = np.where(f.markings >= 128, 255, 0)

    def batch(self, idx: np.ndarray, flip: np.ndarray) -> tuple[torch.Tensor, ...]:
        def take(a: np.ndarray) -> np.ndarray:
            b = a[idx].copy()
            b[flip] = b[flip][:, :, ::-1]
            return b

        big, small = frame_tensor(take(self.big)), frame_tensor(take(self.small))
        m = lambda a: torch.from_numpy(take(a)).float().div_(255.0)[:, None]  # noqa: E731
        return small, big, m(self.surf_small), m(self.surf_big), m(self.marks)


def _slot_ids(cfg: TrainConfig, step: int) -> list[int]:
    """Frame id in each pool slot after ``step`` steps (slot r % pool gets frame pool + r at
    refresh r, i.e. at step (r + 1) * refresh_every)."""
    ids = list(range(cfg.pool))
    if cfg.refresh_every > 0:
        n_ref = step // cfg.refresh_every
        for j in range(cfg.pool):
            if n_ref > j:  # refreshes j, j + pool, ... < n_ref
                r = j + ((n_ref - 1 - j) // cfg.pool) * cfg.pool
                ids[j] = cfg.pool + r
    return ids


def _losses(net: TwoStageNet, b: tuple[torch.Tensor, ...], cfg: TrainConfig,
            disc: PatchDiscriminator | None, true_mask_rows: torch.Tensor
            ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None, torch.Tensor]:
    """(surface loss, marking loss (generator side), discriminator input of the fake, masked
    input)."""
    small, big, surf_s, surf_b, marks = b
    s_logit = net.surface_logits(small)
    loss_s = F.binary_cross_entropy_with_logits(s_logit, surf_s)
    pred = torch.sigmoid(s_logit).detach()
    pred_b = F.interpolate(pred, size=big.shape[-2:], mode="bilinear", align_corners=False)
    mask = torch.where(true_mask_rows[:, None, None, None], surf_b, pred_b)
    masked = big * mask
    m_logit = net.markings(masked)
    if disc is None:
        loss_m = F.binary_cross_entropy_with_logits(
            m_logit, marks, pos_weight=torch.tensor(cfg.pos_weight))
        return loss_s, loss_m, None, masked
    prob = torch.sigmoid(m_logit)
    fake = torch.cat([masked, prob], 1)
    d_fake = disc(fake)
    loss_m = (F.binary_cross_entropy_with_logits(d_fake, torch.ones_like(d_fake))
              + cfg.l1_weight * (prob - marks).abs().mean())
    return loss_s, loss_m, fake, masked


def _load_checkpoint(path: Path) -> dict:
    return load_torch_dict(path, CKPT_FORMAT, "detector training checkpoint")


def _save_weights(out: Path, net: TwoStageNet, cfg: TrainConfig, step: int,
                  meta: dict) -> None:
    blob = {"format": FORMAT, "config": net.config,
            "state_dict": {k: v.detach().clone() for k, v in net.state_dict().items()},
            "meta": {"sport": cfg.sport, "prior": cfg.prior, "steps": int(step),
                     "batch": cfg.batch, "seed": cfg.seed, "gan": cfg.gan,
                     "threshold": cfg.threshold, **meta}}
    tmp = out.with_name(out.name + ".tmp")
    torch.save(blob, tmp)
    tmp.replace(out)


def _validate(net: TwoStageNet, val: FramePool, cfg: TrainConfig) -> tuple[float, float]:
    net.eval()
    with torch.inference_mode():
        idx = np.arange(len(val.big))
        small, big, surf_s, surf_b, marks = val.batch(idx, np.zeros(len(idx), bool))
        s_logit = net.surface_logits(small)
        m_logit = net.marking_logits(big, torch.sigmoid(s_logit))
        ls = F.binary_cross_entropy_with_logits(s_logit, surf_s)
        lm = F.binary_cross_entropy_with_logits(m_logit, marks,
                                                pos_weight=torch.tensor(cfg.pos_weight))
    net.train()
    return float(ls), float(lm)


def train_detector(out: str | Path, cfg: TrainConfig, prior: Any, resume: bool = False,
                   progress: bool = True, log: Callable[[str], None] | None = None
                   ) -> TrainResult:
    """Train the two-stage detector; writes ``out`` (weights) and ``<out>.ckpt``."""
    out = Path(out)
    ckpt = checkpoint_path(out)
    torch.manual_seed(cfg.seed)
    net = TwoStageNet(cfg.network)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    disc = PatchDiscriminator() if cfg.gan else None
    opt_d = torch.optim.Adam(disc.parameters(), lr=cfg.lr, betas=(0.5, 0.999)) if disc else None
    start, history, wall_before = 0, [], 0.0
    if resume and ckpt.is_file():
        ck = _load_checkpoint(ckpt)
        saved = dict(ck["train_config"])
        mine = asdict(cfg)
        diff = [k for k in mine if k not in ("steps", "save_every", "threshold")
                and _norm(saved.get(k)) != _norm(mine[k])]
        if diff:
            raise ValueError(f"--resume: options differ from the checkpoint's: {', '.join(diff)}")
        net.load_state_dict(ck["net"])
        opt.load_state_dict(ck["opt"])
        if disc is not None:
            disc.load_state_dict(ck["disc"])
            opt_d.load_state_dict(ck["opt_d"])
        start, history = int(ck["step"]), list(ck["history"])
        wall_before = float(ck["wall_s"])
        if log:
            log(f"resuming {ckpt} at step {start}")
    t_start = time.perf_counter()
    if log:
        log(f"rendering {cfg.pool} training + {cfg.val_frames} validation frames "
            f"at {cfg.network['marking_size']}")
    pool = FramePool(cfg, prior, _slot_ids(cfg, start), progress=progress)
    val = FramePool(cfg, prior, list(range(cfg.val_frames)), salt=8)
    net.train()

    def lr_at(step: int) -> float:
        return cfg.lr * 0.5 * (1 + math.cos(math.pi * min(1.0, step / max(1, cfg.steps))))

    def save(step: int) -> None:
        wall = wall_before + time.perf_counter() - t_start
        _save_weights(out, net, cfg, step, {"wall_s": round(wall, 1)})
        ck = {"format": CKPT_FORMAT, "train_config": asdict(cfg), "step": int(step),
              "net": net.state_dict(), "opt": opt.state_dict(), "history": history,
              "wall_s": wall}
        if disc is not None:
            ck["disc"], ck["opt_d"] = disc.state_dict(), opt_d.state_dict()
        tmp = ckpt.with_name(ckpt.name + ".tmp")
        torch.save(ck, tmp)
        tmp.replace(ckpt)

    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=cfg.steps, initial=start, desc="train-detector", unit="step",
                   dynamic_ncols=True)
    step = start
    try:
        for step in range(start, cfg.steps):
            if cfg.refresh_every > 0 and step > 0 and step % cfg.refresh_every == 0:
                r = step // cfg.refresh_every - 1
                pool.put(r % cfg.pool, cfg.pool + r)
            rng = np.random.default_rng([cfg.seed, step])
            idx = rng.integers(0, cfg.pool, cfg.batch)
            flip = rng.random(cfg.batch) < 0.5
            true_rows = torch.from_numpy(rng.random(cfg.batch) < 0.5)
            b = pool.batch(idx, flip)
            for g in opt.param_groups:
                g["lr"] = lr_at(step)
            loss_s, loss_m, fake, masked = _losses(net, b, cfg, disc, true_rows)
            loss = loss_s + loss_m
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            if disc is not None:
                d_real = disc(torch.cat([masked.detach(), b[4]], 1))
                d_fake = disc(fake.detach())
                loss_d = 0.5 * (F.binary_cross_entropy_with_logits(d_real, torch.ones_like(d_real))
                                + F.binary_cross_entropy_with_logits(d_fake,
                                                                     torch.zeros_like(d_fake)))
                opt_d.zero_grad(set_to_none=True)
                loss_d.backward()
                opt_d.step()
            history.append({"step": step + 1, "loss": loss.item(), "surface": loss_s.item(),
                            "markings": loss_m.item()})
            if bar is not None:
                bar.update(1)
                bar.set_postfix(surf=f"{history[-1]['surface']:.3f}",
                                mark=f"{history[-1]['markings']:.3f}")
            if (step + 1) % cfg.save_every == 0:
                save(step + 1)
        step = cfg.steps
    finally:
        if bar is not None:
            bar.close()
    save(max(step, start))
    vs, vm = _validate(net, val, cfg)
    last = [h["loss"] for h in history[-50:]]
    wall = time.perf_counter() - t_start
    return TrainResult(steps=max(step, start), final_loss=float(np.mean(last)) if last else math.nan,
                       val_surface_loss=vs, val_marking_loss=vm, wall_s=wall,
                       total_wall_s=wall_before + wall, history=history)


def _norm(v: Any) -> Any:
    if isinstance(v, (list, tuple)):
        return [_norm(x) for x in v]
    if isinstance(v, dict):
        return {k: _norm(x) for k, x in v.items()}
    return v
