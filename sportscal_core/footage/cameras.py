"""Where the cameras of labelled footage stand: PTZ fits of the labels' homographies.

The bundled venue priors' camera positions (``sportscal_core/priors``) take their numbers from
these fits of the dev part (``sportscal footage cameras SOURCE``); the held-out part is left
alone.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..camera import REFERENCE_WIDTH_PX, CameraBatch, PTZCamera
from ..camera_fit import fit_camera
from ..mount import half_turn
from ..prior import VenuePrior
from .frames import frame_paths, read_frames
from .manifest import Source

MIN_HEIGHT_M, MIN_FOCAL_PX, MAX_DOWN_DEG = 2.0, 300.0, 60.0
"""A fit with its centre lower, a shorter focal length (at the reference width) or looking
down more steeply than this is no broadcast camera: labels too few or too nearly collinear
to fix one (a handful of the Eagle stills)."""


@dataclass(frozen=True)
class LabelledCamera:
    """The PTZ camera fitted to one still's labels, and the prior position nearest it."""

    name: str
    camera: PTZCamera
    position: str

    @property
    def focal_at_reference(self) -> float:
        """px, for a picture :data:`REFERENCE_WIDTH_PX` wide."""
        return self.camera.focal_length * REFERENCE_WIDTH_PX / self.camera.image_size[0]


def labelled_cameras(source: Source, folder: Path, prior: VenuePrior,
                     field_size: tuple[float, float], split: str = "dev"
                     ) -> list[LabelledCamera]:
    """The fitted cameras of a source's labelled stills of ``split`` (stills whose labels
    fix no homography or no plausible camera are left out)."""
    out = []
    for i, path in enumerate(frame_paths(folder)):
        if source.frame_split(i) != split:
            continue
        frame = next(read_frames(path, None, folder / "labels"))
        if frame.truth is None:
            continue
        try:
            cam = fit_camera(frame.truth, (frame.image.shape[1], frame.image.shape[0]))
        except ValueError:
            continue
        k = int(prior.position_of(cam.center, field_size)[0])
        cam = _held_twin(cam, prior.positions[k].center_mean, field_size)
        if plausible(cam):
            out.append(LabelledCamera(path.name, cam, prior.position_names[k]))
    return out


def plausible(cam: PTZCamera) -> bool:
    """Whether a labels' fitted camera can be a broadcast camera (see :data:`MIN_HEIGHT_M`)."""
    focal = cam.focal_length * REFERENCE_WIDTH_PX / cam.image_size[0]
    return bool(cam.center[2] >= MIN_HEIGHT_M and focal >= MIN_FOCAL_PX
                and -MAX_DOWN_DEG < np.degrees(cam.tilt) < 0)


def _held_twin(cam: PTZCamera, mean: np.ndarray, field_size: tuple[float, float]
               ) -> PTZCamera:
    """``cam`` or its half-turned twin (:func:`~sportscal_core.mount.half_turn`), whichever
    stands nearer ``mean``: the one a prior holds."""
    a = np.array([[cam.focal_length, cam.pan, cam.tilt, cam.roll, *cam.center]])
    twin = CameraBatch.from_array(half_turn(a, field_size), cam.image_size)[0]
    return twin if np.linalg.norm(twin.center - mean) < np.linalg.norm(cam.center - mean) \
        else cam


def position_summary(cameras: list[LabelledCamera]) -> list[str]:
    """Lines per position: stills, centre mean / std / range (m), pan, tilt (deg), focal (px
    at the reference width)."""
    lines = []
    for where in sorted({c.position for c in cameras}):
        at = [c for c in cameras if c.position == where]
        centre = np.array([c.camera.center for c in at])
        pan = np.degrees([c.camera.pan for c in at])
        tilt = np.degrees([c.camera.tilt for c in at])
        f = np.array([c.focal_at_reference for c in at])
        lines.append(f"{where}: {len(at)} stills, centre mean {np.round(centre.mean(0), 1)} m, "
                     f"std {np.round(centre.std(0), 1)}, min {np.round(centre.min(0), 1)}, "
                     f"max {np.round(centre.max(0), 1)}; pan {pan.min():.1f}..{pan.max():.1f} "
                     f"deg, tilt {tilt.min():.1f}..{tilt.max():.1f} deg, focal "
                     f"{f.min():.0f}..{f.max():.0f} px at {REFERENCE_WIDTH_PX} wide")
    return lines
