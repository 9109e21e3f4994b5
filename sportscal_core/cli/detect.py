"""``sportscal detect``: field-marking edge images (and surface masks) of RGB frames."""
from __future__ import annotations

import argparse
import glob
from pathlib import Path

from ..detect import available_detectors, load_detector
from .inputs import read_image, write_image

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("detect", help="find field markings in frames (edge images)",
                       description="Detect the field markings of RGB frames and write them as "
                                   "edge images (white markings on black, same size as the "
                                   "frame): <stem>_edges.png, and <stem>_surface.png with "
                                   "--masks.")
    p.add_argument("images", nargs="+", metavar="IMAGE",
                   help="frames: files, folders (their images, sorted) or glob patterns")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--detector", default="classical",
                   help="marking detector (default: classical; known: "
                        f"{', '.join(available_detectors())})")
    p.add_argument("--masks", action="store_true",
                   help="also write the playing-surface mask, <stem>_surface.png")
    p.set_defaults(run=run)


def expand_images(specs: list[str]) -> list[Path]:
    """Files, folders (image files inside, sorted) and glob patterns -> image paths, in order,
    without duplicates. Raises FileNotFoundError naming a spec that matches nothing."""
    out: list[Path] = []
    for spec in specs:
        path = Path(spec)
        if path.is_dir():
            found = sorted(q for q in path.iterdir()
                           if q.is_file() and q.suffix.lower() in IMAGE_SUFFIXES)
            if not found:
                raise FileNotFoundError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in folder {spec}")
        elif path.is_file():
            found = [path]
        elif glob.has_magic(spec):
            found = sorted(Path(q) for q in glob.glob(spec) if Path(q).is_file())
            if not found:
                raise FileNotFoundError(f"no files match {spec}")
        else:
            raise FileNotFoundError(f"no such image: {spec}")
        out.extend(found)
    seen: set[Path] = set()
    unique = []
    for q in out:
        key = q.resolve()
        if key not in seen:
            seen.add(key)
            unique.append(q)
    return unique


def run(args: argparse.Namespace) -> int:
    detector = load_detector(args.detector)
    images = expand_images(args.images)
    stems = [q.stem for q in images]
    dup = {s for s in stems if stems.count(s) > 1}
    if dup:
        raise ValueError(f"several inputs share the name stem {sorted(dup)[0]!r}; their outputs "
                         "would overwrite each other (process them into separate --out folders)")
    out = Path(args.out)
    for q in images:
        frame = read_image(str(q))
        try:
            det = detector.detect(frame)
        except ValueError as exc:
            raise ValueError(f"{q}: {exc}") from None
        write_image(str(out / f"{q.stem}_edges.png"), det.edges)
        if args.masks:
            write_image(str(out / f"{q.stem}_surface.png"), det.surface)
        h, w = det.edges.shape
        stages = " ".join(f"{k}={v:.1f}" for k, v in det.timing_ms.items() if k != "total")
        print(f"{q}: {w}x{h} {args.detector} {det.timing_ms['total']:.1f} ms ({stages}) "
              f"-> {out / (q.stem + '_edges.png')}", flush=True)
    return 0
