"""``sportscal demo``: the bundled default job (grows with the product)."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..fields import load_template
from ..overlay import draw_overlay
from .inputs import parse_homography, read_image, write_image

SAMPLE = Path(__file__).resolve().parents[1] / "data" / "worldcup_train_val_16.json"


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the bundled default job",
                       description="Draw the soccer template on the bundled WorldCup frame from "
                                   "its ground-truth homography.")
    p.add_argument("--output", default="results/demo", help="result folder")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out = Path(args.output)
    image = read_image(str(SAMPLE.with_suffix(".jpg")))
    h = parse_homography(str(SAMPLE))
    write_image(str(out / "overlay.png"), draw_overlay(image, h, load_template("soccer")))
    print(f"wrote {out / 'overlay.png'}")
    return 0
