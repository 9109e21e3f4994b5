"""Training the siamese edge feature (Chen & Little, Sec. III-B) on pairs from the pose engine.

Pairs and images: :mod:`.pairs`.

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

import numpy as np
import torch

from .pairs import (SIMILAR_FOCAL_PX, SIMILAR_PAN_DEG, SIMILAR_TILT_DEG, PairBatch, PairSampler,
                    augment_edges, similar)
from .siamese import DEFAULT_CHANNELS, INPUT_SIZE
from .siamese_net import SiameseBranch, images_to_tensor, save_siamese
from ..torch_files import load_torch_dict

__all__ = ["SIMILAR_PAN_DEG", "SIMILAR_TILT_DEG", "SIMILAR_FOCAL_PX", "similar",
           "PairBatch", "PairSampler", "augment_edges", "contrastive_loss", "TrainConfig",
           "train_siamese", "checkpoint_path"]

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
