"""The ``sportscal`` command: one sub-module per subcommand, each with ``add_parser``/``run``.

Bad user input (missing files, malformed JSON, unknown names) raises ValueError or OSError in
the subcommand and is reported here as one line with exit status 2, never a traceback.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import (bench, build_db, calibrate, demo, detect, fit_pca, footage, render,
               train_detector, train_features)

COMMANDS = (render, detect, calibrate, bench, footage, demo, train_features, train_detector,
            fit_pca, build_db)
"""Subcommand modules, in --help order."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="sportscal", description="Sports broadcast camera calibration from field markings.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except (ValueError, OSError) as exc:
        print(f"sportscal {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"sportscal {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
