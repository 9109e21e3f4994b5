"""Venue priors: where a sport's main camera sits and how it pans, tilts and zooms.

A prior is a small YAML file (``sportscal_core/priors/NAME.yaml`` or any path) with keys
``sport``, ``image_size`` [w, h] px, ``center_mean_m`` / ``center_std_m`` [x, y, z] (field
frame, metres), and ranges ``pan_deg``, ``tilt_deg``, ``roll_deg`` [lo, hi] (degrees, for
people editing them) and ``focal_length_px`` [lo, hi]. In code every angle is radians.
The camera pose engine samples centres from N(mean, std^2) and the rest uniformly (paper,
Sec. IV-B).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from .camera import CameraBatch, ImageSize

PRIOR_DIR = Path(__file__).with_name("priors")
DEFAULT_PRIOR = {"soccer": "worldcup", "volleyball": "volleyball", "basketball": "basketball",
                 "ice_hockey": "ice_hockey", "tennis": "tennis"}
"""The bundled prior of each sport."""

_RANGES = ("pan_deg", "tilt_deg", "roll_deg", "focal_length_px")


@dataclass(frozen=True)
class VenuePrior:
    """Distribution of a venue's broadcast cameras (field frame, metres, radians, pixels)."""

    name: str
    sport: str
    image_size: ImageSize
    center_mean: np.ndarray
    center_std: np.ndarray
    pan_range: tuple[float, float]
    tilt_range: tuple[float, float]
    roll_range: tuple[float, float]
    focal_range: tuple[float, float]

    def sample(self, n: int, seed: int = 0, center: np.ndarray | None = None) -> CameraBatch:
        """N cameras drawn reproducibly from ``seed``; ``center`` (3,) pins every centre."""
        rng = np.random.default_rng(seed)
        c = (np.broadcast_to(np.asarray(center, dtype=np.float64), (n, 3)).copy()
             if center is not None else rng.normal(self.center_mean, self.center_std, (n, 3)))
        return CameraBatch(focal_length=rng.uniform(*self.focal_range, n),
                           pan=rng.uniform(*self.pan_range, n),
                           tilt=rng.uniform(*self.tilt_range, n),
                           roll=rng.uniform(*self.roll_range, n),
                           center=c, image_size=self.image_size)

    def to_dict(self) -> dict:
        """The YAML form (degrees for angles), e.g. to store with a database."""
        return {"name": self.name, "sport": self.sport, "image_size": list(self.image_size),
                "center_mean_m": self.center_mean.tolist(),
                "center_std_m": self.center_std.tolist(),
                "pan_deg": np.degrees(self.pan_range).tolist(),
                "tilt_deg": np.degrees(self.tilt_range).tolist(),
                "roll_deg": np.degrees(self.roll_range).tolist(),
                "focal_length_px": list(self.focal_range)}

    @classmethod
    def from_dict(cls, d: dict, name: str) -> "VenuePrior":
        """Validate and convert the YAML form; raises ValueError naming what is wrong."""
        def pair(key: str) -> tuple[float, float]:
            v = np.asarray(d.get(key), dtype=np.float64)
            if v.shape != (2,) or not np.all(np.isfinite(v)) or v[0] > v[1]:
                raise ValueError(f"prior {name!r}: {key} must be [low, high], got {d.get(key)!r}")
            return float(v[0]), float(v[1])

        def vec3(key: str) -> np.ndarray:
            v = np.asarray(d.get(key), dtype=np.float64)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"prior {name!r}: {key} must be [x, y, z], got {d.get(key)!r}")
            v.setflags(write=False)
            return v

        if not isinstance(d, dict) or not isinstance(d.get("sport"), str):
            raise ValueError(f"prior {name!r}: needs a mapping with a 'sport' name")
        size = d.get("image_size")
        if (not isinstance(size, list) or len(size) != 2
                or not all(isinstance(s, int) and s > 0 for s in size)):
            raise ValueError(f"prior {name!r}: image_size must be [width, height] px")
        pan, tilt, roll, focal = (pair(k) for k in _RANGES)
        std = vec3("center_std_m")
        if np.any(std < 0) or focal[0] <= 0:
            raise ValueError(f"prior {name!r}: std and focal length must be positive")
        return cls(name, d["sport"], (size[0], size[1]), vec3("center_mean_m"), std,
                   tuple(np.radians(pan)), tuple(np.radians(tilt)), tuple(np.radians(roll)),
                   focal)


def available_priors() -> tuple[str, ...]:
    """Names of the bundled priors."""
    return tuple(sorted(p.stem for p in PRIOR_DIR.glob("*.yaml")))


@lru_cache(maxsize=32)
def load_prior(name_or_path: str) -> VenuePrior:
    """A bundled prior by name (e.g. ``worldcup``) or a YAML file by path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = PRIOR_DIR / f"{name_or_path}.yaml"
        if not path.is_file():
            raise ValueError(f"unknown prior {name_or_path!r}; bundled: "
                             f"{', '.join(available_priors())}, or give a YAML path")
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read prior {path}: {exc}") from exc
    return VenuePrior.from_dict(data, path.stem)
