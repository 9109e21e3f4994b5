"""A known camera mount: the surveyed position of a robotic PTZ head in the field frame.

A crew that installs a robotic head measures where it stands: ``centre`` (x, y, z) m in the
field frame (DESIGN.md) within ``tolerance_m``. Given a mount, the calibrator

* moves every candidate pose to the mount before refining it (:meth:`Mount.aimed`): the
  camera at the mount aiming at the candidate's aim point and framing the same width of
  ground, so database poses of any position become starts for this camera;
* refines with the centre held at the mount (f, pan, tilt and roll are solved), so the
  published position is the surveyed one from the first frame;
* resolves the half-turn twin of a pose (:func:`half_turn`): the markings of a half-turned
  field look the same, the mount says which side the camera is on.

Survey file (YAML or JSON): ``center_m: [x, y, z]``, optional ``tolerance_m`` (default 1) and
``name``. On the command line: ``x,y,z`` or ``x,y,z,tolerance``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .camera import BASE_TILT_LEVEL, CameraBatch, aim_points
from .prior import CameraPosition, VenuePrior

DEFAULT_TOLERANCE_M = 1.0


def half_turn(cameras: np.ndarray, field_size: tuple[float, float]) -> np.ndarray:
    """The half-turned twins (n, 7: f, pan, tilt, roll, centre) of cameras (n, 7): the field
    (length, width) m turned by 180 deg about the vertical axis through its centre. A twin
    sees the turned field exactly as the camera sees the field: centre (L - x, W - y, z),
    rotation R diag(-1, -1, 1): pan + 180 deg (wrapped to [-180, 180)), tilt, roll and focal
    length unchanged. Its homography is H @ :func:`half_turn_matrix`."""
    c = np.array(cameras, dtype=np.float64, copy=True)
    c[:, 4] = field_size[0] - c[:, 4]
    c[:, 5] = field_size[1] - c[:, 5]
    c[:, 1] = np.mod(c[:, 1], 2 * np.pi) - np.pi
    return c


def half_turn_matrix(field_size: tuple[float, float]) -> np.ndarray:
    """(3, 3) the field-plane map of :func:`half_turn` (a field point to its turned one)."""
    return np.array([[-1.0, 0.0, field_size[0]], [0.0, -1.0, field_size[1]], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Mount:
    """A surveyed camera position: ``center`` (3,) m in the field frame within
    ``tolerance_m`` m."""

    center: np.ndarray
    tolerance_m: float = DEFAULT_TOLERANCE_M
    name: str = "mount"

    def __post_init__(self) -> None:
        c = np.asarray(self.center, dtype=np.float64).reshape(-1)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"mount centre must be 3 finite numbers (x, y, z m), got "
                             f"{self.center!r}")
        if c[2] <= 0:
            raise ValueError(f"mount centre must be above the ground (z > 0 m), got z = {c[2]}")
        tol = float(self.tolerance_m)
        if not np.isfinite(tol) or tol < 0:
            raise ValueError(f"mount tolerance must be >= 0 m, got {self.tolerance_m!r}")
        c.setflags(write=False)
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "tolerance_m", tol)

    @classmethod
    def parse(cls, text: str) -> "Mount":
        """``x,y,z`` or ``x,y,z,tolerance`` (m), e.g. a CLI option."""
        try:
            v = [float(t) for t in text.replace(" ", "").split(",")]
        except ValueError as exc:
            raise ValueError(f"mount {text!r}: give x,y,z or x,y,z,tolerance in metres") from exc
        if len(v) not in (3, 4):
            raise ValueError(f"mount {text!r}: give x,y,z or x,y,z,tolerance in metres")
        return cls(np.array(v[:3]), v[3] if len(v) == 4 else DEFAULT_TOLERANCE_M)

    @classmethod
    def from_file(cls, path: str | Path) -> "Mount":
        """A survey file (YAML or JSON) with ``center_m``, optional ``tolerance_m``, ``name``."""
        path = Path(path)
        try:
            doc = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"cannot read mount survey file {path}: {exc}") from exc
        if not isinstance(doc, dict) or "center_m" not in doc:
            raise ValueError(f"mount survey file {path}: needs center_m: [x, y, z] (m, field "
                             f"frame)")
        try:
            return cls(np.asarray(doc["center_m"], dtype=np.float64),
                       doc.get("tolerance_m", DEFAULT_TOLERANCE_M),
                       str(doc.get("name", path.stem)))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"mount survey file {path}: {exc}") from exc

    def position(self, prior: VenuePrior) -> CameraPosition:
        """A camera position at the mount for ``prior``'s sport: centre held, any pan and
        downward tilt, the prior's widest roll and focal range, no view region (for sources
        that need ranges, like the line hypotheses)."""
        return CameraPosition(self.name, prior.image_size, self.center, np.zeros(3),
                              (-np.pi, np.pi), (-np.pi / 2, 0.0),
                              (-prior.max_roll, prior.max_roll),
                              (min(p.focal_range[0] for p in prior.positions),
                               max(p.focal_range[1] for p in prior.positions)),
                              about="surveyed mount")

    def nearer_twin(self, cameras: np.ndarray, field_size: tuple[float, float]) -> np.ndarray:
        """Each camera (n, 7) or its half-turned twin, whichever centre is nearer the mount."""
        twins = half_turn(cameras, field_size)
        swap = (np.linalg.norm(twins[:, 4:7] - self.center, axis=1)
                < np.linalg.norm(cameras[:, 4:7] - self.center, axis=1))
        return np.where(swap[:, None], twins, cameras)

    def aimed(self, cameras: CameraBatch, field_size: tuple[float, float]) -> CameraBatch:
        """The cameras moved to the mount: the nearer twin of each, then the camera at the
        mount aiming at the same ground point (where its optical axis meets the ground),
        level (roll 0: the refinement solves it) and with a focal length that frames the
        same ground width there. A camera whose axis misses the ground keeps its angles and
        focal length."""
        a = self.nearer_twin(cameras.as_array(), field_size)
        if not len(a):
            return cameras
        aim = aim_points(a[:, 1], a[:, 2], a[:, 3], a[:, 4:7], BASE_TILT_LEVEL)
        hit = np.all(np.isfinite(aim), axis=1)
        ground = np.column_stack([aim, np.zeros(len(a))])
        d_old = np.linalg.norm(ground - a[:, 4:7], axis=1)
        ray = ground - self.center
        d_new = np.linalg.norm(ray, axis=1)
        out = a.copy()
        out[:, 4:7] = self.center
        with np.errstate(invalid="ignore", divide="ignore"):
            pan = np.arctan2(ray[:, 0], ray[:, 1])
            tilt = -np.arctan2(self.center[2], np.hypot(ray[:, 0], ray[:, 1]))
            f = a[:, 0] * d_new / d_old
        out[hit, 0], out[hit, 1], out[hit, 2], out[hit, 3] = f[hit], pan[hit], tilt[hit], 0.0
        return CameraBatch.from_array(out, cameras.image_size)
