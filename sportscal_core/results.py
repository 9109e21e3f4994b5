"""The JSON form of a calibration (DESIGN.md, ``sportscal calibrate`` output)."""
from __future__ import annotations

import math

import numpy as np

from .pipeline import CameraEstimate


def _rounded(a: np.ndarray, digits: int = 9) -> list:
    return np.round(np.asarray(a, dtype=np.float64), digits).tolist()


def _finite(v: float, digits: int) -> float | None:
    """``v`` rounded, or None (JSON null) when it is not finite (an undetermined sigma)."""
    return round(float(v), digits) if np.isfinite(v) else None


def uncertainty_json(est: CameraEstimate) -> dict:
    """The ``camera`` entries of an estimate's uncertainty: ``pan_sigma_deg``,
    ``tilt_sigma_deg``, ``focal_length_sigma_rel`` (sigma_f / f) and ``covariance`` (7 x 7
    over pan, tilt, roll rad, ln f, centre x, y, z m; :attr:`CameraEstimate.covariance`);
    null where not determined. Empty without a covariance."""
    if est.covariance is None:
        return {}
    pan, tilt, focal = est.ptz_sigma
    return {"pan_sigma_deg": _finite(math.degrees(pan), 6),
            "tilt_sigma_deg": _finite(math.degrees(tilt), 6),
            "focal_length_sigma_rel": _finite(focal, 6),
            "covariance": [[_finite(v, 15) for v in row] for row in est.covariance]}


def estimate_to_json(image: str, sport: str, est: CameraEstimate) -> dict:
    """One JSON-lines object: ``ok``, homography, camera (degrees for people; with its
    uncertainty, :func:`uncertainty_json`), confidence, timings. A frame that is not trusted gets ``ok: false`` and its ``reason``, and no pose."""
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
                         "image_size": list(cam.image_size), **uncertainty_json(est)}
        out["position"] = est.position
    out["confidence"] = round(float(est.confidence), 4)
    out["state"] = est.state
    out["timing_ms"] = {k: round(float(v), 3) for k, v in est.timing_ms.items()}
    return out
