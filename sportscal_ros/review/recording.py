"""What the nodes published for a match, with arrival times: pure data, saved as JSON.

Times are seconds on one clock of the receiver (the main job's collector: ``time.monotonic``;
a recorded bag: its receive timestamps), stamps are the frames' header stamps (ns). Lists,
not maps by stamp: a bag played N times delivers every stamp N times.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class PoseRecord:
    """A published pose (``camera_pose`` + ``camera_info`` of one stamp)."""

    arrival_s: float
    stamp_ns: int
    pan_rad: float
    tilt_rad: float
    focal_px: float
    homography: tuple[float, ...]
    """H_field_to_image (field metres -> image pixels of the frame as sent), row-major 9."""

    def h(self) -> np.ndarray:
        return np.asarray(self.homography, dtype=np.float64).reshape(3, 3)


@dataclass(frozen=True)
class StatusRecord:
    """A ``calibration_status`` of one processed frame: its KeyValues (strings)."""

    arrival_s: float
    stamp_ns: int
    values: dict[str, str]

    @property
    def trusted(self) -> bool:
        return self.values.get("ok") == "true"

    def number(self, key: str) -> float | None:
        try:
            return float(self.values[key])
        except (KeyError, ValueError):
            return None


@dataclass
class Recording:
    """The nodes' outputs of a run. ``edges`` is None when the edge images were not watched
    (a recorded bag), which leaves the detector and calibrator input drops unseparated."""

    images: list[tuple[float, int]] = field(default_factory=list)
    """(arrival s, stamp ns) of each camera frame the receiver saw."""
    edges: list[tuple[float, int]] | None = field(default_factory=list)
    """(arrival s, stamp ns) of each edge image the detector published."""
    statuses: list[StatusRecord] = field(default_factory=list)
    poses: list[PoseRecord] = field(default_factory=list)
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)
    """Last ``/diagnostics`` values per status name (``sportscal: /camera/detector`` ...),
    with its message under ``message``."""
    errors: list[str] = field(default_factory=list)
    """What went wrong while receiving (a message that could not be read ...)."""

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> Recording:
        d = json.loads(text)
        return cls(images=[(float(a), int(s)) for a, s in d["images"]],
                   edges=None if d["edges"] is None
                   else [(float(a), int(s)) for a, s in d["edges"]],
                   statuses=[StatusRecord(float(s["arrival_s"]), int(s["stamp_ns"]),
                                          dict(s["values"])) for s in d["statuses"]],
                   poses=[PoseRecord(float(p["arrival_s"]), int(p["stamp_ns"]),
                                     float(p["pan_rad"]), float(p["tilt_rad"]),
                                     float(p["focal_px"]), tuple(float(v) for v in
                                                                 p["homography"]))
                          for p in d["poses"]],
                   diagnostics={k: dict(v) for k, v in d["diagnostics"].items()},
                   errors=list(d["errors"]))

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_json())

    @classmethod
    def load(cls, path: str | Path) -> Recording:
        return cls.from_json(Path(path).read_text())
