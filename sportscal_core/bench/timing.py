"""Per-stage calibration time (observe, retrieve, refine, total): median and p95 over
synthetic 1280x720 edge images from the venue prior, with the database given or the
sport's default (100k poses), and when the line hypotheses run (``--line-hypotheses``:
``always`` times them on every frame; ``retrieve`` includes proposing them)."""
from __future__ import annotations

import argparse

import numpy as np

from ..calibrator_setup import CalibratorSetup, add_fallback_arguments
from ..fields import available_sports
from ..pipeline import LINE_HYPOTHESES, CalibratorConfig
from ..prior import DEFAULT_PRIOR, load_prior
from .common import add_noise_argument, describe_databases, synthetic_edges, timing_table


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sport", default="soccer", choices=available_sports())
    p.add_argument("--database", help="database file (default: the sport's default)")
    p.add_argument("--feature", help="feature of the default database (default: the sport's)")
    add_fallback_arguments(p)
    p.add_argument("--line-hypotheses", default="untrusted", choices=LINE_HYPOTHESES,
                   help="when cameras from the edge image's straight lines are refined too "
                        "(default untrusted: when retrieval and fallback are not trusted)")
    p.add_argument("--n", type=int, default=200, help="frames (default 200)")
    p.add_argument("--seed", type=int, default=123)
    add_noise_argument(p, many=False)


def run(args: argparse.Namespace) -> int:
    cal = CalibratorSetup(args.sport, database=args.database, feature=args.feature,
                          detector=None, fallback=args.fallback,
                          fallback_database=args.fallback_database,
                          config=CalibratorConfig(line_hypotheses=args.line_hypotheses)
                          ).loaded()
    cams = load_prior(DEFAULT_PRIOR[args.sport]).sample(args.n, seed=args.seed)
    rng = np.random.default_rng(args.seed)
    frames = [synthetic_edges(cams[i].homography, cal.template, rng=rng, noise=args.noise)
              for i in range(len(cams))]
    cal.calibrate(frames[0])  # warm-up (caches, first torch call)
    timings = [cal.calibrate(e).timing_ms for e in frames]
    print(f"{args.n} frames 1280x720 ({args.noise or 'clean'} edges), {args.sport}, "
          f"{describe_databases(cal)}, top-{cal.config.top_k} candidates, "
          f"line hypotheses {cal.config.line_hypotheses}")
    print("\n".join(timing_table(timings)))
    ok = np.median([t["total"] for t in timings])
    print(f"total median {ok:.1f} ms")
    return 0
