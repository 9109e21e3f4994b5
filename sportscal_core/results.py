"""The JSON form of a calibration (DESIGN.md, ``sportscal calibrate`` output)."""
from __future__ import annotations

import math

import numpy as np

from .pipeline import CameraEstimate


def _rounded(a: np.ndarray, digits: int = 9) -> list:
    return np.round(np.asarray(a, dtype=np.float64), digits).tolist()


def estimate_to_json(image: str, sport: str, est: CameraEstimate) -> dict:
    """One JSON-lines object: ``ok``, homography, camera (degrees for people), confidence,
    timings. A frame that is not trusted gets ``ok: false`` and its ``reason``, and no pose."""
    out: dict = {"image": image, "ok": bool(est.ok), "sport": sport}
    if not est.ok:
        out["reason"] = est.reason
    if est.ok and est.homography is not None and est.camera is not None:
        h = est.homography / est.homography[2, 2] if abs(est.homography[2, 2]) > 1e-12 \
            else est.homography
        cam = est.camera
        out["homography_field_to_image"] = _rounded(h, 12)
        out["camera"] = {"pan_deg": round(math.degrees(cam.pan), 6),
                         "tilt_deg": round(math.degrees(cam.tilt), 6),
                         "roll_deg": round(math.degrees(cam.roll), 6),
                         "focal_length_px": round(cam.focal_length, 4),
                         "center_m": _rounded(cam.center, 6),
                         "rotation_world_to_camera": _rounded(cam.R, 12),
                         "image_size": list(cam.image_size)}
        out["position"] = est.position
    out["confidence"] = round(float(est.confidence), 4)
    out["state"] = est.state
    out["timing_ms"] = {k: round(float(v), 3) for k, v in est.timing_ms.items()}
    return out
