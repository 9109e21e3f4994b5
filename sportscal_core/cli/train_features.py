"""``sportscal train-features``: train the siamese edge-feature network on synthetic pairs."""
from __future__ import annotations

import argparse
import json
import sys

from .training_options import add_training_arguments, training_setup


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train-features", help="train the siamese edge feature (CPU)",
                       description="Train the siamese edge-feature network (Chen & Little, "
                                   "Sec. III-B) on edge-image pairs rendered on the fly from a "
                                   "venue prior. Seeded and resumable (checkpoint <out>.ckpt).")
    add_training_arguments(p, steps=6000, batch=64, lr=1e-3, threads=2, batch_unit="pairs")
    p.add_argument("--center-jitter", type=float, default=0.25,
                   help="std of the partner camera's centre offset, in prior stds (0.25)")
    p.add_argument("--no-augment", action="store_true", help="train on clean renderings only")
    p.add_argument("--check", type=int, default=0, metavar="N",
                   help="afterwards, retrieval check with an N-pose database and 500 queries")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..fields import load_template
    from ..features.training import TrainConfig, train_siamese

    if args.steps < 1 or args.batch < 2:
        raise ValueError("--steps must be >= 1 and --batch >= 2")
    if args.threads < 1:
        raise ValueError("--threads must be >= 1")
    out, prior = training_setup(args)
    template = load_template(args.sport)
    cfg = TrainConfig(sport=args.sport, prior=prior.name, steps=args.steps, batch=args.batch,
                      seed=args.seed, lr=args.lr, center_jitter=args.center_jitter,
                      augment=not args.no_augment)
    log = (lambda m: print(m, file=sys.stderr)) if not args.quiet else None
    res = train_siamese(out, cfg, prior, template, resume=args.resume,
                        progress=not args.quiet, log=log)
    print(f"wrote {out}: {res.steps} steps x {args.batch} pairs, final loss "
          f"{res.final_loss:.4f} (validation {res.val_loss:.4f}; mean D similar "
          f"{res.val_pos_dist:.3f}, dissimilar {res.val_neg_dist:.3f}), "
          f"{res.total_wall_s:.0f} s")
    if args.check:
        from ..database import retrieval_check
        from ..features import load_siamese

        feature = load_siamese(out)
        for augment in (False, True):
            r = retrieval_check(feature, prior, template, db_size=args.check, n_query=500,
                                augment=augment)
            print(json.dumps(r))
    return 0
