"""Physical accuracy of tracked poses: how far each trusted frame's camera (centre, pan,
tilt, focal length) is from the truth, counted per camera after its first ``after``
trusted frames (the frames a fixed centre needs), and how those errors compare with the
estimate's own standard deviations (:attr:`CameraEstimate.ptz_sigma`)."""
from __future__ import annotations

from collections import defaultdict

import numpy as np

from ..camera import PTZCamera
from ..pipeline import CameraEstimate

AFTER_FRAMES = 25
"""Trusted frames of a camera before its errors are counted (``TrackerConfig.center_frames``)."""


class PhysicalErrors:
    """Errors of trusted frames per camera (any hashable key, e.g. "main"), after the first
    ``after`` trusted frames of each camera in each stretch (:meth:`new_stretch`)."""

    def __init__(self, after: int = AFTER_FRAMES):
        self.after = after
        self._seen: dict = defaultdict(int)
        self._rows: dict = defaultdict(list)

    def new_stretch(self) -> None:
        """A new sequence (a new tracker): every camera counts its first frames again."""
        self._seen.clear()

    def add(self, key, est: CameraEstimate, truth: PTZCamera) -> None:
        """Count a frame of camera ``key`` (only trusted ones, after the first ``after``)."""
        if not est.ok or est.camera is None:
            return
        self._seen[key] += 1
        if self._seen[key] <= self.after:
            return
        cam = est.camera
        sigma = est.ptz_sigma or (np.nan,) * 3
        err = (np.linalg.norm(np.asarray(cam.center) - truth.center),
               abs(np.degrees(cam.pan - truth.pan)), abs(np.degrees(cam.tilt - truth.tilt)),
               100 * abs(cam.focal_length / truth.focal_length - 1))
        self._rows[key].append(err + (np.degrees(sigma[0]), np.degrees(sigma[1]),
                                      100 * sigma[2]))

    def lines(self) -> list[str]:
        """One line per camera and one for all: median / p95 of position (m), pan, tilt
        (deg) and focal (%) error, and of the estimate's sigma of pan, tilt, focal."""
        out = []
        groups = [(k, np.array(v)) for k, v in sorted(self._rows.items(), key=str)]
        if len(groups) > 1:
            groups.append(("all", np.concatenate([g for _, g in groups])))
        for key, a in groups:
            q = np.percentile(a, [50, 95], axis=0)
            out.append(f"{key}: {len(a)} frames after the first {self.after} of the camera; "
                       f"median / p95 error: position {q[0, 0]:.2f} / {q[1, 0]:.2f} m, pan "
                       f"{q[0, 1]:.3f} / {q[1, 1]:.3f} deg, tilt {q[0, 2]:.3f} / {q[1, 2]:.3f} "
                       f"deg, focal {q[0, 3]:.2f} / {q[1, 3]:.2f} %; estimated sigma (median) "
                       f"pan {q[0, 4]:.4f} deg, tilt {q[0, 5]:.4f} deg, focal {q[0, 6]:.3f} %")
        return out or [f"no trusted frames after the first {self.after} of a camera"]
