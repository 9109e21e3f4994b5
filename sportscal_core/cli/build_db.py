"""``sportscal build-db``: build a feature-pose database (one .npz file)."""
from __future__ import annotations

import argparse
import time

from ..fields import available_sports


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("build-db", help="build a feature-pose database",
                       description="Sample cameras from a venue prior, render their edge images "
                                   "and store their features and poses in one .npz file.")
    p.add_argument("--sport", default="soccer", choices=available_sports())
    p.add_argument("--prior", help="venue prior name or YAML (default: the sport's bundled one)")
    p.add_argument("--size", type=int, default=100_000, help="number of poses (default 100000)")
    p.add_argument("--feature",
                   help="deep (bundled siamese weights), hog, hog-pca (bundled projection) or a "
                        "weights file (.pt); default: the sport's (see DEFAULT_FEATURE)")
    p.add_argument("--out", help="output .npz (default: the default-database cache file, "
                                 "$SPORTSCAL_CACHE or ~/.cache/sportscal)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--batch", type=int, default=1024, help="poses rendered per batch")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..database import FeatureDatabase, build_database, default_database_path
    from ..features import load_feature
    from ..prior import DEFAULT_PRIOR, load_prior

    if args.size < 1:
        raise ValueError("--size must be positive")
    if args.batch < 1:
        raise ValueError("--batch must be positive")
    prior = load_prior(args.prior or DEFAULT_PRIOR.get(args.sport, args.sport))
    if prior.sport != args.sport:
        raise ValueError(f"prior {prior.name!r} is for {prior.sport}, not {args.sport}")
    feature = load_feature(args.feature, args.sport)
    out = args.out or str(default_database_path(args.sport, feature, args.size, args.seed, prior))
    if not out.endswith(".npz"):
        raise ValueError(f"--out {out}: use a .npz file name")
    db = build_database(feature, prior, None, args.size, args.seed, batch=args.batch,
                        progress=not args.quiet)
    db.save(out)
    t0 = time.perf_counter()
    FeatureDatabase.load(out)
    load_s = time.perf_counter() - t0
    print(f"wrote {out}: {len(db)} poses x {db.dim}-D {feature.name} features, "
          f"built in {db.meta['build_s']:.1f} s, loads in {load_s:.2f} s")
    return 0
