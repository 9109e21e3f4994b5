"""``sportscal-bag review BAG -o DIR``: the review of a recorded match, without the nodes.

Reads the camera frames and the recorded node outputs of ``BAG`` (``record-match``), and
writes into ``DIR`` what the main job writes after a run: ``frames.csv``, ``summary.json``
(measured from the recorded receive times), ``overlay.mp4``, ``contact_sheet.jpg`` and
``ptz.png``; scored against ground truth when the bag has it.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

from .input_bag import ImageTopic, bag_image_topic, frame_messages, ground_truth
from .output_bag import recording_from_bag
from .report import print_summary, write_tables
from .scoring import FrameOutcome, score


def render_outputs(bag: Path, topic: ImageTopic, outcomes: list[FrameOutcome], template,
                   out: Path, full_size: bool = False) -> list[str]:
    """overlay.mp4, contact_sheet.jpg and ptz.png of a run into ``out``; the paths written."""
    from .overlay_video import render_review
    from .ptz_plot import render_ptz_plot
    video = render_review(frame_messages(bag, topic), topic, outcomes, template, out,
                          half=not full_size)
    plot = render_ptz_plot(outcomes, out / "ptz.png")
    return [str(p) for p in (video["overlay_video"], video["contact_sheet"], plot) if p]


def recorded_sport(diagnostics: dict[str, dict[str, str]]) -> str | None:
    """The sport the recorded calibrator reported in its ``/diagnostics``."""
    for name, values in diagnostics.items():
        if name.endswith("calibrator") and values.get("sport"):
            return values["sport"]
    return None


def review(bag: str | Path, out: str | Path, image_topic: str | None = None,
           sport: str | None = None, full_size: bool = False, log: Callable = print) -> int:
    """Review a recorded match bag; returns the exit status (1: nothing was processed)."""
    from sportscal_core.fields import load_template
    bag, out = Path(bag), Path(out)
    t0 = time.perf_counter()
    topic = bag_image_topic(bag, image_topic)
    rec = recording_from_bag(bag, topic.name)
    stamps = [stamp for _, stamp in rec.images]  # every camera frame of the bag, in order
    sport = sport or recorded_sport(rec.diagnostics) or "soccer"
    template = load_template(sport)
    truth = ground_truth(bag)
    frames, rows, summary = score(stamps, rec, truth,
                                  (0.0, 0.0, float(template.length), float(template.width)))
    summary.update(bag=str(bag), image_topic=topic.name, sport=sport)
    written = [str(p) for p in write_tables(out, rows, summary)]
    written += render_outputs(bag, topic, frames, template, out, full_size)
    print_summary(summary, lambda s: log(f"review: {s}"))
    log(f"review: {len(stamps)} frames of {bag} ({topic.name}) in "
        f"{time.perf_counter() - t0:.1f} s; wrote {', '.join(written)}")
    return 0 if summary["processed"] else 1


def main_args(args) -> int:
    out = args.output or f"results/review_{Path(args.bag).resolve().name}"
    return review(args.bag, out, args.image_topic, args.sport, args.full_size,
                  log=lambda s: print(s, file=sys.stderr, flush=True))
