"""Reading cameras, homographies and images given on the command line."""
from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from ..camera import ImageSize, PTZCamera
from ..metrics import worldcup_homography_to_field


def load_json_arg(spec: str) -> object:
    """Inline JSON (starting with ``[`` or ``{``) or the contents of a JSON file."""
    text = spec if spec.lstrip()[:1] in "[{" else _read_text(spec)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{spec[:60]!r} is not valid JSON: {exc}") from exc


def _read_text(path: str) -> str:
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    return p.read_text()


def parse_homography(spec: str, frame: str | None = None) -> np.ndarray:
    """H_field_to_image (3, 3) from a JSON 3x3 list or object.

    Objects may hold ``homography_field_to_image`` (field metres, as ``sportscal calibrate``
    writes) or ``homography_template_yd_to_image_px`` (the WorldCup 115 x 74 yd template,
    converted to the field frame); that key may map frame names to matrices (pick ``frame``).
    """
    data = load_json_arg(spec)
    convert = False
    if isinstance(data, dict):
        if "homography_field_to_image" in data:
            data = data["homography_field_to_image"]
        elif "homography_template_yd_to_image_px" in data:
            data, convert = data["homography_template_yd_to_image_px"], True
        else:
            raise ValueError(f"{spec}: no homography_field_to_image or "
                             "homography_template_yd_to_image_px key")
        if isinstance(data, dict):
            if frame is None or frame not in data:
                raise ValueError(f"{spec}: holds {len(data)} frames; choose one with --frame "
                                 f"(e.g. {next(iter(data), '?')})")
            data = data[frame]
    try:
        h = np.asarray(data, dtype=np.float64)
    except (TypeError, ValueError):
        h = np.zeros(0)
    if h.shape != (3, 3) or not np.all(np.isfinite(h)):
        raise ValueError(f"{spec}: homography must be a finite 3x3 matrix")
    return worldcup_homography_to_field(h) if convert else h


def parse_camera(spec: str, image_size: ImageSize) -> PTZCamera:
    """A camera from JSON with ``focal_length_px``, ``pan_deg``, ``tilt_deg``, ``center_m``
    (and optional ``roll_deg``); a whole ``sportscal calibrate`` line is accepted too.
    ``focal_length_px`` refers to ``image_size`` unless ``image_size`` [w, h] is given."""
    data = load_json_arg(spec)
    if isinstance(data, dict) and isinstance(data.get("camera"), dict):
        data = data["camera"]
    if not isinstance(data, dict):
        raise ValueError(f"{spec}: a camera must be a JSON object")
    try:
        cam = PTZCamera(float(data["focal_length_px"]), np.radians(float(data["pan_deg"])),
                        np.radians(float(data["tilt_deg"])),
                        np.asarray(data["center_m"], dtype=np.float64),
                        tuple(data.get("image_size", image_size)),
                        np.radians(float(data.get("roll_deg", 0.0))))
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{spec}: camera needs focal_length_px, pan_deg, tilt_deg and "
                         f"center_m ({exc})") from exc
    return cam.scaled(image_size)


def read_image(path: str) -> np.ndarray:
    """A BGR uint8 image; clear errors for missing or undecodable files."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"no such image: {path}")
    img = cv2.imread(path, cv2.IMREAD_COLOR)
    if img is None or img.size == 0:
        raise ValueError(f"cannot decode image: {path}")
    return img


def write_image(path: str, img: np.ndarray) -> None:
    """Write an image, creating parent folders; raise if OpenCV cannot encode it."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(path, img):
        raise ValueError(f"cannot write image {path} (unknown extension?)")


def parse_size(text: str) -> ImageSize:
    """``WxH`` -> (w, h) in pixels."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as exc:
        raise ValueError(f"size must be WIDTHxHEIGHT, got {text!r}") from exc
    if w <= 0 or h <= 0 or w * h > 64e6:
        raise ValueError(f"size {text!r} out of range")
    return w, h
