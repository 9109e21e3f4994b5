"""Options and checks shared by the training commands (``train-features``,
``train-detector``)."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..fields import available_sports


def add_training_arguments(p: argparse.ArgumentParser, steps: int, batch: int, lr: float,
                           threads: int, batch_unit: str) -> None:
    """--sport, --prior, --out, --steps, --batch, --seed, --lr, --threads, --resume, --quiet
    with the command's defaults."""
    p.add_argument("--sport", default="soccer", choices=available_sports())
    p.add_argument("--prior", help="venue prior name or YAML (default: the sport's bundled one)")
    p.add_argument("--out", required=True, help="weights file to write (.pt)")
    p.add_argument("--steps", type=int, default=steps,
                   help=f"optimiser steps (default {steps})")
    p.add_argument("--batch", type=int, default=batch,
                   help=f"{batch_unit} per step (default {batch})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--lr", type=float, default=lr, help="Adam learning rate (cosine decay)")
    p.add_argument("--threads", type=int, default=threads,
                   help=f"torch CPU threads (default {threads})")
    p.add_argument("--resume", action="store_true",
                   help="continue from <out>.ckpt when it exists (same options, --steps may grow)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def training_setup(args: argparse.Namespace):
    """Check --out, set torch's threads and load the sport's prior; returns (out, prior)."""
    import torch

    from ..prior import DEFAULT_PRIOR, load_prior

    out = Path(args.out)
    if out.suffix not in (".pt", ".pth"):
        raise ValueError(f"--out {out}: use a .pt file name")
    torch.set_num_threads(args.threads)
    prior = load_prior(args.prior or DEFAULT_PRIOR.get(args.sport, args.sport))
    if prior.sport != args.sport:
        raise ValueError(f"prior {prior.name!r} is for {prior.sport}, not {args.sport}")
    return out, prior
