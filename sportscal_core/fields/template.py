"""Field templates: the painted markings of a playing area, read from JSON data files.

Frame (see DESIGN.md): field frame, metres, Z = 0. Origin at the near-left corner of the playing
area (near long side = the one nearest the main camera), X along the near long side to the right,
Y across the field away from the camera. The playing area is [0, L] x [0, W].

Data format (``data/<sport>.json``; plain data, never evaluated)::

    {"sport": str, "about": str (sources of the numbers),
     "default_length_m": float, "default_width_m": float,
     "line_width_m": float,                       # sport default painted width
     "surface": {"margin_ends_m": float,          # surface beyond the end lines (X)
                 "margin_sides_m": float,         # surface beyond the long sides (Y)
                 "corner_radius_m": float},       # rounded corners of the surface outline
     "markings": [primitive, ...]}

A coordinate is a number ``b`` (metres) or ``[a, b]`` meaning ``a * L + b`` for x and ``a * W + b``
for y. A point is ``[x, y]``. Primitives (optional ``name``, optional ``line_width_m``):

- ``{"type": "line", "p0": point, "p1": point}``
- ``{"type": "arc", "center": point, "radius_m": r, "start_deg": a0, "end_deg": a1}``
  (counter-clockwise from a0 to a1, angles from +X towards +Y, 0 < a1 - a0 <= 360)
- ``{"type": "circle", "center": point, "radius_m": r}``
- ``{"type": "spot", "center": point, "radius_m": r}``: a painted disk of radius r, stored as a
  circle of radius r/2 with line width r (so a renderer drawing the polyline fills the disk).
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np

#: Arc sampling: chord sagitta at most this (m) and angular step at most MAX_ARC_STEP_DEG.
MAX_SAGITTA_M = 0.002
MAX_ARC_STEP_DEG = 1.0

_DATA = resources.files(__package__) / "data"


@dataclass(frozen=True, eq=False)
class FieldTemplate:
    """Markings of one field, in field metres on Z = 0. Arrays are read-only.

    ``polylines[i]`` is a (K, 2) float64 array (arcs sampled finely, straight lines as their two
    endpoints, circles closed by repeating the first point); ``line_widths[i]`` its painted width
    in metres; ``surface`` the (M, 2) closed outline (first point not repeated) of the playing
    surface (grass, floor, ice), counter-clockwise; ``net`` (tennis, volleyball) the net over
    X = length / 2 as (height at the posts, posts' distance outside the sidelines), metres:
    not a marking, but the long line across a camera's picture that no marking explains;
    ``goals`` (soccer, ice hockey) the two goals as (width, height, depth behind the goal
    line, goal line's distance from the end), metres: their posts, bar and net fill the
    picture of a camera behind the goal with edges that are not markings either.
    """

    sport: str
    length: float
    width: float
    polylines: tuple[np.ndarray, ...]
    line_widths: np.ndarray
    surface: np.ndarray
    net: tuple[float, float] | None = None
    goals: tuple[float, float, float, float] | None = None

    def structures(self) -> list[np.ndarray]:
        """Corners (K, 3) field m of each solid thing on the field that is not a marking:
        the net's outline (4), each goal's box from its mouth to the back of its net (8)."""
        out = [] if self.net is None else [self.net_corners()]
        if self.goals is not None:
            width, height, depth, inset = self.goals
            y0, y1 = (self.width - width) / 2.0, (self.width + width) / 2.0
            for x, back in ((inset, inset - depth), (self.length - inset,
                                                     self.length - inset + depth)):
                out.append(np.array([[gx, gy, gz] for gx in (x, back) for gy in (y0, y1)
                                     for gz in (0.0, height)]))
        return out

    def net_corners(self) -> np.ndarray | None:
        """(4, 3) field points (m) of the net's outline: post feet, then post tops; None
        without a net."""
        if self.net is None:
            return None
        height, out = self.net
        x, y0, y1 = self.length / 2.0, -out, self.width + out
        return np.array([[x, y0, 0.0], [x, y1, 0.0], [x, y1, height], [x, y0, height]])

    def segments(self) -> np.ndarray:
        """(S, 2, 2) every consecutive point pair of every polyline, field metres."""
        return np.concatenate([np.stack([p[:-1], p[1:]], axis=1) for p in self.polylines])

    def sample_points(self, spacing_m: float) -> np.ndarray:
        """(N, 2) points along all markings, consecutive points on a polyline at most
        ``spacing_m`` apart; includes every polyline vertex; ordered polyline by polyline."""
        return self.sample_points_with_ids(spacing_m)[0]

    def sample_points_with_ids(self, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`sample_points` and, for each point, the index of its polyline (N,)."""
        if not (spacing_m > 0 and math.isfinite(spacing_m)):
            raise ValueError(f"spacing_m must be a positive finite number, got {spacing_m!r}")
        seg = self.segments()
        d = seg[:, 1] - seg[:, 0]
        n = np.maximum(1, np.ceil(np.hypot(d[:, 0], d[:, 1]) / spacing_m)).astype(np.int64)
        last = np.zeros(len(seg), dtype=np.int64)
        last[np.cumsum([len(p) - 1 for p in self.polylines]) - 1] = 1   # also emit the end point
        count = n + last
        idx = np.repeat(np.arange(len(seg)), count)
        k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        t = (k / n[idx])[:, None]
        owner = np.repeat(np.arange(len(self.polylines)), [len(p) - 1 for p in self.polylines])
        return seg[idx, 0] + t * d[idx], owner[idx]

    @property
    def rectangle(self) -> np.ndarray:
        """(4, 2) corners of the playing area [0, L] x [0, W], counter-clockwise from the origin."""
        return _ro(np.array([[0.0, 0.0], [self.length, 0.0], [self.length, self.width], [0.0, self.width]]))


@functools.lru_cache(maxsize=1)
def available_sports() -> tuple[str, ...]:
    """Sports with a template data file, sorted."""
    return tuple(sorted(f.name[:-5] for f in _DATA.iterdir() if f.name.endswith(".json")))


def load_template(sport: str, length: float | None = None, width: float | None = None) -> FieldTemplate:
    """Template of ``sport`` for a playing area of ``length`` x ``width`` metres (defaults from the
    data file). Cached per arguments. Raises ValueError for an unknown sport, a bad size, or a
    malformed data file (with its path and the reason)."""
    known = available_sports()
    if sport not in known:
        raise ValueError(f"unknown sport {sport!r}; known sports: {', '.join(known)}")
    spec = _read_spec(sport)
    L = spec["default_length_m"] if length is None else length
    W = spec["default_width_m"] if width is None else width
    for name, v in (("length", L), ("width", W)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive finite number of metres, got {v!r}")
    return _build(sport, float(L), float(W))


# ------------------------------------------------------------------------------------------ internals

def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def arc_points(center: np.ndarray, radius: float, start_deg: float, end_deg: float) -> np.ndarray:
    """(K, 2) points on an arc (CCW from start to end, degrees), sagitta <= MAX_SAGITTA_M and
    step <= MAX_ARC_STEP_DEG; both ends included."""
    step = math.radians(MAX_ARC_STEP_DEG)
    if radius > MAX_SAGITTA_M:
        step = min(step, 2.0 * math.acos(1.0 - MAX_SAGITTA_M / radius))
    sweep = math.radians(end_deg - start_deg)
    a = math.radians(start_deg) + np.linspace(0.0, sweep, max(1, math.ceil(sweep / step - 1e-9)) + 1)
    return np.asarray(center, dtype=np.float64) + radius * np.stack([np.cos(a), np.sin(a)], axis=1)


class _SpecError(ValueError):
    pass


def _num(v: Any, where: str, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _SpecError(f"{where}: expected a finite number, got {v!r}")
    if (positive and v <= 0) or (nonneg and v < 0):
        raise _SpecError(f"{where}: expected a {'positive' if positive else 'non-negative'} number, got {v!r}")
    return float(v)


def _coord(v: Any, where: str) -> tuple[float, float]:
    """A coordinate as (a, b): value = a * dimension + b."""
    if isinstance(v, list):
        if len(v) != 2:
            raise _SpecError(f"{where}: expected a number or [a, b], got {v!r}")
        return _num(v[0], where), _num(v[1], where)
    return 0.0, _num(v, where)


def _point(v: Any, where: str) -> tuple[tuple[float, float], tuple[float, float]]:
    if not isinstance(v, list) or len(v) != 2:
        raise _SpecError(f"{where}: expected a point [x, y], got {v!r}")
    return _coord(v[0], where + ".x"), _coord(v[1], where + ".y")


_FIELDS = {"line": {"p0", "p1"}, "arc": {"center", "radius_m", "start_deg", "end_deg"},
           "circle": {"center", "radius_m"}, "spot": {"center", "radius_m"}}


def _check_spec(spec: Any, sport: str) -> dict:
    """Validate a parsed data file; returns it with coordinates parsed to (a, b) pairs."""
    if not isinstance(spec, dict):
        raise _SpecError("top level must be an object")
    need = {"sport", "about", "default_length_m", "default_width_m", "line_width_m", "surface", "markings"}
    if missing := need - spec.keys():
        raise _SpecError(f"missing keys: {sorted(missing)}")
    if spec["sport"] != sport:
        raise _SpecError(f"'sport' is {spec['sport']!r} but the file is for {sport!r}")
    out = {k: _num(spec[k], k, positive=True) for k in ("default_length_m", "default_width_m", "line_width_m")}
    surf = spec["surface"]
    if not isinstance(surf, dict):
        raise _SpecError("surface: expected an object")
    out["surface"] = {k: _num(surf.get(k), f"surface.{k}", nonneg=True)
                      for k in ("margin_ends_m", "margin_sides_m", "corner_radius_m")}
    if not isinstance(spec["markings"], list) or not spec["markings"]:
        raise _SpecError("markings: expected a non-empty list")
    prims = []
    for i, m in enumerate(spec["markings"]):
        where = f"markings[{i}]"
        if not isinstance(m, dict) or m.get("type") not in _FIELDS:
            raise _SpecError(f"{where}: expected an object with type in {sorted(_FIELDS)}")
        req = _FIELDS[m["type"]]
        extra = m.keys() - req - {"type", "name", "line_width_m"}
        if missing := req - m.keys():
            raise _SpecError(f"{where}: missing {sorted(missing)}")
        if extra:
            raise _SpecError(f"{where}: unknown keys {sorted(extra)}")
        p: dict[str, Any] = {"type": m["type"]}
        for k in req:
            if k in ("p0", "p1", "center"):
                p[k] = _point(m[k], f"{where}.{k}")
            else:
                p[k] = _num(m[k], f"{where}.{k}", positive=(k == "radius_m"))
        if m["type"] == "arc" and not 0 < p["end_deg"] - p["start_deg"] <= 360:
            raise _SpecError(f"{where}: need 0 < end_deg - start_deg <= 360")
        p["line_width_m"] = _num(m.get("line_width_m", out["line_width_m"]), f"{where}.line_width_m", positive=True)
        prims.append(p)
    out["markings"] = prims
    net = spec.get("net")
    if net is not None:
        if not isinstance(net, dict):
            raise _SpecError("net: expected an object")
        out["net"] = (_num(net.get("height_m"), "net.height_m", positive=True),
                      _num(net.get("posts_outside_m"), "net.posts_outside_m", nonneg=True))
    goals = spec.get("goals")
    if goals is not None:
        if not isinstance(goals, dict):
            raise _SpecError("goals: expected an object")
        out["goals"] = tuple(_num(goals.get(k), f"goals.{k}", positive=k != "inset_m",
                                  nonneg=k == "inset_m")
                             for k in ("width_m", "height_m", "depth_m", "inset_m"))
    return out


@functools.lru_cache(maxsize=None)
def _read_spec(sport: str) -> dict:
    path = _DATA / f"{sport}.json"
    try:
        return _check_spec(json.loads(path.read_text(encoding="utf-8")), sport)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, _SpecError) as e:
        raise ValueError(f"{path}: malformed field template: {e}") from None


def _rounded_rect(x0: float, y0: float, x1: float, y1: float, r: float) -> np.ndarray:
    """(M, 2) CCW outline of a rectangle with corner radius r (first point not repeated)."""
    if r <= 0:
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)
    corners = [((x1 - r, y0 + r), 270.0), ((x1 - r, y1 - r), 0.0), ((x0 + r, y1 - r), 90.0), ((x0 + r, y0 + r), 180.0)]
    return np.concatenate([arc_points(np.array(c), r, a, a + 90.0) for c, a in corners])


@functools.lru_cache(maxsize=64)
def _build(sport: str, L: float, W: float) -> FieldTemplate:
    spec = _read_spec(sport)

    def xy(pt: tuple[tuple[float, float], tuple[float, float]]) -> np.ndarray:
        (ax, bx), (ay, by) = pt
        return np.array([ax * L + bx, ay * W + by])

    polylines, widths = [], []
    for p in spec["markings"]:
        w = p["line_width_m"]
        if p["type"] == "line":
            pts = np.stack([xy(p["p0"]), xy(p["p1"])])
        elif p["type"] == "arc":
            pts = arc_points(xy(p["center"]), p["radius_m"], p["start_deg"], p["end_deg"])
        elif p["type"] == "circle":
            pts = arc_points(xy(p["center"]), p["radius_m"], 0.0, 360.0)
        else:  # spot: disk of radius r drawn as a ring of radius r/2 and width r
            pts = arc_points(xy(p["center"]), p["radius_m"] / 2.0, 0.0, 360.0)
            w = p["radius_m"]
        polylines.append(_ro(pts))
        widths.append(w)
    s = spec["surface"]
    me, ms = s["margin_ends_m"], s["margin_sides_m"]
    if 2 * s["corner_radius_m"] > min(L + 2 * me, W + 2 * ms):
        raise ValueError(f"{sport}: {L} x {W} m is too small for its {s['corner_radius_m']} m surface corners")
    surface = _rounded_rect(-me, -ms, L + me, W + ms, s["corner_radius_m"])
    return FieldTemplate(sport=sport, length=L, width=W, polylines=tuple(polylines),
                         line_widths=_ro(np.array(widths)), surface=_ro(surface),
                         net=spec.get("net"), goals=spec.get("goals"))
