"""``sportscal demo``: calibrate the bundled WorldCup frame from its pixels (no ROS needed)."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..calibrator_setup import CalibratorSetup
from ..metrics import WORLDCUP_FIELD_RECT, iou_part, iou_whole
from ..overlay import draw_overlay
from ..results import estimate_to_json
from .inputs import parse_homography, read_image, write_image

SAMPLE = Path(__file__).resolve().parents[1] / "data" / "worldcup_train_val_16.json"


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="calibrate the bundled WorldCup frame",
                       description="Detect the markings of the bundled WorldCup 2014 frame, "
                                   "calibrate it, draw the estimate and score it against the "
                                   "frame's ground truth.")
    p.add_argument("--output", default="results/demo", help="result folder")
    p.add_argument("--database", help="database (default: the cached default, built on first "
                                      "use)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    out = Path(args.output)
    image = read_image(str(SAMPLE.with_suffix(".jpg")))
    truth = parse_homography(str(SAMPLE))
    cal = CalibratorSetup("soccer", database=args.database).loaded()
    est = cal.calibrate_frame(image)
    record = estimate_to_json(str(SAMPLE.with_suffix(".jpg")), "soccer", est)
    out.mkdir(parents=True, exist_ok=True)
    (out / "calibration.json").write_text(json.dumps(record, indent=1) + "\n")
    if est.homography is None:
        print(f"not calibrated: {est.reason}")
        return 1
    write_image(str(out / "overlay.png"), draw_overlay(image, est.homography, cal.template))
    size = (image.shape[1], image.shape[0])
    print(f"ok={est.ok} confidence={est.confidence:.2f} "
          f"pan_deg={record.get('camera', {}).get('pan_deg')} "
          f"tilt_deg={record.get('camera', {}).get('tilt_deg')} "
          f"focal_length_px={record.get('camera', {}).get('focal_length_px')}")
    print(f"against the ground truth: IoU_part {iou_part(est.homography, truth, size, WORLDCUP_FIELD_RECT):.4f}"
          f", IoU_whole {iou_whole(est.homography, truth, WORLDCUP_FIELD_RECT, size):.4f}; "
          f"time {est.timing_ms['total']:.0f} ms")
    print(f"wrote {out / 'overlay.png'} and {out / 'calibration.json'}")
    return 0 if est.ok else 1
