"""The footage manifest (``manifest.yaml`` beside this module): where each real source lives,
what it shows, and whether it belongs to the dev part or the held-out part.

Split rules (``split`` of an entry):

* ``dev`` / ``held_out``: the whole source;
* ``thirds``: a folder (or glob) of stills, every third frame (natural name order, index 0,
  3, 6, ...) held out, the rest dev.

The held-out part is never used to tune anything (thresholds, detector parameters, self-training
labels); it is run only for the final check and reported apart.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

__all__ = ["MANIFEST", "SPLITS", "Source", "SourceFrame", "load_manifest"]

MANIFEST = Path(__file__).with_name("manifest.yaml")
"""The bundled manifest."""
SPLITS = ("dev", "held_out")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".webp")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".m4v", ".ts", ".webm")
_FIELDS = ("id", "repo", "commit", "path", "sport", "camera", "surface", "licence", "split")


@dataclass(frozen=True)
class Source:
    """One entry of the manifest: a clip, a still, or a folder of stills in a git repository."""

    id: str
    repo: str
    """GitHub ``owner/name``."""
    commit: str
    """40-hex commit the file(s) are read at."""
    path: str
    """File, folder, or glob pattern (``*``, ``?``, ``[...]``: every matching file) inside the
    repository."""
    sport: str
    camera: str
    """``main``, ``behind_goal``, ``side``, ``high``, ``close_up`` or ``mixed``."""
    surface: str
    licence: str
    split: str
    """``dev``, ``held_out`` or ``thirds`` (module doc)."""
    labels: str | None = None
    """Folder of Eagle keypoint labels (``<stem>.txt`` per image), if the source has them."""
    frames: tuple[int, int, int] | None = None
    """Video only: ``(start, stop, step)`` frame range used (None: every frame)."""
    shots: tuple[tuple[int, str], ...] | None = None
    """Video only: the clip's shots by eye, ``(first frame, camera)`` each in frame order (a
    shot lasts to the next one's first frame; the camera as :attr:`camera`, or
    ``close_up``, ``crowd``, ``replay``, ``graphics``). None: one shot of :attr:`camera`."""
    notes: str = ""

    @property
    def is_video(self) -> bool:
        return Path(self.path).suffix.lower() in VIDEO_SUFFIXES

    @property
    def is_folder(self) -> bool:
        """A folder or a glob: several stills, materialised into one folder."""
        return Path(self.path).suffix == "" or any(c in self.path for c in "*?[")

    def camera_of(self, frame: int) -> str:
        """The camera of a clip's ``frame`` (its shot's; :attr:`camera` without shots)."""
        if not self.shots:
            return self.camera
        starts = [first for first, _ in self.shots]
        at = int(np.searchsorted(starts, frame, side="right")) - 1
        return self.shots[max(at, 0)][1]

    def frame_split(self, index: int) -> str:
        """``dev`` or ``held_out`` of the ``index``-th still of this source."""
        if self.split == "thirds":
            return "held_out" if index % 3 == 0 else "dev"
        return self.split


@dataclass(frozen=True, eq=False)
class SourceFrame:
    """One frame read from a source (a still, or a video frame)."""

    name: str
    image: np.ndarray
    """BGR uint8 (h, w, 3)."""
    truth: np.ndarray | None
    """H_field_to_image (3, 3) from labels, if the source has them."""
    index: int = 0
    """A clip's frame number (0 for a still)."""


def _natural_key(name: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def sorted_names(names: list[str]) -> list[str]:
    """Names in natural order (``2.jpg`` before ``10.jpg``)."""
    return sorted(names, key=_natural_key)


def _source(entry: object, where: str) -> Source:
    if not isinstance(entry, dict):
        raise ValueError(f"{where}: an entry must be a mapping")
    missing = [k for k in _FIELDS if not entry.get(k)]
    if missing:
        raise ValueError(f"{where}: missing {', '.join(missing)}")
    unknown = set(entry) - set(Source.__dataclass_fields__)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}")
    if not re.fullmatch(r"[0-9a-f]{40}", str(entry["commit"])):
        raise ValueError(f"{where}: commit must be 40 hex digits")
    if entry["split"] not in SPLITS + ("thirds",):
        raise ValueError(f"{where}: split must be dev, held_out or thirds")
    frames = entry.get("frames")
    if frames is not None:
        if not (isinstance(frames, list) and len(frames) == 3
                and all(isinstance(v, int) and v >= 0 for v in frames) and frames[2] > 0):
            raise ValueError(f"{where}: frames must be [start, stop, step] (ints, step > 0)")
        entry = {**entry, "frames": tuple(frames)}
    shots = entry.get("shots")
    if shots is not None:
        if not (isinstance(shots, list) and shots
                and all(isinstance(v, list) and len(v) == 2 and isinstance(v[0], int)
                        and v[0] >= 0 and isinstance(v[1], str) and v[1] for v in shots)
                and all(a[0] < b[0] for a, b in zip(shots, shots[1:]))):
            raise ValueError(f"{where}: shots must be [first frame, camera] pairs, first "
                             "frames increasing")
        entry = {**entry, "shots": tuple((int(a), str(b)) for a, b in shots)}
    src = Source(**{k: (str(v) if k in _FIELDS else v) for k, v in entry.items()})
    if src.split == "thirds" and not src.is_folder:
        raise ValueError(f"{where}: split 'thirds' is for folders of stills")
    if src.shots is not None and not src.is_video:
        raise ValueError(f"{where}: shots are for clips")
    return src


def load_manifest(path: str | Path = MANIFEST) -> list[Source]:
    """The manifest's sources, checked (unique ids, 40-hex commits, known splits).

    Raises ValueError naming the file and the bad entry.
    """
    try:
        doc = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({exc})") from exc
    entries = doc.get("sources") if isinstance(doc, dict) else None
    if not isinstance(entries, list) or not entries:
        raise ValueError(f"{path}: expected a 'sources' list")
    sources = [_source(e, f"{path}: sources[{i}]") for i, e in enumerate(entries)]
    ids = [s.id for s in sources]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ValueError(f"{path}: duplicate id(s) {dup}")
    return sources
