"""``sportscal fit-pca``: fit the PCA projection that compresses HOG features (``hog-pca``)."""
from __future__ import annotations

import argparse

from ..fields import available_sports


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fit-pca", help="fit the PCA projection of the hog-pca feature",
                       description="Render edge images of cameras drawn from a venue prior, "
                                   "compute their HOG features and keep the first principal "
                                   "components (seeded; 83-92 s for 20000 images on 2 cores).")
    p.add_argument("--sport", default="soccer", choices=available_sports())
    p.add_argument("--prior", help="venue prior name or YAML (default: the sport's bundled one)")
    p.add_argument("--samples", type=int, default=20_000, help="edge images (default 20000)")
    p.add_argument("--dim", type=int, default=128, help="components kept (default 128)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", help="output .npz (default: the bundled models/hog_pca_<sport>.npz)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..features import HogFeature, bundled_projection, fit_pca, save_pca
    from ..fields import load_template
    from ..prior import DEFAULT_PRIOR, load_prior

    prior = load_prior(args.prior or DEFAULT_PRIOR.get(args.sport, args.sport))
    if prior.sport != args.sport:
        raise ValueError(f"prior {prior.name!r} is for {prior.sport}, not {args.sport}")
    out = args.out or str(bundled_projection(args.sport))
    if not out.endswith(".npz"):
        raise ValueError(f"--out {out}: use a .npz file name")
    feature = fit_pca(HogFeature(), prior, load_template(args.sport), args.samples, args.dim,
                      args.seed, progress=not args.quiet)
    save_pca(out, feature)
    m = feature.metadata
    print(f"wrote {out}: {feature.dim} of {feature.base.dim} HOG dimensions, "
          f"{100 * m['explained_variance']:.1f} % of the variance of {m['samples']} images "
          f"(prior {m['prior']}, seed {m['seed']}), {m['fit_s']:.0f} s")
    return 0
