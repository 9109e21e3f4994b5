"""``sportscal train-detector``: train the two-stage network marking detector on synthetic
frames."""
from __future__ import annotations

import argparse
import sys

from .training_options import add_training_arguments, training_setup


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train-detector", help="train the two-stage network detector (CPU)",
                       description="Train the two-stage marking detector (surface U-Net, then "
                                   "a marking U-Net on the masked image; Chen & Little, "
                                   "Sec. III-C) on synthetic broadcast frames. Seeded and "
                                   "resumable (checkpoint <out>.ckpt).")
    add_training_arguments(p, steps=1000, batch=8, lr=2e-3, threads=1, batch_unit="frames")
    p.add_argument("--pool", type=int, default=300, help="frames kept in memory (default 300)")
    p.add_argument("--refresh-every", type=int, default=10, metavar="K",
                   help="replace one pool frame by a fresh one every K steps (0: never)")
    p.add_argument("--gan", action="store_true",
                   help="pix2pix loss for the markings: PatchGAN + 100 x L1 (default BCE)")
    p.add_argument("--save-every", type=int, default=100, help="checkpoint period, steps")
    p.add_argument("--threshold", type=float, default=0.5,
                   help="marking probability threshold stored with the weights (default 0.5)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..detect.train import TrainConfig, train_detector

    if args.steps < 1 or args.batch < 1:
        raise ValueError("--steps and --batch must be >= 1")
    if not 0.0 < args.threshold < 1.0:
        raise ValueError("--threshold must be in (0, 1)")
    if args.threads < 1 or args.pool < 1 or args.save_every < 1 or args.refresh_every < 0:
        raise ValueError("--threads, --pool and --save-every must be >= 1, --refresh-every >= 0")
    out, prior = training_setup(args)
    cfg = TrainConfig(sport=args.sport, prior=prior.name, steps=args.steps, batch=args.batch,
                      seed=args.seed, lr=args.lr, pool=args.pool,
                      refresh_every=args.refresh_every, gan=args.gan,
                      save_every=args.save_every, threshold=args.threshold)
    log = (lambda m: print(m, file=sys.stderr)) if not args.quiet else None
    res = train_detector(out, cfg, prior, resume=args.resume, progress=not args.quiet, log=log)
    print(f"wrote {out}: {res.steps} steps x {args.batch} frames, final loss "
          f"{res.final_loss:.4f} (validation: surface {res.val_surface_loss:.4f}, markings "
          f"{res.val_marking_loss:.4f}), {res.total_wall_s:.0f} s")
    return 0
