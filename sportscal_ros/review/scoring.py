"""Per-frame outcomes and the run's figures, from a :class:`~.recording.Recording` (pure).

Everything is measured from what arrived: latency is a frame's arrival at the receiver to the
arrival of its ``calibration_status`` (every processed frame) or its ``camera_pose`` (trusted
frames), on the receiver's clock; a rate is (messages - 1) / (last - first arrival) of that
stream. A frame with no ``calibration_status`` is labelled with where it was lost, as far as
the recording shows it (:func:`drop_cause`). A bag played several times gives counts over all
passes and per-frame rows of the last pass.
"""
from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .input_bag import Truth
from .recording import PoseRecord, Recording, StatusRecord

LOST_AT_CALIBRATOR = "not processed: dropped at the calibrator input (newer edge image, or lost)"
LOST_AT_DETECTOR = ("not processed: no edge image (detector busy with an earlier frame, lost, "
                    "or skipped)")
LOST_BEFORE_NODES = "not processed: never arrived (no image, no edge image)"
NO_STATUS = "not processed: no status (edges not recorded: detector or calibrator)"
NOT_RECORDED = "not processed: frame not in the recording"


@dataclass(frozen=True)
class FrameOutcome:
    """What happened to one frame (its last pass)."""

    index: int
    stamp_ns: int
    image_s: float | None
    """Arrival of the frame at the receiver (s), None when it never arrived."""
    edges_s: float | None
    status: StatusRecord | None
    pose: PoseRecord | None
    cause: str
    """"trusted", "refused: <reason>" or a ``not processed: ...`` cause."""

    @property
    def processed(self) -> bool:
        return self.status is not None

    @property
    def trusted(self) -> bool:
        return self.pose is not None


def drop_cause(image_seen: bool, edges_seen: bool, edges_watched: bool) -> str:
    """Where a frame without ``calibration_status`` was lost."""
    if edges_seen:
        return LOST_AT_CALIBRATOR
    if not edges_watched:
        return NO_STATUS if image_seen else NOT_RECORDED
    return LOST_AT_DETECTOR if image_seen else LOST_BEFORE_NODES


def _last(events) -> dict:
    out = {}
    for stamp, value in events:
        out[stamp] = value
    return out


def outcomes(stamps: Sequence[int], rec: Recording) -> list[FrameOutcome]:
    """One :class:`FrameOutcome` per frame stamp of the bag, in bag order."""
    images = _last((s, a) for a, s in rec.images)
    edges = _last((s, a) for a, s in rec.edges or [])
    statuses = _last((s.stamp_ns, s) for s in rec.statuses)
    poses = _last((p.stamp_ns, p) for p in rec.poses)
    out = []
    for i, stamp in enumerate(stamps):
        st, pose = statuses.get(stamp), poses.get(stamp)
        if pose is not None:
            cause = "trusted"
        elif st is not None:
            cause = f"refused: {st.values.get('reason') or 'no reason given'}"
        else:
            cause = drop_cause(stamp in images, stamp in edges, rec.edges is not None)
        out.append(FrameOutcome(i, stamp, images.get(stamp), edges.get(stamp), st, pose, cause))
    return out


def rate_hz(arrivals: Sequence[float]) -> float | None:
    """(n - 1) / (last - first) of arrival times (s); None for fewer than two."""
    if len(arrivals) < 2:
        return None
    span = max(arrivals) - min(arrivals)
    return (len(arrivals) - 1) / span if span > 0 else None


def _percentiles(values: Sequence[float]) -> dict:
    if not len(values):
        return {"p50": None, "p95": None, "mean": None, "n": 0}
    a = np.asarray(values, dtype=np.float64)
    return {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)),
            "mean": float(a.mean()), "n": int(a.size)}


def frame_rows(frames: Sequence[FrameOutcome], truth: dict[int, Truth],
               field_rect: tuple[float, float, float, float]) -> list[dict]:
    """The rows of ``frames.csv`` (strings; empty where not applicable)."""
    from sportscal_core.metrics import iou_part

    def f(v, spec):
        return "" if v is None else f"{v:{spec}}"

    rows = []
    for fr in frames:
        st, pose, gt = fr.status, fr.pose, truth.get(fr.stamp_ns)
        latency = None if st is None or fr.image_s is None else 1e3 * (st.arrival_s - fr.image_s)
        row = {"stamp": f"{fr.stamp_ns // 1_000_000_000}.{fr.stamp_ns % 1_000_000_000:09d}",
               "frame": fr.index, "processed": int(fr.processed), "calibrated": int(fr.trusted),
               "state": st.values.get("state", "") if st else "",
               # the calibrator's refusal reason, or where an unprocessed frame was lost
               "reason": "" if fr.trusted else
               (st.values.get("reason", "") if st else fr.cause),
               "confidence": f(st.number("confidence") if st else None, ".4f"),
               "pan_deg": f(np.degrees(pose.pan_rad) if pose else None, ".4f"),
               "tilt_deg": f(np.degrees(pose.tilt_rad) if pose else None, ".4f"),
               "focal_px": f(pose.focal_px if pose else None, ".2f"),
               "latency_ms": f(latency, ".1f"),
               "pose_latency_ms": f(None if pose is None or fr.image_s is None
                                    else 1e3 * (pose.arrival_s - fr.image_s), ".1f"),
               "detector_ms": f(None if fr.edges_s is None or fr.image_s is None
                                else 1e3 * (fr.edges_s - fr.image_s), ".1f"),
               # the calibrator's own time on the frame
               "calibrator_ms": f(st.number("timing_ms.total") if st else None, ".1f")}
        if truth:
            row.update(iou_part=f(iou_part(pose.h(), gt.homography, gt.image_size, field_rect)
                                  if pose is not None and gt is not None else None, ".4f"),
                       gt_pan_deg=f(np.degrees(gt.pan_rad) if gt else None, ".4f"),
                       gt_tilt_deg=f(np.degrees(gt.tilt_rad) if gt else None, ".4f"),
                       gt_focal_px=f(gt.focal_px if gt else None, ".2f"))
        rows.append(row)
    return rows


def _floats(rows: list[dict], key: str) -> list[float]:
    return [float(r[key]) for r in rows if r.get(key, "") != ""]


def summarise(stamps: Sequence[int], rec: Recording, rows: list[dict],
              truth: dict[int, Truth]) -> dict:
    """The run's figures (see the module docstring) from the recording and its rows."""
    in_bag = set(stamps)
    images = [a for a, s in rec.images if s in in_bag]
    statuses = [s for s in rec.statuses if s.stamp_ns in in_bag]
    poses = [p for p in rec.poses if p.stamp_ns in in_bag]
    frame_stamps = Counter(s for _, s in rec.images if s in in_bag)
    passes = max([1] + list(frame_stamps.values()))
    n = passes * len(stamps)
    processed, trusted = len(statuses), len(poses)
    summary = {
        "frames": n, "passes": passes, "processed": processed, "calibrated": trusted,
        "processed_share": processed / n if n else 0.0,
        "calibrated_share": trusted / n if n else 0.0,
        "calibrated_share_of_processed": trusted / processed if processed else 0.0,
        "states": dict(Counter(s.values.get("state", "?") for s in statuses)),
        "not_calibrated_reasons": dict(Counter(s.values.get("reason") or "?"
                                               for s in statuses if not s.trusted)),
        "not_processed_causes": dict(Counter(r["reason"] for r in rows if not r["processed"])),
        "latency_ms": _percentiles(_floats(rows, "latency_ms")),
        "pose_latency_ms": _percentiles(_floats(rows, "pose_latency_ms")),
        "detector_ms": _percentiles(_floats(rows, "detector_ms")),
        "calibrator_ms": _percentiles(_floats(rows, "calibrator_ms")),
        "rates_hz": {"input": rate_hz(images),
                     "edges": rate_hz([a for a, s in rec.edges or [] if s in in_bag]),
                     "processed": rate_hz([s.arrival_s for s in statuses]),
                     "poses": rate_hz([p.arrival_s for p in poses])},
        "received": {"images": len(images),
                     "edge_images": None if rec.edges is None else len(rec.edges),
                     "statuses": processed, "poses": trusted},
        "node_diagnostics": rec.diagnostics,
        "errors": list(rec.errors),
    }
    ious = _floats(rows, "iou_part")
    summary["ground_truth"] = bool(truth)
    if truth:
        a = np.asarray(ious)
        summary.update({
            "iou_part_mean": float(a.mean()) if a.size else None,
            "iou_part_median": float(np.median(a)) if a.size else None,
            "iou_part_min": float(a.min()) if a.size else None,
            "iou_part_share_ge_0.9": float(np.mean(a >= 0.9)) if a.size else None})
    return summary


def score(stamps: Sequence[int], rec: Recording, truth: dict[int, Truth],
          field_rect: tuple[float, float, float, float]) -> tuple[list[FrameOutcome],
                                                                  list[dict], dict]:
    """Outcomes, ``frames.csv`` rows and the summary of a run."""
    frames = outcomes(stamps, rec)
    rows = frame_rows(frames, truth, field_rect)
    return frames, rows, summarise(stamps, rec, rows, truth)
