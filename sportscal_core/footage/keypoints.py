"""Ground-truth homographies from labelled pitch keypoints (the Eagle dataset's label format).

An Eagle label file (YOLO pose format) holds one line ``class cx cy w h`` followed by 57
keypoints ``x y v`` (x, y normalised to the image size, v > 0 where labelled). Keypoint ``i``
is a named landmark of a 105 x 68 m pitch; its position is given here in the product's field
frame (metres, origin at the near-left corner, X along the near touchline, Y away from the main
camera). Eagle's pitch coordinates are the same (its "bottom" touchline y = 0 is the one
nearest the main camera, its "left" goal x = 0 the one on the left of that camera's picture):
checked by fitting PTZ cameras to labelled frames (centres behind the near touchline, tilt
about -11 deg, roll 0).

Only landmarks on the ground plane whose positions follow from the Laws of the Game alone are
used: corners, line intersections, marks, the centre circle's points at 0/45/90 deg and the
penalty arcs' ends. Goal posts (off the plane) and tangent points (labelled by eye) are skipped.
"""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

__all__ = ["EAGLE_KEYPOINTS_M", "homography_from_eagle_label", "read_eagle_label"]

_L, _W = 105.0, 68.0
_MID = _W / 2.0
_PA, _GA = 20.16, 9.16              # half widths of the penalty and goal areas, m
_R = 9.15                           # centre circle and penalty arc radius, m
_ARC_DY = math.sqrt(_R ** 2 - (16.5 - 11.0) ** 2)   # arc meets the 16.5 m line this far off axis
_D45 = _R / math.sqrt(2.0)


EAGLE_KEYPOINTS_M: dict[int, tuple[float, float]] = {
    i: (x, y) for i, (x, y) in {
        4: (5.5, _MID - _GA), 5: (5.5, _MID + _GA), 6: (0.0, _MID - _GA), 7: (0.0, _MID + _GA),
        8: (16.5, _MID - _PA), 9: (16.5, _MID + _PA), 10: (0.0, _MID - _PA), 11: (0.0, _MID + _PA),
        12: (0.0, 0.0), 13: (0.0, _W), 14: (_L / 2, 0.0), 15: (_L / 2, _W),
        16: (_L - 16.5, _MID - _PA), 17: (_L - 16.5, _MID + _PA),
        18: (_L, _MID - _PA), 19: (_L, _MID + _PA),
        20: (_L - 5.5, _MID - _GA), 21: (_L - 5.5, _MID + _GA),
        22: (_L, _MID - _GA), 23: (_L, _MID + _GA), 28: (_L, 0.0), 29: (_L, _W),
        34: (_L / 2 + _D45, _MID + _D45), 35: (_L / 2 - _D45, _MID + _D45),
        36: (_L / 2 + _D45, _MID - _D45), 37: (_L / 2 - _D45, _MID - _D45),
        38: (_L / 2 + _R, _MID), 39: (_L / 2 - _R, _MID),
        40: (_L / 2, _MID + _R), 41: (_L / 2, _MID - _R), 42: (_L / 2, _MID),
        43: (11.0 + _R, _MID), 44: (16.5, _MID - _ARC_DY), 45: (16.5, _MID + _ARC_DY),
        48: (11.0, _MID), 49: (16.5, _MID),
        50: (_L - 11.0 - _R, _MID), 51: (_L - 16.5, _MID - _ARC_DY),
        52: (_L - 16.5, _MID + _ARC_DY), 55: (_L - 11.0, _MID), 56: (_L - 16.5, _MID),
    }.items()
}
"""Eagle keypoint index -> (X, Y) in the field frame, metres (105 x 68 m pitch)."""


def read_eagle_label(path: str | Path) -> np.ndarray:
    """(57, 3) keypoints ``x, y, v`` of one label file (x, y normalised 0..1; v > 0: labelled).

    Raises ValueError for a file that is not one Eagle label line.
    """
    values = Path(path).read_text(encoding="utf-8").split()
    if len(values) != 5 + 57 * 3:
        raise ValueError(f"{path}: expected 176 numbers (an Eagle keypoint label), "
                         f"got {len(values)}")
    return np.asarray(values[5:], dtype=np.float64).reshape(57, 3)


def homography_from_eagle_label(path: str | Path, image_size: tuple[int, int],
                                min_points: int = 4) -> np.ndarray | None:
    """H_field_to_image (3, 3) fitted to a label's ground-plane keypoints (least squares), or
    None when fewer than ``min_points`` are labelled or they are degenerate (collinear).

    ``image_size`` is (width, height) of the frame in px.
    """
    kp = read_eagle_label(path)
    ids = [i for i in EAGLE_KEYPOINTS_M if kp[i, 2] > 0]
    if len(ids) < min_points:
        return None
    field = np.array([EAGLE_KEYPOINTS_M[i] for i in ids], np.float64)
    image = kp[ids, :2] * np.asarray(image_size, np.float64)
    # collinear landmarks (e.g. only points on the halfway line) do not fix a homography
    centred = field - field.mean(axis=0)
    if np.linalg.svd(centred, compute_uv=False)[-1] < 1.0:
        return None
    h, _ = cv2.findHomography(field, image, 0)
    if h is None or not np.isfinite(h).all():
        return None
    # the sign that puts the labelled points in front of the camera (w > 0), as the
    # product's homographies are built (camera.front_of_camera)
    w = np.c_[field, np.ones(len(field))] @ h[2]
    return h * np.sign(np.median(w))
