"""Ground of a synthetic frame, in the field plane: surface textures (mowed grass, wood, ice,
courts), painted zones, lighting and shadows; which painted line gets which colour; noise tiles.

The ground texture is rendered top-down, in field metres, only for the visible part of the
ground and at the view's resolution (``geometry.render_patch``), then warped into the frame
through ``H_field_to_image``.  It has four channels: BGR *albedo* (flat surface, court and zone
colours, brush marks, colour noise) and a *shade* channel (brightness multiplier, ``SHADE_ONE`` =
1.0) holding everything that modulates brightness: low-frequency blotches, the lighting gradient,
mowing stripes or plank tones, floodlight reflections, the players' shadows and the stadium-roof
shadow.  The shade is applied to the ground after the warp and to the painted lines where they
are composited, so shadows (and stripes) darken lines too.
"""
from __future__ import annotations

import dataclasses

import functools
import json
from importlib import resources
from typing import Any, Sequence

import cv2
import numpy as np

from ..fields import FieldTemplate

from .geometry import fill
from .style import FrameStyle

SHADE_ONE = 200
"""Shade-channel value meaning brightness x 1.0 (values up to 255 brighten, 1.275 x)."""

# --------------------------------------------------------------------------- noise tiles

_TILE_SHAPE = (1024, 1536)
NOISE_LEVELS = (1.5, 3.0, 5.0)
"""Noise std levels (grey levels) with a precomputed tile; others round to the nearest."""


@functools.lru_cache(maxsize=len(NOISE_LEVELS))
def _noise_tile(sigma: float) -> np.ndarray:
    """A fixed int16 (h, w, 3) gaussian noise tile of std ``sigma``, the same in every process."""
    g = np.random.default_rng(20240611 + int(round(sigma * 10)))
    t = g.standard_normal(_TILE_SHAPE + (3,), dtype=np.float32) * np.float32(sigma)
    t = np.rint(t).astype(np.int16)
    t.setflags(write=False)
    return t


def noise_crop(rng: np.random.Generator, shape: tuple[int, int], sigma: float) -> np.ndarray:
    """An int16 (h, w, 3) gaussian noise image of std ~``sigma`` (the nearest of
    ``NOISE_LEVELS``): a random window of a fixed tile, so no random numbers per pixel."""
    level = min(NOISE_LEVELS, key=lambda v: abs(v - float(sigma)))
    tile = _noise_tile(level)
    h, w = shape
    th, tw = tile.shape[:2]
    if h > th or w > tw:
        tile = np.tile(tile, (-(-h // th), -(-w // tw), 1))
        th, tw = tile.shape[:2]
    y = int(rng.integers(0, th - h + 1))
    x = int(rng.integers(0, tw - w + 1))
    return tile[y:y + h, x:x + w]


# --------------------------------------------------------------------------- line groups


@functools.lru_cache(maxsize=None)
def marking_names(sport: str) -> tuple[str, ...]:
    """Names of the marking primitives of a sport's template data file, in polyline order."""
    path = resources.files("sportscal_core.fields") / "data" / f"{sport}.json"
    try:
        spec = json.loads(path.read_text(encoding="utf-8"))
        return tuple(str(m.get("name", "")) for m in spec["markings"])
    except (OSError, ValueError, KeyError, TypeError):
        return ()


def line_groups(template: Any, n_colours: int) -> np.ndarray:
    """Colour group (index into ``FrameStyle.line_colours``) of every template polyline.

    Ice hockey: 0 red lines (centre, goal lines, circles, spots, creases), 1 blue lines,
    2 the boards' kick plate.  Basketball with two colours: the centre circle and the
    three-point lines in colour 1.  Everything else: group 0.
    """
    n = len(template.polylines)
    names = marking_names(template.sport)
    g = np.zeros(n, dtype=np.intp)
    if len(names) != n or n_colours <= 1:
        return g
    for i, name in enumerate(names):
        if template.sport == "ice_hockey":
            if "blue line" in name:
                g[i] = 1
            elif "boards" in name:
                g[i] = 2
        elif template.sport == "basketball" and ("centre circle" in name or "three-point" in name):
            g[i] = 1
    return np.minimum(g, n_colours - 1)


_SUBS: dict[tuple[int, int, int], tuple[Any, FieldTemplate | None]] = {}


def sub_template(template: Any, groups: np.ndarray, group: int) -> FieldTemplate | None:
    """The polylines of ``group`` as a template object (cached, so the renderer's per-template
    cache keeps working); None when the group is empty."""
    key = (id(template), group, hash(groups.tobytes()))
    hit = _SUBS.get(key)
    if hit is not None and hit[0] is template:
        return hit[1]
    idx = np.flatnonzero(groups == group)
    sub = None
    if len(idx):
        widths = np.broadcast_to(np.asarray(template.line_widths, float).reshape(-1), (len(groups),))
        sub = dataclasses.replace(template, polylines=tuple(template.polylines[i] for i in idx),
                                  line_widths=np.ascontiguousarray(widths[idx]))
    if len(_SUBS) > 64:
        _SUBS.clear()
    _SUBS[key] = (template, sub)
    return sub


# --------------------------------------------------------------------------- zones


def _names_index(sport: str, needle: str) -> list[int]:
    return [i for i, n in enumerate(marking_names(sport)) if needle in n]


def zones(template: Any, style: FrameStyle) -> list[tuple[np.ndarray, tuple]]:
    """Painted areas (field polygon (k, 2), BGR colour), drawn in order over the surface."""
    L, W = template.length, template.width
    out: list[tuple[np.ndarray, tuple]] = []
    rect = np.array([[0, 0], [L, 0], [L, W], [0, W]], dtype=np.float64)
    if style.court_colour is not None:
        out.append((rect, style.court_colour))
    zc = style.zone_colours
    if template.sport == "basketball" and len(zc) >= 3:
        # three-point area: the rectangle up to the end of the straight lines plus the disk of
        # the arc (6.75 m around the basket), clipped to the court; key 5.8 x 4.9 m; centre circle
        tm = np.arcsin(np.clip((W / 2 - 0.9) / 6.75, 0.0, 1.0))
        t = np.linspace(-tm, tm, 41)
        for x0, sgn in ((0.0, 1.0), (L, -1.0)):
            bx = x0 + sgn * 1.575
            arc = np.column_stack([bx + sgn * 6.75 * np.cos(t), W / 2 + 6.75 * np.sin(t)])
            out.append((np.vstack([[x0, 0.9], arc, [x0, W - 0.9]]), zc[2]))
        for x0, sgn in ((0.0, 1.0), (L, -1.0)):
            key = np.array([[x0, W / 2 - 2.45], [x0 + sgn * 5.8, W / 2 - 2.45],
                            [x0 + sgn * 5.8, W / 2 + 2.45], [x0, W / 2 + 2.45]])
            out.append((key, zc[0]))
        a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
        out.append((np.column_stack([L / 2 + 1.8 * np.cos(a), W / 2 + 1.8 * np.sin(a)]), zc[1]))
    elif template.sport == "ice_hockey" and len(zc) >= 1:
        names = marking_names(template.sport)
        if len(names) == len(template.polylines):
            for side in ("left", "right"):
                pts = [template.polylines[i] for i in _names_index(template.sport, f"{side} goal crease")]
                if pts:
                    hull = cv2.convexHull(np.concatenate(pts).astype(np.float32)).reshape(-1, 2)
                    out.append((hull.astype(np.float64), zc[0]))
    return out


# --------------------------------------------------------------------------- ground texture


class GroundTexture:
    """Renders the 4-channel ground texture (see module doc) for any field-plane region.

    All random choices (stripe borders, plank tones, low-frequency maps, noise windows) are
    drawn from ``rng`` when the object is built; ``__call__`` is then deterministic.
    """

    def __init__(self, template: Any, style: FrameStyle, rng: np.random.Generator,
                 extent: tuple[float, float, float, float],
                 shadows: Sequence[np.ndarray] = ()) -> None:
        self.t = template
        self.s = style
        self.extent = extent
        self.shadows = list(shadows)
        self.zones = zones(template, style)
        L, W = template.length, template.width
        ex0, ex1, ey0, ey1 = extent
        # low-frequency brightness (field-anchored grid, 6 m cells) and a linear gradient
        self.cell = 6.0
        gx = int(np.ceil((ex1 - ex0) / self.cell)) + 2
        gy = int(np.ceil((ey1 - ey0) / self.cell)) + 2
        self.blotch = (1.0 + style.light_blotch * rng.standard_normal((gy, gx))).astype(np.float32)
        self.refl = None
        if style.reflection > 0:  # floodlight reflections: a few bright soft spots
            r = np.zeros((gy, gx), np.float32)
            for _ in range(int(rng.integers(2, 7))):
                r[int(rng.integers(0, gy)), int(rng.integers(0, gx))] = 1.0
            r = cv2.GaussianBlur(r, (0, 0), 1.2)
            self.refl = (style.reflection * r / max(float(r.max()), 1e-6)).astype(np.float32)
        # stripes
        self.stripe_bounds = None
        if style.surface_kind == "grass" and style.stripe_pattern != "none":
            span = max(ex1 - ex0, ey1 - ey0) * 1.5
            n = int(span / (style.stripe_width_m * (1 - style.stripe_jitter * 0.99))) + 4
            w = style.stripe_width_m * (1 + style.stripe_jitter * rng.uniform(-1, 1, n))
            start = (L / 2 if style.stripe_axis == 0 else W / 2) - span / 2
            self.stripe_bounds = start + np.concatenate([[0.0], np.cumsum(w)])
            alt = np.where(np.arange(n + 1) % 2 == 0, 1.0, -1.0)
            self.stripe_gain = (1 + 0.5 * style.stripe_contrast * alt *
                                (1 + 0.25 * rng.uniform(-1, 1, n + 1))).astype(np.float32)
            w2 = style.stripe_width_m * (1 + style.stripe_jitter * rng.uniform(-1, 1, n))
            start2 = (W / 2 if style.stripe_axis == 0 else L / 2) - span / 2
            self.stripe_bounds2 = start2 + np.concatenate([[0.0], np.cumsum(w2)])
        # wood planks
        if style.surface_kind == "wood":
            self.plank_tone = (1 + 0.07 * rng.standard_normal(4096)).astype(np.float32)
            self.plank_off = rng.uniform(0, style.plank_length_m, 4096)
        # clay / ice: brush marks and scratches (field-anchored lines)
        self.marks = []
        if style.surface_kind in ("clay", "ice"):
            m = int(rng.integers(40, 120))
            p0 = np.column_stack([rng.uniform(-2, L + 2, m), rng.uniform(-2, W + 2, m)])
            ang = rng.uniform(0, np.pi, m) if style.surface_kind == "ice" else \
                rng.normal(0, 0.15, m) + (0 if rng.random() < 0.5 else np.pi / 2)
            ln = rng.uniform(0.5, 4.0, m)
            self.marks = [(p0, p0 + ln[:, None] * np.column_stack([np.cos(ang), np.sin(ang)]),
                           rng.uniform(-1, 1, m))]
        self.rng_noise = np.random.default_rng(rng.integers(2**63))
        self.grad_dir = np.array([np.cos(style.light_angle), np.sin(style.light_angle)])
        self.grad_scale = style.light_gradient / max(L, W)
        self.centre = np.array([L / 2, W / 2])
        self.roof = self._roof_polygon() if style.roof_shadow < 1.0 else None

    def _roof_polygon(self) -> np.ndarray:
        """Field polygon of the roof shadow: everything beyond an edge line crossing the pitch
        (with an optional step), on the far side of it."""
        s = self.s
        L, W = self.t.length, self.t.width
        frac, ang, step = s.roof_shadow_edge
        big = 4 * max(L, W) + 200
        c = np.array([L / 2, frac * W])
        d = np.array([np.cos(ang), np.sin(ang)])
        n = np.array([-d[1], d[0]])  # towards the far side (for |ang| < pi / 2)
        if step == 0:
            return np.array([c - big * d, c + big * d, c + big * d + big * n, c - big * d + big * n])
        # a step in the edge (roof sections of different depth): the part right of c is offset
        c2 = c + step * n
        return np.array([c - big * d, c, c2, c2 + big * d, c2 + big * d + big * n, c - big * d + big * n])

    def __call__(self, a0: float, b0: float, ppm: float, tw: int, th: int) -> np.ndarray:
        s, t = self.s, self.t
        X = ((np.arange(tw, dtype=np.float32) + np.float32(0.5)) / np.float32(ppm)) + np.float32(a0)
        Y = ((np.arange(th, dtype=np.float32) + np.float32(0.5)) / np.float32(ppm)) + np.float32(b0)
        A = np.array([[ppm, 0, -a0 * ppm - 0.5], [0, ppm, -b0 * ppm - 0.5]], dtype=np.float64)

        def tex_pts(p: np.ndarray) -> np.ndarray:  # field metres -> texel index coordinates
            return np.asarray(p, dtype=np.float64) @ A[:, :2].T + A[:, 2]

        # ---- albedo: surround, surface, court, zones (flat colours), marks, colour noise
        layer = np.empty((th, tw, 3), np.uint8)
        layer[:] = np.asarray(s.surround_colour, np.float64)
        fill(layer, tex_pts(t.surface), tuple(float(c) for c in s.surface_colour))
        for poly, col in self.zones:
            fill(layer, tex_pts(poly), tuple(float(c) for c in col))
        if self.marks:  # brush marks / scratches, faint
            th_px = max(1, int(round(0.03 * ppm)))
            base = np.asarray(s.surface_colour, np.float64)
            for p0, p1, sign in self.marks:
                q0, q1 = tex_pts(p0).astype(int).tolist(), tex_pts(p1).astype(int).tolist()
                for a, b, sg in zip(q0, q1, sign.tolist()):
                    col = tuple(float(v) for v in np.clip(base + 10.0 * sg, 0, 255))
                    cv2.line(layer, tuple(a), tuple(b), col, th_px, cv2.LINE_8)
        if s.texture_noise > 0:
            cv2.add(layer, noise_crop(self.rng_noise, (th, tw), s.texture_noise), dst=layer,
                    dtype=cv2.CV_8U)
        # ---- shade: blotches x linear gradient x stripes / planks (+ reflections),
        # players' shadows, then the roof shadow over them (no sun shadows in the shade)
        ex0, _, ey0, _ = self.extent
        Ab = np.array([[ppm * self.cell, 0, (ex0 - a0) * ppm - 0.5],
                       [0, ppm * self.cell, (ey0 - b0) * ppm - 0.5]], dtype=np.float64)
        m = cv2.warpAffine(self.blotch, Ab, (tw, th), flags=cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_REPLICATE)
        gs = np.float32(self.grad_scale)
        gxv = (X - np.float32(self.centre[0])) * (gs * np.float32(self.grad_dir[0]))
        gyv = (Y - np.float32(self.centre[1])) * (gs * np.float32(self.grad_dir[1]))
        m *= (gxv[None, :] + gyv[:, None]) + np.float32(1.0)
        if self.refl is not None:
            m += cv2.warpAffine(self.refl, Ab, (tw, th), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_REPLICATE)
        pattern = None
        if self.stripe_bounds is not None:
            pattern = self._stripes(X, Y)
        elif s.surface_kind == "wood":
            pattern = self._planks(X, Y, ppm)
        if pattern is not None:
            smask = np.zeros((th, tw), np.uint8)
            fill(smask, tex_pts(t.surface), 1)
            m *= np.where(smask > 0, pattern, np.float32(1.0))
        if self.shadows or self.roof is not None:
            sh = np.ones((th, tw), np.float32)
            if self.shadows:
                fill(sh, [tex_pts(p) for p in self.shadows], float(s.player_shadow))
            if self.roof is not None:
                fill(sh, tex_pts(self.roof), float(s.roof_shadow))
            m *= sh
        shade = cv2.convertScaleAbs(m, alpha=SHADE_ONE)
        return cv2.merge([*cv2.split(layer), shade])

    def _stripes(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        s = self.s
        gain = self.stripe_gain
        if s.stripe_pattern == "diagonal":
            u = X[None, :] * np.float32(np.cos(s.stripe_angle)) + Y[:, None] * np.float32(np.sin(s.stripe_angle))
            k = np.floor((u - np.float32(self.stripe_bounds[0])) * np.float32(1.0 / s.stripe_width_m)).astype(np.intp)
            return gain[np.clip(k, 0, len(gain) - 1)]
        along, across = (X, Y) if s.stripe_axis == 0 else (Y, X)
        i = np.clip(np.searchsorted(self.stripe_bounds, along), 0, len(gain) - 1)
        if s.stripe_pattern == "straight":
            v = gain[i]
            return v[None, :] if s.stripe_axis == 0 else v[:, None]
        j = np.searchsorted(self.stripe_bounds2, across) % 2
        pa = (i % 2).astype(np.int8)
        pb = j.astype(np.int8)
        par = (pa[None, :] ^ pb[:, None]) if s.stripe_axis == 0 else (pa[:, None] ^ pb[None, :])
        lo, hi = np.float32(1 - 0.5 * s.stripe_contrast), np.float32(1 + 0.5 * s.stripe_contrast)
        return np.where(par > 0, lo, hi)

    def _planks(self, X: np.ndarray, Y: np.ndarray, ppm: float) -> np.ndarray:
        s = self.s
        row = np.floor(Y / np.float32(s.plank_width_m)).astype(np.int32)  # planks along X
        off = self.plank_off[row % 4096].astype(np.float32)
        seg = np.floor((X[None, :] + off[:, None]) * np.float32(1.0 / s.plank_length_m)).astype(np.int32)
        tone = self.plank_tone[((row % 4096)[:, None] * 7919 + seg * 104729) % 4096]
        if ppm * s.plank_width_m >= 3:  # joints between planks, visible when resolved
            frac = (Y / s.plank_width_m) % 1.0
            tone = tone * np.where(frac < 1.0 / (ppm * s.plank_width_m), np.float32(0.85),
                                   np.float32(1.0))[:, None]
        return tone.astype(np.float32)
