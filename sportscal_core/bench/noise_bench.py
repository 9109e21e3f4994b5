"""Noise levels against what they were measured from: statistics of real detections
(``noise_measured.json``) beside the same statistics of each level's edge images.

``--measure`` first measures again and rewrites the file: the product's detectors on every
labelled dev still of the real-footage set (held-out stills are never read) and on the two
WorldCup frames, each against its ground-truth homography (``edge_statistics``). Without it the
stored file is used. Then every level draws edge images of the stored homographies and its
headline statistics are printed with the measured ones and the tolerance each must meet for
``real``.
"""
from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

import numpy as np

from ..fields import load_template
from ..footage import footage_dir, load_manifest
from ..footage.frames import frame_paths, read_frames
from ..metrics import load_worldcup_homographies
from .edge_statistics import measure_edges, summarise
from .noise import LEVELS, MEASURED, MEASURED_DETECTOR, EdgeNoiseModel
from .worldcup import DEFAULT_DATA

SOURCE = "eagle_premier_league"
"""The labelled real-footage source measured (its dev part)."""
WORLDCUP_FRAMES = (16, 17)
"""WorldCup training frames whose images are in ``images/train_val_<n>.jpg``."""
TOLERANCES: dict[str, tuple[str, float]] = {
    "run_missing_mean": ("abs", 0.05),
    "run_missing_median": ("abs", 0.05),
    "gap_length_median_px": ("rel", 0.35),
    "gaps_per_1000px": ("rel", 0.5),
    "width_median_px": ("abs", 1.0),
    "offset_residual_std_px": ("rel", 0.35),
    "clutter_per_frame_mean": ("rel", 0.35),
    "clutter_on_surface_share": ("abs", 0.15),
    "clutter_length_median_px": ("rel", 0.35),
    "clutter_thickness_median_px": ("rel", 0.35),
    "clutter_stroke_px_median": ("abs", 1.0),
    "clutter_path_ratio_median": ("rel", 0.35),
}
"""How close the ``real`` level's statistics must come to the measured ones: ``abs`` difference
or ``rel``ative difference (of the measured value) at most the number."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--measure", action="store_true",
                   help=f"measure real detections again and rewrite {MEASURED.name}")
    p.add_argument("--detectors", nargs="+", default=["classical", "network"],
                   help="detectors measured (default classical network)")
    p.add_argument("--worldcup", default=str(DEFAULT_DATA),
                   help="WorldCup 2014 folder with images/ and train_val_homographies.json")
    p.add_argument("--file", default=str(MEASURED), help="statistics file to write or read")
    p.add_argument("--every", type=int, default=1,
                   help="use every k-th stored homography when checking the levels")
    p.add_argument("--seed", type=int, default=0)


def labelled_frames(worldcup: Path) -> list:
    """(name, index in its source, BGR image, H_field_to_image) of the dev stills with labels
    and the WorldCup frames. Held-out stills (``Source.frame_split``) are skipped unread."""
    source = {s.id: s for s in load_manifest()}[SOURCE]
    folder = footage_dir() / source.id
    out = []
    for i, path in enumerate(frame_paths(folder)):
        if source.frame_split(i) != "dev":
            continue
        for fr in read_frames(path, labels_dir=folder / "labels"):
            if fr.truth is not None:
                out.append((f"{source.id}/{fr.name}", i, fr.image, fr.truth))
    truth = load_worldcup_homographies(worldcup / "train_val_homographies.json")
    for k in WORLDCUP_FRAMES:
        for fr in read_frames(worldcup / "images" / f"train_val_{k}.jpg"):
            out.append((f"worldcup2014/train_val_{k}.jpg", k, fr.image, truth[k]))
    return out


def _commit(*paths: str) -> str:
    """The last commit that changed ``paths`` (repository-relative), or HEAD without paths."""
    res = subprocess.run(["git", "log", "-1", "--format=%H", "--", *paths],
                         cwd=Path(__file__).parents[2], capture_output=True, text=True, check=False)
    return res.stdout.strip() or "unknown"


def measure(detectors: list[str], worldcup: Path) -> dict:
    """The content of ``noise_measured.json``: per detector the pooled statistics, and the
    measured frames' names, sizes and true homographies."""
    from ..detect import load_detector

    template = load_template("soccer")
    frames = labelled_frames(worldcup)
    doc = {"command": "sportscal bench noise --measure", "code_commit": _commit(),
           "detector_commit": _commit("sportscal_core/detect", "sportscal_core/models"),
           "frames": [{"name": n, "index": i, "size": [int(im.shape[1]), int(im.shape[0])],
                       "h_field_to_image": np.round(h / h[2, 2], 9).tolist()}
                      for n, i, im, h in frames],
           "detectors": {}}
    for name in detectors:
        det = load_detector(name)
        stats = [measure_edges(det.detect(im).edges, h, template) for _, _, im, h in frames]
        doc["detectors"][name] = summarise(stats)
    return doc


def format_json(obj: object, depth: int = 0) -> str:
    """JSON with objects (and lists of objects) opened up to three levels deep, one line per
    member, and every list of numbers on one line (short, readable diffs)."""
    pad = " " * (depth + 1)
    if depth < 3 and isinstance(obj, dict) and obj:
        items = (f"{pad}{json.dumps(k)}: {format_json(v, depth + 1)}" for k, v in obj.items())
        return "{\n" + ",\n".join(items) + "\n" + " " * depth + "}"
    if depth < 3 and isinstance(obj, list) and obj and isinstance(obj[0], dict):
        return "[\n" + ",\n".join(pad + json.dumps(v) for v in obj) + "\n" + " " * depth + "]"
    return json.dumps(obj)


def level_statistics(model: EdgeNoiseModel, doc: dict, seed: int, every: int = 1) -> dict:
    """Statistics (``edge_statistics.summarise``) of ``model``'s edge images of the stored
    homographies, frame k drawn with seed (seed, k)."""
    template = load_template("soccer")
    stats = []
    for k, fr in enumerate(doc["frames"][::every]):
        h = np.asarray(fr["h_field_to_image"], np.float64)
        size = tuple(fr["size"])
        edges = model.render(h, template, size, np.random.default_rng((seed, k)))
        stats.append(measure_edges(edges, h, template))
    return summarise(stats)


def within(key: str, measured: float, drawn: float) -> bool:
    """Whether ``drawn`` meets ``TOLERANCES[key]`` about ``measured``."""
    kind, tol = TOLERANCES[key]
    bound = tol if kind == "abs" else tol * abs(measured)
    return abs(drawn - measured) <= bound


def run(args: argparse.Namespace) -> int:
    path = Path(args.file)
    if args.measure:
        doc = measure(args.detectors, Path(args.worldcup))
        path.write_text(format_json(doc) + "\n", encoding="utf-8")
        print(f"wrote {path} ({len(doc['frames'])} frames)")
    doc = json.loads(path.read_text(encoding="utf-8"))
    print(f"measured: {len(doc['frames'])} labelled frames (dev stills of {SOURCE} and "
          f"WorldCup {', '.join(map(str, WORLDCUP_FRAMES))}), detectors at "
          f"{doc['detector_commit'][:10]}, code {doc['code_commit'][:10]}; "
          f"levels from the {MEASURED_DETECTOR} detector; lengths px at 1280 wide")
    levels = {name: level_statistics(EdgeNoiseModel(lv, doc), doc, args.seed, args.every)
              ["headline"] for name, lv in LEVELS.items()}
    names = list(doc["detectors"])
    print(f"{'statistic':>28} " + " ".join(f"{n:>10}" for n in names)
          + " " + " ".join(f"{n:>8}" for n in levels) + "  real within")
    ref = doc["detectors"][MEASURED_DETECTOR]["headline"]
    failed = 0
    for key in ref:
        row = " ".join(f"{doc['detectors'][n]['headline'][key]:10.3f}" for n in names)
        drawn = " ".join(f"{levels[n][key]:8.3f}" for n in levels)
        mark = ""
        if key in TOLERANCES:
            ok = within(key, ref[key], levels["real"][key])
            failed += not ok
            kind, tol = TOLERANCES[key]
            mark = f"  {'ok ' if ok else 'NO '} {tol:g}{' rel' if kind == 'rel' else ''}"
        print(f"{key:>28} {row} {drawn}{mark}")
    print(f"real level: {len(TOLERANCES) - failed} of {len(TOLERANCES)} statistics within "
          f"tolerance")
    return 0
