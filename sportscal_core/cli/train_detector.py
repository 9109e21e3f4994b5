"""``sportscal train-detector``: train the two-stage network marking detector on synthetic
frames."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..fields import available_sports


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train-detector", help="train the two-stage network detector (CPU)",
                       description="Train the two-stage marking detector (surface U-Net, then "
                                   "a marking U-Net on the masked image; Chen & Little, "
                                   "Sec. III-C) on synthetic broadcast frames. Seeded and "
                                   "resumable (checkpoint <out>.ckpt).")
    p.add_argument("--sport", default="soccer", choices=available_sports())
    p.add_argument("--prior", help="venue prior name or YAML (default: the sport's bundled one)")
    p.add_argument("--out", required=True, help="weights file to write (.pt)")
    p.add_argument("--steps", type=int, default=1000, help="optimiser steps (default 1000)")
    p.add_argument("--batch", type=int, default=8, help="frames per step (default 8)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--lr", type=float, default=2e-3, help="Adam learning rate (cosine decay)")
    p.add_argument("--pool", type=int, default=300, help="frames kept in memory (default 300)")
    p.add_argument("--refresh-every", type=int, default=10, metavar="K",
                   help="replace one pool frame by a fresh one every K steps (0: never)")
    p.add_argument("--gan", action="store_true",
                   help="pix2pix loss for the markings: PatchGAN + 100 x L1 (default BCE)")
    p.add_argument("--save-every", type=int, default=100, help="checkpoint period, steps")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    p.add_argument("--resume", action="store_true",
                   help="continue from <out>.ckpt when it exists (same options, --steps may grow)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import torch

    from ..detect.train import TrainConfig, train_detector
    from ..prior import DEFAULT_PRIOR, load_prior

    if args.steps < 1 or args.batch < 1:
        raise ValueError("--steps and --batch must be >= 1")
    if args.threads < 1 or args.pool < 1 or args.save_every < 1 or args.refresh_every < 0:
        raise ValueError("--threads, --pool and --save-every must be >= 1, --refresh-every >= 0")
    out = Path(args.out)
    if out.suffix not in (".pt", ".pth"):
        raise ValueError(f"--out {out}: use a .pt file name")
    torch.set_num_threads(args.threads)
    prior = load_prior(args.prior or DEFAULT_PRIOR.get(args.sport, args.sport))
    if prior.sport != args.sport:
        raise ValueError(f"prior {prior.name!r} is for {prior.sport}, not {args.sport}")
    cfg = TrainConfig(sport=args.sport, prior=prior.name, steps=args.steps, batch=args.batch,
                      seed=args.seed, lr=args.lr, pool=args.pool,
                      refresh_every=args.refresh_every, gan=args.gan,
                      save_every=args.save_every)
    log = (lambda m: print(m, file=sys.stderr)) if not args.quiet else None
    res = train_detector(out, cfg, prior, resume=args.resume, progress=not args.quiet, log=log)
    print(f"wrote {out}: {res.steps} steps x {args.batch} frames, final loss "
          f"{res.final_loss:.4f} (validation: surface {res.val_surface_loss:.4f}, markings "
          f"{res.val_marking_loss:.4f}), {res.total_wall_s:.0f} s")
    return 0
