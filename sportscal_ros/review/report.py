"""A run's figures on disk (``frames.csv``, ``summary.json``) and as printed lines."""
from __future__ import annotations

import csv
import json
from collections.abc import Callable
from pathlib import Path


def write_tables(out: Path, rows: list[dict], summary: dict) -> list[Path]:
    """``frames.csv`` (one row per frame) and ``summary.json`` in ``out``; their paths."""
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "summary.json"]
    written[0].write_text(json.dumps(summary, indent=2))
    if rows:
        with open(out / "frames.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        written.insert(0, out / "frames.csv")
    return written


def _fmt(v, spec: str = ".1f", unit: str = "") -> str:
    return "n/a" if v is None else f"{v:{spec}}{unit}"


def _counts(d: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(d.items(), key=lambda kv: -kv[1]))


def summary_lines(s: dict) -> list[str]:
    """The summary as lines for a terminal."""
    n = s["frames"]
    lines = [f"frames {n}" + (f" ({s['passes']} passes)" if s.get("passes", 1) > 1 else "")
             + f", processed by the calibrator {s['processed']} "
             f"({100 * s['processed_share']:.1f} %), calibrated {s['calibrated']}: "
             f"{100 * s['calibrated_share']:.1f} % of frames "
             f"({100 * s['calibrated_share_of_processed']:.1f} % of processed)"]
    if s["states"]:
        lines.append("states: " + _counts(s["states"]))
    if s["not_calibrated_reasons"]:
        lines.append("refused: " + _counts(s["not_calibrated_reasons"]))
    if s["not_processed_causes"]:
        lines.append(_counts(s["not_processed_causes"]))
    if s.get("ground_truth"):
        lines.append(f"IoU_part vs ground truth (calibrated frames): mean "
                     f"{_fmt(s['iou_part_mean'], '.4f')}, median "
                     f"{_fmt(s['iou_part_median'], '.4f')}, min {_fmt(s['iou_part_min'], '.4f')}")
    else:
        lines.append("no ground truth in the bag: not scored")
    lat, pose, r = s["latency_ms"], s["pose_latency_ms"], s["rates_hz"]
    lines.append(f"latency image -> status: p50 {_fmt(lat['p50'], '.0f', ' ms')}, p95 "
                 f"{_fmt(lat['p95'], '.0f', ' ms')}; image -> pose: p50 "
                 f"{_fmt(pose['p50'], '.0f', ' ms')}, p95 {_fmt(pose['p95'], '.0f', ' ms')}")
    lines.append(f"rates (from arrival times): input {_fmt(r['input'], '.1f', ' Hz')}, edges "
                 f"{_fmt(r['edges'], '.1f', ' Hz')}, processed {_fmt(r['processed'], '.1f', ' Hz')}"
                 f", poses {_fmt(r['poses'], '.1f', ' Hz')}")
    det, cal = s["detector_ms"], s["calibrator_ms"]
    lines.append(f"per frame: detector (image -> edges) p50 {_fmt(det['p50'], '.0f', ' ms')}, "
                 f"p95 {_fmt(det['p95'], '.0f', ' ms')}; calibrator p50 "
                 f"{_fmt(cal['p50'], '.0f', ' ms')}, p95 {_fmt(cal['p95'], '.0f', ' ms')}")
    lines += _node_lines(s.get("node_diagnostics", {}))
    for name, m in s.get("rss_mb", {}).items():
        growth = f", growth after the first pass {m['growth_after_first_pass']:+.1f} MB" \
            if s.get("passes", 1) > 1 else ""
        lines.append(f"RSS {name}: after the first pass {m['after_first_pass']:.0f} MB, end "
                     f"{m['end']:.0f} MB, max {m['max']:.0f} MB{growth} ({m['samples']} "
                     f"samples)")
    for err in s.get("errors", []):
        lines.append(f"error while receiving: {err}")
    return lines


def _node_lines(diagnostics: dict[str, dict[str, str]]) -> list[str]:
    """The nodes' own counters and latency (their last ``/diagnostics``)."""
    lines = []
    for name, v in sorted(diagnostics.items()):
        if not name.startswith("sportscal: "):
            continue
        skips = {k.removeprefix("skipped."): n for k, n in v.items()
                 if k.startswith("skipped.")}
        out = f", published {v['published']}" if "published" in v else ""
        lines.append(f"{name.removeprefix('sportscal: ')}: received {v.get('received', '?')}"
                     f"{out}, skipped {v.get('skipped', '?')}"
                     + (f" ({_counts(skips)})" if skips else "")
                     + f"; own latency p50 {v.get('latency_ms_p50', '?')} ms, p95 "
                     f"{v.get('latency_ms_p95', '?')} ms (last 10 s)")
    return lines


def print_summary(s: dict, log: Callable[[str], None]) -> None:
    for line in summary_lines(s):
        log(line)
