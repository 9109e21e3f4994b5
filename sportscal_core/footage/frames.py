"""Read the frames of a clip, a still or a folder of stills, with their labels when present."""
from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2

from .keypoints import homography_from_eagle_label
from .manifest import IMAGE_SUFFIXES, VIDEO_SUFFIXES, SourceFrame, sorted_names

__all__ = ["frame_paths", "is_video", "read_frames"]


def is_video(path: Path) -> bool:
    return path.suffix.lower() in VIDEO_SUFFIXES


def frame_paths(path: Path) -> list[Path]:
    """The clip or still itself, or a folder's clips and stills in natural order."""
    if path.is_dir():
        names = sorted_names([p.name for p in path.iterdir()
                              if p.suffix.lower() in IMAGE_SUFFIXES + VIDEO_SUFFIXES])
        return [path / n for n in names]
    if not path.is_file():
        raise FileNotFoundError(f"no such clip, still or folder: {path}")
    return [path]


def read_frames(path: Path, frame_range: tuple[int, int, int] | None = None,
                labels_dir: Path | None = None) -> Iterator[SourceFrame]:
    """Frames of one clip or still (BGR); a still's truth from ``labels_dir/<stem>.txt``.

    Raises ValueError for a file OpenCV cannot open or decode.
    """
    if is_video(path):
        cap = cv2.VideoCapture(str(path))
        if not cap.isOpened():
            raise ValueError(f"cannot open video: {path}")
        start, stop, step = frame_range or (0, 1 << 31, 1)
        try:
            if start:
                cap.set(cv2.CAP_PROP_POS_FRAMES, start)
            for index in range(start, stop):
                ok, frame = cap.read()
                if not ok:
                    break
                if (index - start) % step == 0:
                    yield SourceFrame(f"{path.name}#{index}", frame, None, index)
        finally:
            cap.release()
        return
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None or image.size == 0:
        raise ValueError(f"cannot read image: {path}")
    truth = None
    label = labels_dir / f"{path.stem}.txt" if labels_dir is not None else None
    if label is not None and label.is_file():
        truth = homography_from_eagle_label(label, (image.shape[1], image.shape[0]))
    yield SourceFrame(path.name, image, truth)
