"""``ptz.png``: pan, tilt, focal length and confidence over time, drawn with OpenCV.

Raw: each published pose (dots); smoothed: ``sportscal_core.smooth.PtzSmoother`` over them,
confidence-weighted, as a PTZ controller would see it (line). The last panel is the confidence
of every processed frame (green trusted, red refused). Time is the frame stamp (s) from the
first frame.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .scoring import FrameOutcome

WIDTH, PANEL_H, LEFT, RIGHT, TOP, BOTTOM = 1400, 210, 90, 20, 28, 36
RAW_BGR, SMOOTH_BGR, TRUSTED_BGR, REFUSED_BGR = (200, 150, 60), (0, 140, 255), (60, 180, 60), \
    (50, 50, 220)
FONT = cv2.FONT_HERSHEY_SIMPLEX


def series(outcomes: list[FrameOutcome]) -> dict[str, np.ndarray]:
    """Time (s), raw and smoothed pan/tilt (deg) and focal (px) of the trusted frames, and
    time + confidence + trusted flag of every processed frame."""
    from sportscal_core.smooth import PtzSmoother
    if not outcomes:
        return {}
    t0 = outcomes[0].stamp_ns
    smoother = PtzSmoother()
    t, raw, smooth = [], [], []
    for fr in outcomes:
        if fr.pose is None:
            continue
        ts = (fr.stamp_ns - t0) / 1e9
        conf = fr.status.number("confidence") if fr.status else None
        s = smoother.update(ts, fr.pose.pan_rad, fr.pose.tilt_rad, fr.pose.focal_px,
                            1.0 if conf is None else conf)
        t.append(ts)
        raw.append((np.degrees(fr.pose.pan_rad), np.degrees(fr.pose.tilt_rad), fr.pose.focal_px))
        smooth.append((np.degrees(s.pan), np.degrees(s.tilt), s.focal_length))
    processed = [fr for fr in outcomes if fr.status is not None]
    return {"t": np.asarray(t), "raw": np.asarray(raw).reshape(-1, 3),
            "smooth": np.asarray(smooth).reshape(-1, 3),
            "t_conf": np.asarray([(fr.stamp_ns - t0) / 1e9 for fr in processed]),
            "conf": np.asarray([fr.status.number("confidence") or 0.0 for fr in processed]),
            "trusted": np.asarray([fr.trusted for fr in processed], dtype=bool),
            "t_end": (outcomes[-1].stamp_ns - t0) / 1e9}


def _ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    step = (hi - lo) / n
    mag = 10 ** np.floor(np.log10(step)) if step > 0 else 1.0
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= step), default=mag)
    return np.arange(np.ceil(lo / step) * step, hi + 1e-9, step)


class _Panel:
    """One plot area of the figure: data (x, y) -> pixels."""

    def __init__(self, img: np.ndarray, row: int, title: str, x_range, y_range):
        self.img, self.title = img, title
        self.x0, self.x1 = LEFT, WIDTH - RIGHT
        self.y0, self.y1 = row * PANEL_H + TOP, (row + 1) * PANEL_H - BOTTOM
        lo, hi = y_range
        pad = max(1e-6, 0.05 * (hi - lo)) if hi > lo else max(1.0, abs(lo) * 0.05)
        self.xr, self.yr = x_range, (lo - pad, hi + pad)

    def px(self, x, y) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        u = self.x0 + (x - self.xr[0]) / max(1e-9, self.xr[1] - self.xr[0]) * (self.x1 - self.x0)
        v = self.y1 - (y - self.yr[0]) / (self.yr[1] - self.yr[0]) * (self.y1 - self.y0)
        return np.stack([u, v], axis=-1).round().astype(np.int32)

    def axes(self, y_format: str) -> None:
        img = self.img
        cv2.rectangle(img, (self.x0, self.y0), (self.x1, self.y1), (90, 90, 90), 1)
        cv2.putText(img, self.title, (self.x0, self.y0 - 8), FONT, 0.5, (20, 20, 20), 1,
                    cv2.LINE_AA)
        for y in _ticks(*self.yr, n=6):
            _, v = self.px(self.xr[0], y)
            cv2.line(img, (self.x0, v), (self.x1, v), (225, 225, 225), 1)
            cv2.putText(img, f"{y + 0.0:{y_format}}", (6, v + 4), FONT, 0.4, (60, 60, 60), 1,
                        cv2.LINE_AA)
        for x in _ticks(*self.xr, n=10):
            u, _ = self.px(x, self.yr[0])
            cv2.line(img, (u, self.y1), (u, self.y1 + 4), (90, 90, 90), 1)
            cv2.putText(img, f"{x:g}", (u - 10, self.y1 + 16), FONT, 0.4, (60, 60, 60), 1,
                        cv2.LINE_AA)

    def dots(self, x, y, color, r: int = 2) -> None:
        for u, v in self.px(x, y):
            cv2.circle(self.img, (int(u), int(v)), r, color, -1, cv2.LINE_AA)

    def line(self, x, y, color, t_gap: float = 0.5) -> None:
        if len(x) < 2:
            return
        pts = self.px(x, y)
        breaks = np.flatnonzero(np.diff(np.asarray(x)) > t_gap) + 1
        for seg in np.split(pts, breaks):
            if len(seg) > 1:
                cv2.polylines(self.img, [seg.reshape(-1, 1, 2)], False, color, 2, cv2.LINE_AA)


def render_ptz_plot(outcomes: list[FrameOutcome], path: Path) -> Path | None:
    """Draw the figure into ``path`` (PNG); None when no frame was processed."""
    s = series(outcomes)
    if not s or not len(s["t_conf"]):
        return None
    img = np.full((4 * PANEL_H, WIDTH, 3), 255, np.uint8)
    x_range = (0.0, max(1e-3, s["t_end"]))
    names = (("pan (deg)", ".1f"), ("tilt (deg)", ".1f"), ("focal length (px)", ".0f"))
    for k, (title, fmt) in enumerate(names):
        values = np.concatenate([s["raw"][:, k], s["smooth"][:, k]])
        y_range = (float(values.min()), float(values.max())) if values.size else (0.0, 1.0)
        p = _Panel(img, k, f"{title}: raw (dots), smoothed (line)", x_range, y_range)
        p.axes(fmt)
        p.dots(s["t"], s["raw"][:, k], RAW_BGR)
        p.line(s["t"], s["smooth"][:, k], SMOOTH_BGR)
    p = _Panel(img, 3, "confidence of each processed frame (green trusted, red refused); "
                       "time (s)", x_range, (0.0, 1.0))
    p.axes(".1f")
    p.dots(s["t_conf"][s["trusted"]], s["conf"][s["trusted"]], TRUSTED_BGR)
    p.dots(s["t_conf"][~s["trusted"]], s["conf"][~s["trusted"]], REFUSED_BGR)
    cv2.imwrite(str(path), img)
    return path
