"""``overlay.mp4`` and ``contact_sheet.jpg`` of a run, drawn after it from the recorded outputs.

Each frame gets the field template drawn under its published pose (red); a frame without a
pose gets an amber banner with its refusal reason or where it was lost; every frame gets a status
line (frame, time, state, confidence, pan/tilt/focal, trusted share so far). Frames are
decoded and drawn at half size by default (``half``: JPEGs decode several times faster), on a
few threads.
"""
from __future__ import annotations

import os
from collections import deque
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np

from .input_bag import ImageTopic, decode_frame
from .scoring import FrameOutcome

POSE_BGR = (40, 40, 255)
REFUSED_BGR = (0, 190, 255)
SHEET_TILES, SHEET_COLUMNS, TILE_WIDTH = 12, 4, 400
FONT = cv2.FONT_HERSHEY_SIMPLEX


def draw_pose(frame: np.ndarray, h_sent: np.ndarray, sent_size: tuple[int, int],
              template, color_bgr: tuple[int, int, int] = POSE_BGR) -> np.ndarray:
    """``frame`` (drawn in place) with the template under ``h_sent`` (H_field_to_image of the
    frame as the nodes got it, ``sent_size`` (w, h) px), scaled to this frame's size."""
    from sportscal_core.engine import render_edges
    h, w = frame.shape[:2]
    scale = np.diag([w / sent_size[0], h / sent_size[1], 1.0])
    alpha = render_edges(scale @ h_sent, template, (w, h), line_width_px=2.0)
    lit = alpha > 0
    a = alpha[lit].astype(np.float32)[:, None] / 255.0
    frame[lit] = (frame[lit] * (1.0 - a) + np.float32(color_bgr) * a).astype(np.uint8)
    return frame


def truth_strip(messages: Iterable[tuple[int, bytes]], topic: ImageTopic,
                outcomes: list[FrameOutcome], truth: dict, template, path: Path,
                count: int = 4, width: int = 640) -> Path | None:
    """Up to ``count`` trusted frames side by side, estimate red over ground truth green, with
    their IoU_part; None when no frame was trusted."""
    from sportscal_core.metrics import iou_part
    good = [fr for fr in outcomes if fr.trusted and fr.stamp_ns in truth]
    if not good:
        return None
    picks = {good[int(i)].stamp_ns: good[int(i)]
             for i in np.linspace(0, len(good) - 1, min(count, len(good)))}
    rect = (0.0, 0.0, float(template.length), float(template.width))
    tiles = []
    for stamp, raw in messages:
        fr = picks.get(stamp)
        frame = decode_frame(raw, topic) if fr is not None else None
        if frame is None:
            continue
        gt, size = truth[stamp], (frame.shape[1], frame.shape[0])
        draw_pose(frame, gt.homography, gt.image_size, template, (0, 255, 0))
        draw_pose(frame, fr.pose.h(), size, template)
        frame = cv2.resize(frame, (width, round(frame.shape[0] * width / frame.shape[1])),
                           interpolation=cv2.INTER_AREA)
        iou = iou_part(fr.pose.h(), gt.homography, gt.image_size, rect)
        conf = fr.status.number("confidence") if fr.status else None
        _text(frame, f"frame {fr.index}  IoU {iou:.3f}  conf {conf or 0:.2f}", (10, 25), 0.6,
              (255, 255, 255))
        tiles.append(frame)
    cv2.imwrite(str(path), np.hstack(tiles), [cv2.IMWRITE_JPEG_QUALITY, 90])
    return path


def _text(img: np.ndarray, text: str, org: tuple[int, int], scale: float, color) -> None:
    cv2.putText(img, text, org, FONT, scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(img, text, org, FONT, scale, color, 1, cv2.LINE_AA)


def status_line(fr: FrameOutcome, t_s: float, trusted_so_far: int) -> str:
    st, pose = fr.status, fr.pose
    parts = [f"#{fr.index}", f"{t_s:7.2f} s"]
    if st is not None:
        parts.append(st.values.get("state", "?"))
        conf = st.number("confidence")
        parts.append(f"conf {conf:.2f}" if conf is not None else "conf ?")
    if pose is not None:
        parts.append(f"pan {np.degrees(pose.pan_rad):+.1f} tilt {np.degrees(pose.tilt_rad):+.1f}"
                     f" f {pose.focal_px:.0f}px")
    parts.append(f"trusted {100 * trusted_so_far / (fr.index + 1):.0f} %")
    return "  ".join(parts)


def annotate(frame: np.ndarray, fr: FrameOutcome, t_s: float, trusted_so_far: int,
             template) -> np.ndarray:
    """One frame of the review video (``frame`` is drawn on in place)."""
    h, w = frame.shape[:2]
    scale = max(0.35, w / 1600)
    if fr.pose is not None and fr.status is not None:
        sent = (int(fr.status.number("width") or w), int(fr.status.number("height") or h))
        draw_pose(frame, fr.pose.h(), sent, template)
    else:
        cv2.rectangle(frame, (0, 0), (w, int(34 * scale / 0.4)), (0, 0, 0), -1)
        _text(frame, fr.cause[:100], (8, int(24 * scale / 0.4)), scale, REFUSED_BGR)
    _text(frame, status_line(fr, t_s, trusted_so_far), (8, h - 10), scale, (255, 255, 255))
    return frame


def frame_rate(stamps: list[int]) -> float:
    """Frames per second of the stamps (median gap), 25 when unknown."""
    gaps = np.diff(np.asarray(stamps, dtype=np.int64))
    gaps = gaps[gaps > 0]
    return float(1e9 / np.median(gaps)) if gaps.size else 25.0


def render_review(messages: Iterable[tuple[int, bytes]], topic: ImageTopic,
                  outcomes: list[FrameOutcome], template, out: Path, half: bool = True,
                  workers: int | None = None) -> dict:
    """Write ``out/overlay.mp4`` and ``out/contact_sheet.jpg`` from a bag's serialized camera
    frames (stamp, bytes) and the outcome of each frame; returns what was written. Frames are
    decoded and drawn on ``workers`` threads (OpenCV releases the GIL), written in order."""
    by_stamp = {fr.stamp_ns: fr for fr in outcomes}
    stamps = [fr.stamp_ns for fr in outcomes]
    trusted_so_far = np.cumsum([fr.trusted for fr in outcomes])
    fps = frame_rate(stamps)
    picks = set(np.linspace(0, len(outcomes) - 1, min(SHEET_TILES, len(outcomes)))
                .round().astype(int).tolist()) if outcomes else set()
    t0 = stamps[0] if stamps else 0
    workers = workers or min(4, os.cpu_count() or 1)

    def draw(stamp: int, raw: bytes):
        fr = by_stamp[stamp]
        frame = decode_frame(raw, topic, half)
        if frame is None:
            return fr, None
        return fr, annotate(frame, fr, (stamp - t0) / 1e9, int(trusted_so_far[fr.index]),
                            template)

    tiles: dict[int, np.ndarray] = {}
    writer, size, written = None, None, 0
    path = out / "overlay.mp4"
    pending: deque = deque()
    with ThreadPoolExecutor(workers) as pool:
        def write(fr: FrameOutcome, img: np.ndarray | None) -> None:
            nonlocal writer, size, written
            if img is None:
                return
            if writer is None:
                size = (img.shape[1], img.shape[0])
                writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
                if not writer.isOpened():
                    raise OSError(f"OpenCV cannot write {path} (mp4v)")
            if (img.shape[1], img.shape[0]) != size:
                img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
            writer.write(img)
            written += 1
            if fr.index in picks:
                th = round(img.shape[0] * TILE_WIDTH / img.shape[1])
                tiles[fr.index] = cv2.resize(img, (TILE_WIDTH, th), interpolation=cv2.INTER_AREA)

        try:
            for stamp, raw in messages:
                if stamp not in by_stamp:
                    continue
                pending.append(pool.submit(draw, stamp, raw))
                if len(pending) > 2 * workers:
                    write(*pending.popleft().result())
            while pending:
                write(*pending.popleft().result())
        finally:
            if writer is not None:
                writer.release()
    result = {"overlay_video": str(path) if written else None, "video_frames": written,
              "video_fps": fps, "contact_sheet": None}
    if tiles:
        sheet = contact_sheet([tiles[i] for i in sorted(tiles)])
        cv2.imwrite(str(out / "contact_sheet.jpg"), sheet, [cv2.IMWRITE_JPEG_QUALITY, 88])
        result["contact_sheet"] = str(out / "contact_sheet.jpg")
    return result


def contact_sheet(tiles: list[np.ndarray], columns: int = SHEET_COLUMNS) -> np.ndarray:
    """Equal-size tiles in rows of ``columns`` (the last row padded black)."""
    th, tw = tiles[0].shape[:2]
    rows = -(-len(tiles) // columns)
    sheet = np.zeros((rows * th, columns * tw, 3), np.uint8)
    for k, tile in enumerate(tiles):
        r, c = divmod(k, columns)
        sheet[r * th:(r + 1) * th, c * tw:(c + 1) * tw] = tile
    return sheet
