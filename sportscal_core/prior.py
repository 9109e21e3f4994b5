"""Venue priors: where a sport's broadcast cameras sit and how they pan, tilt and zoom.

A prior is a small YAML file (``sportscal_core/priors/NAME.yaml`` or any path) with keys
``sport``, ``image_size`` [w, h] px and ``positions``: a list of camera positions (main,
behind the goal, ...), each with ``name``, ``share`` (its part of a database's poses),
``center_mean_m`` / ``center_std_m`` [x, y, z] (field frame, metres), ranges ``pan_deg``,
``tilt_deg``, ``roll_deg`` [lo, hi] (degrees, for people editing them) and
``focal_length_px`` [lo, hi], and optionally ``view_region_m`` [x0, y0, x1, y1]: where the
camera aims (the point its optical axis meets the ground), ``min_view_width_m``: the
narrowest stretch of ground it keeps in the picture, measured across the picture's centre row
at that aim point (|aim - C| * width / f), and ``about``: where its numbers come from. Keys
given at the top level are defaults for every position; a file without ``positions`` is one
position named ``main``. In code every angle is radians. The camera pose engine samples each
position's share of the poses, centres from N(mean, std^2) and the rest uniformly (paper,
Sec. IV-B), drawing again cameras that aim outside the view region or frame less than the
minimum width: the ranges alone also draw views a broadcast camera never shows (45 % of the
WorldCup ranges' draws aim off the pitch; 6 % of the 209 real frames do, by at most 35 m;
none of them spans less than 22 m across its centre row).

Every bundled field is symmetric under a half turn about the vertical axis through its centre
(:func:`half_turn`): a camera and its half-turned twin (the reverse angle of a main camera,
the camera behind the other goal) see the same picture of the markings, so a prior holds one
of each such pair and a pose is reported for the one it holds, unless a known mount
(:mod:`~sportscal_core.mount`) says which.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from .camera import BASE_TILT_LEVEL, CameraBatch, ImageSize, aim_points

PRIOR_DIR = Path(__file__).with_name("priors")
DEFAULT_PRIOR = {"soccer": "soccer", "volleyball": "volleyball", "basketball": "basketball",
                 "ice_hockey": "ice_hockey", "tennis": "tennis"}
"""The bundled prior of each sport."""

_RANGES = ("pan_deg", "tilt_deg", "roll_deg", "focal_length_px")
_POSITION_KEYS = ("name", "share", "about", "center_mean_m", "center_std_m", *_RANGES,
                  "view_region_m", "min_view_width_m")
_MAX_DRAW_ROUNDS = 100
_RETRIES = 64


@dataclass(frozen=True)
class CameraPosition:
    """Distribution of one broadcast camera position (field frame, metres, radians, pixels).

    ``image_size`` is the picture the focal lengths refer to (the prior's)."""

    name: str
    image_size: ImageSize
    center_mean: np.ndarray
    center_std: np.ndarray
    pan_range: tuple[float, float]
    tilt_range: tuple[float, float]
    roll_range: tuple[float, float]
    focal_range: tuple[float, float]
    view_region: tuple[float, float, float, float] | None = None
    """(x0, y0, x1, y1) m: the ground box a camera aims into; None: anywhere."""
    min_view_width: float | None = None
    """m: least ground width across the picture's centre row at the aim point; None: any."""
    share: float = 1.0
    """Part of a database's poses drawn at this position (shares are normalised)."""
    about: str = ""
    """Where the numbers come from."""

    def sample(self, n: int, seed: int | list[int] = 0,
               center: np.ndarray | Callable[[np.random.Generator, int], np.ndarray] | None
               = None) -> CameraBatch:
        """N cameras drawn reproducibly from ``seed``. ``center``: None draws centres from
        the position's normal, (3,) or (n, 3) pins them, a function (rng, k) -> (k, 3)
        draws them its own way. A camera the position does not keep (``keeps``) is drawn
        again (a pinned centre stays); ValueError if almost no draw is kept."""
        rng = np.random.default_rng(seed)
        pinned = (None if center is None or callable(center)
                  else np.broadcast_to(np.asarray(center, dtype=np.float64), (n, 3)))

        def centers(rows: np.ndarray, tries: int) -> np.ndarray:
            if pinned is not None:
                return np.repeat(pinned[rows], tries, axis=0)
            if callable(center):
                return center(rng, len(rows) * tries)
            return rng.normal(self.center_mean, self.center_std, (len(rows) * tries, 3))

        a = np.empty((n, 7))
        todo, tries = np.arange(n), 1  # tries per camera and round: 1, then more
        for _ in range(_MAX_DRAW_ROUNDS):
            if not len(todo):
                return CameraBatch.from_array(a, self.image_size)
            k = len(todo) * tries
            c = centers(todo, tries)
            draws = np.column_stack([rng.uniform(*self.focal_range, k),
                                     rng.uniform(*self.pan_range, k),
                                     rng.uniform(*self.tilt_range, k),
                                     rng.uniform(*self.roll_range, k),
                                     c])
            inside = self.keeps(draws).reshape(len(todo), tries)
            hit = inside.any(axis=1)
            first = inside.argmax(axis=1)[hit]
            a[todo[hit]] = draws.reshape(len(todo), tries, 7)[hit, first]
            todo, tries = todo[~hit], _RETRIES
        if not len(todo):
            return CameraBatch.from_array(a, self.image_size)
        raise ValueError(f"position {self.name!r}: too few draws aim into view_region_m "
                         f"{self.view_region} with min_view_width_m {self.min_view_width} "
                         f"(check them against the ranges)")

    def keeps(self, cameras: np.ndarray) -> np.ndarray:
        """(n,) bool: which cameras (n, 7: f, pan, tilt, roll, centre) aim into the view
        region and frame at least the minimum width (all of them without either)."""
        keep = np.ones(len(cameras), dtype=bool)
        if self.view_region is None and self.min_view_width is None:
            return keep
        g = aim_points(cameras[:, 1], cameras[:, 2], cameras[:, 3], cameras[:, 4:7],
                       BASE_TILT_LEVEL)
        with np.errstate(invalid="ignore"):
            if self.view_region is not None:
                x0, y0, x1, y1 = self.view_region
                keep &= (g[:, 0] >= x0) & (g[:, 0] <= x1) & (g[:, 1] >= y0) & (g[:, 1] <= y1)
            if self.min_view_width is not None:  # an axis above the horizon frames "infinity"
                width = view_widths(cameras[:, 0], g, cameras[:, 4:7], self.image_size)
                keep &= ~(width < self.min_view_width)
        return keep

    def to_dict(self) -> dict:
        """The YAML form of one entry of ``positions`` (degrees for angles)."""
        return {"name": self.name, "share": self.share,
                **({"about": self.about} if self.about else {}),
                "center_mean_m": self.center_mean.tolist(),
                "center_std_m": self.center_std.tolist(),
                "pan_deg": np.degrees(self.pan_range).tolist(),
                "tilt_deg": np.degrees(self.tilt_range).tolist(),
                "roll_deg": np.degrees(self.roll_range).tolist(),
                "focal_length_px": list(self.focal_range),
                **({"view_region_m": list(self.view_region)} if self.view_region else {}),
                **({"min_view_width_m": self.min_view_width}
                   if self.min_view_width is not None else {})}

    @classmethod
    def from_dict(cls, d: dict, image_size: ImageSize, where: str) -> "CameraPosition":
        """Validate and convert one position's YAML form; ValueError naming ``where``."""
        def pair(key: str) -> tuple[float, float]:
            v = np.asarray(d.get(key), dtype=np.float64)
            if v.shape != (2,) or not np.all(np.isfinite(v)) or v[0] > v[1]:
                raise ValueError(f"{where}: {key} must be [low, high], got {d.get(key)!r}")
            return float(v[0]), float(v[1])

        def vec3(key: str) -> np.ndarray:
            v = np.asarray(d.get(key), dtype=np.float64)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{where}: {key} must be [x, y, z], got {d.get(key)!r}")
            v.setflags(write=False)
            return v

        pan, tilt, roll, focal = (pair(k) for k in _RANGES)
        std = vec3("center_std_m")
        if np.any(std < 0) or focal[0] <= 0:
            raise ValueError(f"{where}: std and focal length must be positive")
        region = d.get("view_region_m")
        if region is not None:
            r = np.asarray(region, dtype=np.float64)
            if r.shape != (4,) or not np.all(np.isfinite(r)) or r[0] >= r[2] or r[1] >= r[3]:
                raise ValueError(f"{where}: view_region_m must be [x0, y0, x1, y1] "
                                 f"with x0 < x1 and y0 < y1, got {region!r}")
            region = tuple(float(v) for v in r)
        width, share = (_positive(d.get(k, default), k, where)
                        for k, default in (("min_view_width_m", None), ("share", 1.0)))
        name = d.get("name", "main")
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where}: a position's name must be a non-empty string")
        return cls(name, image_size, vec3("center_mean_m"), std, tuple(np.radians(pan)),
                   tuple(np.radians(tilt)), tuple(np.radians(roll)), focal, region, width,
                   share, str(d.get("about", "")))


def _positive(value, key: str, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not np.isfinite(value) or value <= 0:
        raise ValueError(f"{where}: {key} must be a positive number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class VenuePrior:
    """A sport's broadcast camera positions: where a database's poses are drawn from."""

    name: str
    sport: str
    image_size: ImageSize
    positions: tuple[CameraPosition, ...]

    @property
    def main(self) -> CameraPosition:
        """The first position: the main camera."""
        return self.positions[0]

    @property
    def position_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.positions)

    def counts(self, n: int) -> np.ndarray:
        """(positions,) poses of each position in ``n`` draws: their shares of n, rounded by
        largest remainder (so they add up to n)."""
        share = np.array([p.share for p in self.positions])
        exact = n * share / share.sum()
        k = np.floor(exact).astype(int)
        k[np.argsort(k - exact, kind="stable")[:n - k.sum()]] += 1
        return k

    def sample_positions(self, n: int, seed: int = 0) -> tuple[CameraBatch, np.ndarray]:
        """``n`` cameras, each position's share drawn from its own stream of ``seed`` (the
        first position's is ``seed`` itself, so a one-position prior draws as that position
        does), and (n,) the index of each camera's position."""
        parts = [p.sample(int(k), seed if i == 0 else [seed, i])
                 for i, (p, k) in enumerate(zip(self.positions, self.counts(n))) if k]
        which = np.repeat(np.arange(len(self.positions)), self.counts(n))
        return CameraBatch.from_array(np.concatenate([b.as_array() for b in parts]),
                                      self.image_size), which

    def sample(self, n: int, seed: int = 0) -> CameraBatch:
        """``n`` cameras from every position by share (:meth:`sample_positions`)."""
        return self.sample_positions(n, seed)[0]

    def pick(self, rng: np.random.Generator) -> CameraPosition:
        """One position drawn with probability its share (for drawing single cameras)."""
        share = np.array([p.share for p in self.positions])
        return self.positions[int(rng.choice(len(share), p=share / share.sum()))]

    def position_of(self, centers: np.ndarray,
                    field_size: tuple[float, float] | None = None) -> np.ndarray:
        """(n,) index of the position nearest each camera centre (n, 3) m, by the distance
        in units of the position's spread (std, at least 1 m); with the field's (length,
        width) m, a centre's half-turned twin (L - x, W - y, z) counts too."""
        c = np.atleast_2d(np.asarray(centers, dtype=np.float64))
        mean = np.array([p.center_mean for p in self.positions])
        std = np.maximum(np.array([p.center_std for p in self.positions]), 1.0)

        def spread(x: np.ndarray) -> np.ndarray:
            return (((x[:, None, :] - mean[None]) / std[None]) ** 2).sum(axis=2)

        d = spread(c)
        if field_size is not None:
            d = np.minimum(d, spread(np.column_stack([field_size[0] - c[:, 0],
                                                      field_size[1] - c[:, 1], c[:, 2]])))
        return d.argmin(axis=1)

    @property
    def max_roll(self) -> float:
        """rad: the largest |roll| any position draws."""
        return max(abs(r) for p in self.positions for r in p.roll_range)

    def with_positions(self, positions: list[CameraPosition]) -> "VenuePrior":
        """This prior with other positions (e.g. one of them, at a surveyed centre)."""
        return replace(self, positions=tuple(positions))

    def at_center(self, position: str | None = None,
                  center: np.ndarray | None = None) -> "VenuePrior":
        """This prior with one position (``position``, default the main one) whose centre
        is pinned at ``center`` m (default its mean): a database of one camera centre."""
        p = self.positions[self.position_names.index(position)] if position else self.main
        c = p.center_mean if center is None else np.asarray(center, dtype=np.float64)
        return self.with_positions([replace(p, center_mean=c, center_std=np.zeros(3))])

    def to_dict(self) -> dict:
        """The YAML form (degrees for angles), e.g. to store with a database."""
        return {"name": self.name, "sport": self.sport, "image_size": list(self.image_size),
                "positions": [p.to_dict() for p in self.positions]}

    @classmethod
    def from_dict(cls, d: dict, name: str) -> "VenuePrior":
        """Validate and convert the YAML form; raises ValueError naming what is wrong."""
        if not isinstance(d, dict) or not isinstance(d.get("sport"), str):
            raise ValueError(f"prior {name!r}: needs a mapping with a 'sport' name")
        size = d.get("image_size")
        if (not isinstance(size, list) or len(size) != 2
                or not all(isinstance(s, int) and s > 0 for s in size)):
            raise ValueError(f"prior {name!r}: image_size must be [width, height] px")
        entries = d.get("positions", [{}])
        if not isinstance(entries, list) or not entries \
                or not all(isinstance(e, dict) for e in entries):
            raise ValueError(f"prior {name!r}: positions must be a non-empty list of mappings")
        own = ("name", "about") if "positions" in d else ("name",)  # a file of one position
        defaults = {k: v for k, v in d.items() if k in _POSITION_KEYS and k not in own}
        positions = tuple(CameraPosition.from_dict({**defaults, **e}, (size[0], size[1]),
                                                   f"prior {name!r} position {i}")
                          for i, e in enumerate(entries))
        names = [p.name for p in positions]
        if len(set(names)) != len(names):
            raise ValueError(f"prior {name!r}: position names must differ, got {names}")
        return cls(name, d["sport"], (size[0], size[1]), positions)


def view_widths(focal_length: np.ndarray, aim: np.ndarray, center: np.ndarray,
                image_size: ImageSize) -> np.ndarray:
    """(n,) m: the ground width the picture's centre row spans at the aim point,
    |aim - C| * image width / f (exact for a level horizon), for focal lengths (n,) px, aim
    points (n, 2) and centres (n, 3) m in the field frame; NaN where the axis misses the
    ground."""
    ground = np.column_stack([aim, np.zeros(len(aim))])
    return np.linalg.norm(ground - center, axis=1) * image_size[0] / focal_length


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
