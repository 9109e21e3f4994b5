"""``sportscal bench ...``: benchmarks that print their figures (not tests)."""
from __future__ import annotations

import argparse

from ..bench import detect, footage, noise_bench, render, synthetic, timing, video, worldcup

BENCHES = {"render": render, "synthetic": synthetic, "worldcup": worldcup, "timing": timing,
           "video": video, "detect": detect, "footage": footage, "noise": noise_bench}
"""Benchmark modules by name; each has ``add_arguments(parser)``, ``run(args)`` and a docstring."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run a benchmark and print its figures",
                       description="Benchmarks of speed and accuracy; each prints its figures.")
    benches = p.add_subparsers(dest="bench", required=True, metavar="BENCH")
    for name, module in BENCHES.items():
        first_line = (module.__doc__ or name).strip().splitlines()[0]
        bp = benches.add_parser(name, help=first_line, description=first_line)
        module.add_arguments(bp)
        bp.set_defaults(run=module.run)
