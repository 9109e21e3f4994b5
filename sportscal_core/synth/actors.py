"""Things standing on the field: players and officials (upright figures scaled by perspective,
with shadows on the ground) and the sport's furniture (goals, nets, posts, hoops).

Figures are placed on the field plane in metres; their foot point (X, Y, 0) and head point
(X, Y, height) are projected with the camera's P, and the body parts are laid out between the
two projections, so a figure's size, position and lean follow the camera exactly.  Every drawn
part is also drawn into an occluder mask (what hides the painted lines).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from .geometry import SHIFT, fixed, project_points
from .style import FrameStyle, Kit
from .surface import marking_names

_ONE = float(1 << SHIFT)
SKIN = ((170, 190, 230), (140, 170, 215), (100, 135, 185), (70, 95, 140), (45, 60, 95))
HAIR = ((20, 20, 25), (30, 45, 70), (60, 100, 150), (15, 15, 15), (90, 90, 95))


@dataclass(frozen=True)
class Figure:
    """A player or official standing at ``foot`` (field XY, m), ``height`` m tall."""

    role: str
    foot: np.ndarray
    height: float
    kit: Kit
    skin: tuple
    hair: tuple
    stride: float
    arms: tuple[float, float]
    helmet: bool = False
    stick: float = 0.0


def _clip_field(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(p, lo), hi)


def focus_point(camera, template: Any, rng: np.random.Generator) -> np.ndarray:
    """Where the action is: a random point in the lower middle of the image, on the field."""
    w, h = camera.image_size
    uv = np.array([[rng.uniform(0.25, 0.75) * w, rng.uniform(0.45, 0.85) * h]])
    p = camera.back_project(uv)[0]
    lo, hi = np.zeros(2), np.array([template.length, template.width])
    if not np.all(np.isfinite(p)):
        return 0.5 * hi
    return _clip_field(p, lo, hi)


def sample_figures(template: Any, style: FrameStyle, camera, rng: np.random.Generator) -> list[Figure]:
    """Players and officials of ``style.sport``, many of them near the view's focus."""
    L, W = template.length, template.width
    sport = style.sport
    f = focus_point(camera, template, rng)
    spread = 0.13 * max(L, W) * rng.uniform(0.7, 1.3)
    lo, hi = np.array([0.3, 0.3]), np.array([L - 0.3, W - 0.3])
    out: list[Figure] = []
    kits = style.kits

    surface = np.asarray(template.surface, np.float32).reshape(-1, 1, 2)
    centre = np.array([L / 2, W / 2])

    def fig(role: str, p, kit: Kit, tall: tuple[float, float] = (1.70, 1.95), **kw) -> None:
        p = np.asarray(p, float)
        if role in ("player", "goalkeeper", "referee"):  # on the surface (rounded rink corners)
            for _ in range(20):
                if cv2.pointPolygonTest(surface, (float(p[0]), float(p[1])), True) >= 0.4:
                    break
                p = centre + 0.85 * (p - centre)
        out.append(Figure(role, p, float(rng.uniform(*tall)), kit,
                          SKIN[int(rng.integers(0, len(SKIN)))], HAIR[int(rng.integers(0, len(HAIR)))],
                          float(rng.uniform(-0.13, 0.13)),
                          (float(rng.uniform(-0.4, 0.6)), float(rng.uniform(-0.4, 0.6))), **kw))

    def near_focus(n_near: int, n: int, box_lo=lo, box_hi=hi):
        pts = []
        for i in range(n):
            if i < n_near:
                p = f + rng.normal(0, spread, 2)
            else:
                p = rng.uniform(box_lo, box_hi)
            pts.append(_clip_field(p, box_lo, box_hi))
        return pts

    if sport == "soccer":
        for team in (0, 1):
            for p in near_focus(6, 10):
                fig("player", p, kits[team])
            gx = rng.uniform(1.0, 12.0)
            fig("goalkeeper", [gx if team == 0 else L - gx, W / 2 + rng.normal(0, 4)], kits[2 + team])
        fig("referee", _clip_field(f + rng.normal(0, spread * 0.7, 2), lo, hi), kits[4])
        fig("assistant", [rng.uniform(L / 2, L), -rng.uniform(0.4, 1.5)], kits[4])
        fig("assistant", [rng.uniform(0, L / 2), W + rng.uniform(0.4, 1.5)], kits[4])
    elif sport == "volleyball":
        for team, (x0, x1) in enumerate(((0.8, L / 2 - 0.8), (L / 2 + 0.8, L - 0.8))):
            for k in range(6):
                fig("player", [rng.uniform(x0, x1), rng.uniform(0.8, W - 0.8)], kits[team], (1.8, 2.05))
        fig("referee", [L / 2 + rng.normal(0, 0.2), -rng.uniform(1.2, 2.0)], kits[4])
        fig("referee", [L / 2 + rng.normal(0, 0.2), W + rng.uniform(1.2, 2.0)], kits[4])
    elif sport == "basketball":
        for team in (0, 1):
            for p in near_focus(4, 5):
                fig("player", p, kits[team], (1.85, 2.1))
        for _ in range(2):
            fig("referee", _clip_field(f + rng.normal(0, spread, 2), lo, hi), kits[4])
    elif sport == "ice_hockey":
        names = marking_names(template.sport)
        for team in (0, 1):
            for p in near_focus(3, 5):
                fig("player", p, kits[team], (1.75, 1.95), helmet=True, stick=float(rng.uniform(-1, 1)))
            gx = 4.0 if names else 4.0
            fig("goalkeeper", [gx + 0.8 if team == 0 else L - gx - 0.8, W / 2 + rng.normal(0, 0.5)],
                kits[2 + team], (1.75, 1.9), helmet=True, stick=0.5)
        for _ in range(2):
            fig("referee", _clip_field(f + rng.normal(0, spread, 2), lo, hi), kits[4], helmet=True)
    elif sport == "tennis":
        fig("player", [-rng.uniform(0.3, 3.0), rng.uniform(0.5, W - 0.5)], kits[0])
        fig("player", [L + rng.uniform(0.3, 3.0), rng.uniform(0.5, W - 0.5)], kits[1])
        fig("umpire", [L / 2, -rng.uniform(1.5, 2.5)], kits[4])
    return out[: max(0, style.n_players + 2)]


def shadow_polygons(figures: list[Figure], style: FrameStyle) -> list[np.ndarray]:
    """Field-plane polygons of the figures' shadows (elongated away from the sun)."""
    if style.player_shadow >= 1.0:
        return []
    d = -np.array([np.cos(style.sun_azimuth), np.sin(style.sun_azimuth)])
    n = np.array([-d[1], d[0]])
    t = np.linspace(0, 2 * np.pi, 20, endpoint=False)
    out = []
    for fg in figures:
        ln = fg.height / np.tan(style.sun_elevation)
        c = fg.foot + d * (0.5 * ln)
        a, b = 0.5 * ln + 0.12, 0.22
        out.append(c + np.outer(a * np.cos(t), d) + np.outer(b * np.sin(t), n))
    return out


# --------------------------------------------------------------------------- drawing


def _identity(c) -> tuple:
    return tuple(float(v) for v in c)


class Painter:
    """Draws primitives into the frame and (for opaque ones) into the occluder mask; colours go
    through ``cmap`` (the camera's colour curve) first."""

    def __init__(self, img: np.ndarray, occ: np.ndarray, cmap=None) -> None:
        self.img, self.occ = img, occ
        self.cmap = cmap or _identity

    @staticmethod
    def _pt(p) -> tuple[int, int]:
        return int(round((p[0] - 0.5) * _ONE)), int(round((p[1] - 0.5) * _ONE))

    def line(self, a, b, colour, width: float, occlude: bool = True) -> None:
        t = max(1, int(round(width)))
        pa, pb = self._pt(a), self._pt(b)
        if max(abs(v) for v in pa + pb) > 2**26:
            return
        cv2.line(self.img, pa, pb, self.cmap(colour), t, cv2.LINE_AA, SHIFT)
        if occlude:
            cv2.line(self.occ, pa, pb, 255, t, cv2.LINE_8, SHIFT)

    def blend_poly(self, pts, colour, alpha: float) -> None:
        """Translucent fill (nets): not an occluder."""
        p = np.asarray(pts, dtype=np.float64) - 0.5
        h, w = self.img.shape[:2]
        x0, y0 = np.maximum(np.floor(p.min(axis=0)).astype(int), 0)
        x1, y1 = np.minimum(np.ceil(p.max(axis=0)).astype(int) + 1, [w, h])
        if x1 <= x0 or y1 <= y0:
            return
        m = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillPoly(m, [fixed(p - [x0, y0])], 255, cv2.LINE_AA, SHIFT)
        roi = self.img[y0:y1, x0:x1]
        a = (m.astype(np.float32) * np.float32(alpha / 255.0))[:, :, None]
        col = np.asarray(self.cmap(colour), np.float32)
        roi[:] = (roi * (1 - a) + col * a).astype(np.uint8)


def figure_pixels(P: np.ndarray, fg: Figure) -> tuple[np.ndarray, np.ndarray, float]:
    """(foot pixel, head-top pixel, depth) of a figure (continuous pixel coordinates)."""
    X = np.array([[fg.foot[0], fg.foot[1], 0.0], [fg.foot[0], fg.foot[1], fg.height]])
    uv, z = project_points(P, X)
    return uv[0], uv[1], float(z.min())


def draw_figure(img: np.ndarray, occ: np.ndarray, P: np.ndarray, fg: Figure, cmap=None,
                light: float = 1.0) -> bool:
    """One upright figure (boots, legs, shorts, shirt, arms, head with hair or helmet) between
    its projected foot and head points; the pixels it changes become occluders.  Returns
    whether anything was drawn."""
    F, T, z = figure_pixels(P, fg)
    if z <= 0.5 or not (np.all(np.isfinite(F)) and np.all(np.isfinite(T))):
        return False
    up = T - F
    hp = float(np.hypot(*up))
    h, w = img.shape[:2]
    if hp < 2.0 or hp > 4 * h or F[0] < -hp or F[0] > w + hp or F[1] < -1 or T[1] > h + 1:
        return False
    u = up / hp
    n = np.array([-u[1], u[0]])
    if n[0] < 0:
        n = -n
    cm = cmap or _identity
    kit = fg.kit

    def c(col) -> tuple:
        return cm(tuple(min(255.0, v * light) for v in col))

    s, (a0, a1) = fg.stride, fg.arms
    far = hp < 10
    if far:  # far away: a body on two strokes and a head
        hl = [(0.02, -0.04 + 0.5 * s), (0.45, -0.03), (0.02, 0.04 - 0.5 * s), (0.45, 0.03),
              (0.45, -0.12), (0.45, 0.12), (0.82, 0.13), (0.82, -0.13), (0.91, 0.0)]
    else:
        hl = [(0.47, -0.06), (0.47, 0.06), (0.04, -0.05 + s), (0.04, 0.05 - s),            # 0-3
              (0.40, -0.125), (0.40, 0.125), (0.54, 0.12), (0.54, -0.12),                 # 4-7
              (0.79, -0.13), (0.64, -(0.17 + 0.05 * a0)), (0.50 + 0.12 * a0, -(0.16 + 0.12 * abs(a0))),
              (0.79, 0.13), (0.64, 0.17 + 0.05 * a1), (0.50 + 0.12 * a1, 0.16 + 0.12 * abs(a1)),
              (0.52, -0.12), (0.52, 0.12), (0.82, 0.14), (0.82, -0.14),                   # 14-17
              (0.52, 0.06), (0.52, 0.12), (0.82, 0.14), (0.82, 0.07),                     # 18-21
              (0.82, 0.0), (0.87, 0.0), (0.925, 0.0), (0.955 if not fg.helmet else 0.945, 0.0),
              (0.55, 0.2), (0.0, 0.2 + 0.35 * fg.stick),                                  # 26-27
              (0.255, -0.055 + 0.5 * s), (0.255, 0.055 - 0.5 * s),                        # knees 28-29
              (0.03, -0.1 + s), (0.03, 0.1 - s)]                                          # toes 30-31
    hl = np.asarray(hl, dtype=np.float64)
    pts = F + np.outer(hl[:, 0] * hp, u) + np.outer(hl[:, 1] * hp, n)
    q = [tuple(v) for v in np.rint((pts - 0.5) * _ONE).astype(np.int64).tolist()]
    x0 = max(0, int(np.floor(pts[:, 0].min() - 0.12 * hp - 2)))
    x1 = min(w, int(np.ceil(pts[:, 0].max() + 0.12 * hp + 2)))
    y0 = max(0, int(np.floor(pts[:, 1].min() - 0.12 * hp - 2)))
    y1 = min(h, int(np.ceil(pts[:, 1].max() + 0.12 * hp + 2)))
    if x1 <= x0 or y1 <= y0:
        return False
    before = img[y0:y1, x0:x1].copy()
    AA, S = cv2.LINE_AA, SHIFT

    def ln(i: int, j: int, col, width: float) -> None:
        cv2.line(img, q[i], q[j], col, max(1, int(round(width))), AA, S)

    def poly(idx, col) -> None:
        cv2.fillConvexPoly(img, np.array([q[i] for i in idx], np.int32), col, AA, S)

    def disk(i: int, r: float, col) -> None:
        cv2.circle(img, q[i], max(1, int(round(r * _ONE))), col, -1, AA, S)

    shirt, skin = c(kit.shirt), c(fg.skin)
    if far:
        socks = c(kit.socks)
        ln(0, 1, socks, 0.075 * hp)
        ln(2, 3, socks, 0.075 * hp)
        poly((4, 5, 6, 7), shirt)
        disk(8, max(0.8, 0.07 * hp), skin)
    else:
        socks, shorts, boot = c(kit.socks), c(kit.shorts), cm((20, 20, 20))
        legw = 0.075 * hp
        for hip, knee, an, toe in ((0, 28, 2, 30), (1, 29, 3, 31)):
            ln(hip, knee, skin, legw)
            ln(knee, an, socks, legw)
            ln(an, toe, boot, 0.05 * hp)
        poly((4, 5, 6, 7), shorts)
        for sh_, el, hd in ((8, 9, 10), (11, 12, 13)):
            ln(sh_, el, shirt, 0.07 * hp)
            ln(el, hd, skin, 0.055 * hp)
        poly((14, 15, 16, 17), shirt)
        poly((18, 19, 20, 21), tuple(v * 0.82 for v in shirt))
        if fg.stick:
            ln(26, 27, cm((25, 25, 25)), 0.03 * hp)
        ln(22, 23, skin, 0.06 * hp)
        disk(24, 0.068 * hp, skin)
        if fg.helmet:
            disk(25, 0.07 * hp, shirt if fg.role != "referee" else cm((20, 20, 20)))
        else:
            disk(25, 0.055 * hp, c(fg.hair))
    changed = np.any(img[y0:y1, x0:x1] != before, axis=2)
    occ[y0:y1, x0:x1][changed] = 255
    return True


# --------------------------------------------------------------------------- furniture


@dataclass(frozen=True)
class Rod:
    """A 3-D rod (post, bar) of diameter ``d`` m from ``a`` to ``b`` (field metres)."""

    a: np.ndarray
    b: np.ndarray
    d: float
    colour: tuple
    occlude: bool = True


@dataclass(frozen=True)
class Mesh:
    """A translucent 3-D quad (net): corners (4, 3), colour, opacity, grid cells (na, nb)."""

    corners: np.ndarray
    colour: tuple
    alpha: float
    grid: tuple[int, int] = (0, 0)


@dataclass(frozen=True)
class Furniture:
    """One object (a goal, a net) drawn as meshes then rods; ``anchor`` for depth sorting."""

    anchor: np.ndarray
    meshes: tuple[Mesh, ...]
    rods: tuple[Rod, ...]


def _v(*p) -> np.ndarray:
    return np.array(p, dtype=np.float64)


def _quad(*corners) -> np.ndarray:
    return np.array([_v(*c) for c in corners])


def _rod(a, b, d: float, colour, occlude: bool = True) -> Rod:
    return Rod(_v(*a), _v(*b), d, colour, occlude)


def furniture(template: Any, style: FrameStyle, rng: np.random.Generator) -> list[Furniture]:
    """Goals / nets / hoops of ``style.sport`` in field metres."""
    L, W = template.length, template.width
    white = (245, 245, 245)
    grey = (200, 200, 200)
    out: list[Furniture] = []
    sport = style.sport
    if sport == "soccer":
        net = (230, 230, 230)
        for x, sg in ((0.0, -1.0), (L, 1.0)):
            y0, y1, hz, dp = W / 2 - 3.66 - 0.06, W / 2 + 3.66 + 0.06, 2.44 + 0.06, 2.0
            xb = x + sg * dp
            meshes = (
                Mesh(_quad((xb, y0, 0), (xb, y1, 0), (xb, y1, 1.9), (xb, y0, 1.9)), net, 0.22, (12, 4)),
                Mesh(_quad((x, y0, hz), (x, y1, hz), (xb, y1, 1.9), (xb, y0, 1.9)), net, 0.22, (12, 3)),
                Mesh(_quad((x, y0, 0), (xb, y0, 0), (xb, y0, 1.9), (x, y0, hz)), net, 0.22, (3, 4)),
                Mesh(_quad((x, y1, 0), (xb, y1, 0), (xb, y1, 1.9), (x, y1, hz)), net, 0.22, (3, 4)))
            rods = (_rod((x, y0, 0), (x, y0, hz), 0.12, white), _rod((x, y1, 0), (x, y1, hz), 0.12, white),
                    _rod((x, y0, hz), (x, y1, hz), 0.12, white),
                    _rod((xb, y0, 0), (xb, y0, 1.9), 0.05, grey), _rod((xb, y1, 0), (xb, y1, 1.9), 0.05, grey))
            out.append(Furniture(_v(x, W / 2, 1.2), meshes, rods))
    elif sport == "volleyball":
        pc = tuple(float(v) for v in style.board_colours[0])
        x = L / 2
        mesh = Mesh(_quad((x, -0.5, 1.48), (x, W + 0.5, 1.48), (x, W + 0.5, 2.36), (x, -0.5, 2.36)),
                    (20, 20, 20), 0.45, (60, 6))
        antenna = (40, 40, 220)
        rods = (_rod((x, -1.0, 0), (x, -1.0, 2.55), 0.12, pc), _rod((x, W + 1.0, 0), (x, W + 1.0, 2.55), 0.12, pc),
                _rod((x, -0.5, 2.395), (x, W + 0.5, 2.395), 0.07, white),
                _rod((x, -0.5, 1.455), (x, W + 0.5, 1.455), 0.05, white),
                _rod((x, 0.0, 1.43), (x, 0.0, 3.23), 0.02, antenna), _rod((x, W, 1.43), (x, W, 3.23), 0.02, antenna))
        out.append(Furniture(_v(x, W / 2, 1.9), (mesh,), rods))
    elif sport == "tennis":
        x = L / 2
        post = (40, 60, 40)
        mesh = Mesh(_quad((x, -0.914, 0), (x, W + 0.914, 0), (x, W + 0.914, 1.05), (x, -0.914, 1.05)),
                    (25, 30, 25), 0.55, (40, 4))
        rods = (_rod((x, -0.914, 0), (x, -0.914, 1.07), 0.1, post),
                _rod((x, W + 0.914, 0), (x, W + 0.914, 1.07), 0.1, post),
                _rod((x, -0.914, 1.04), (x, W / 2, 0.89), 0.06, white),
                _rod((x, W / 2, 0.89), (x, W + 0.914, 1.04), 0.06, white),
                _rod((x, W / 2, 0.0), (x, W / 2, 0.89), 0.05, white))
        out.append(Furniture(_v(x, W / 2, 0.5), (mesh,), rods))
    elif sport == "basketball":
        orange = (30, 100, 230)
        pad = tuple(float(v) for v in style.board_colours[0])
        for x0, sg in ((0.0, 1.0), (L, -1.0)):
            xb = x0 + sg * 1.2
            y0, y1, c0, c1 = W / 2 - 0.9, W / 2 + 0.9, W / 2 - 0.295, W / 2 + 0.295
            xs = x0 - sg * 1.6  # stanchion behind the end line
            board = Mesh(_quad((xb, y0, 2.9), (xb, y1, 2.9), (xb, y1, 3.95), (xb, y0, 3.95)), (250, 250, 250), 0.12)
            rods = [_rod((xb, y0, 2.9), (xb, y1, 2.9), 0.05, white), _rod((xb, y0, 3.95), (xb, y1, 3.95), 0.05, white),
                    _rod((xb, y0, 2.9), (xb, y0, 3.95), 0.05, white), _rod((xb, y1, 2.9), (xb, y1, 3.95), 0.05, white),
                    _rod((xb, c0, 3.0), (xb, c1, 3.0), 0.05, white), _rod((xb, c0, 3.0), (xb, c0, 3.45), 0.05, white),
                    _rod((xb, c1, 3.0), (xb, c1, 3.45), 0.05, white), _rod((xb, c0, 3.45), (xb, c1, 3.45), 0.05, white),
                    _rod((xs, W / 2, 0), (xs, W / 2, 3.4), 0.35, pad),
                    _rod((xs, W / 2, 3.4), (xb - sg * 0.1, W / 2, 3.4), 0.15, (60, 60, 60))]
            t = np.linspace(0, 2 * np.pi, 17)
            ring = np.column_stack([x0 + sg * 1.575 + 0.225 * np.cos(t), W / 2 + 0.225 * np.sin(t),
                                    np.full_like(t, 3.05)])
            rods += [Rod(ring[i], ring[i + 1], 0.02, orange) for i in range(len(t) - 1)]
            out.append(Furniture(_v(xb, W / 2, 3.2), (board,), tuple(rods)))
    elif sport == "ice_hockey":
        red = (40, 40, 210)
        names = marking_names(template.sport)
        gl = [template.polylines[i] for i, nm in enumerate(names) if nm in ("left goal line", "right goal line")] \
            if len(names) == len(template.polylines) else []
        for x in [float(np.mean(p[:, 0])) for p in gl] or [4.0, L - 4.0]:
            sg = -1.0 if x < L / 2 else 1.0
            y0, y1, hz, dp = W / 2 - 0.915, W / 2 + 0.915, 1.22, 1.0
            xb = x + sg * dp
            net = (235, 235, 235)
            meshes = (Mesh(_quad((x, y0, hz), (x, y1, hz), (xb, y1, 0.3), (xb, y0, 0.3)), net, 0.35, (8, 4)),
                      Mesh(_quad((x, y0, 0), (xb, y0, 0), (xb, y0, 0.3), (x, y0, hz)), net, 0.35, (4, 4)),
                      Mesh(_quad((x, y1, 0), (xb, y1, 0), (xb, y1, 0.3), (x, y1, hz)), net, 0.35, (4, 4)))
            rods = (_rod((x, y0, 0), (x, y0, hz), 0.06, red), _rod((x, y1, 0), (x, y1, hz), 0.06, red),
                    _rod((x, y0, hz), (x, y1, hz), 0.06, red),
                    _rod((x, y0, 0.02), (xb, W / 2, 0.02), 0.04, white),
                    _rod((xb, W / 2, 0.02), (x, y1, 0.02), 0.04, white))
            out.append(Furniture(_v(x, W / 2, 0.6), meshes, rods))
    return out


def draw_furniture(pt: Painter, P: np.ndarray, f: float, fu: Furniture) -> None:
    """Meshes (translucent, with a thread grid) then rods (opaque occluders)."""
    allp = np.concatenate([m.corners for m in fu.meshes] + [np.array([r.a, r.b]) for r in fu.rods])
    uv, z = project_points(P, allp)
    h, w = pt.img.shape[:2]
    if np.all(z > 0.5) and np.all(np.isfinite(uv)):  # wholly in front: skip when off screen
        (x0, y0), (x1, y1) = uv.min(axis=0), uv.max(axis=0)
        if x1 < -8 or y1 < -8 or x0 > w + 8 or y0 > h + 8:
            return
    for m in fu.meshes:
        uv, z = project_points(P, m.corners)
        if np.any(z <= 0.5) or not np.all(np.isfinite(uv)):
            continue
        pt.blend_poly(uv, m.colour, m.alpha)
        na, nb = m.grid
        span = float(np.ptp(uv, axis=0).max())
        if na and span / max(na, 1) > 4:  # threads, when resolved
            c = m.corners
            col = tuple(min(255.0, v * 0.9) for v in m.colour)
            ta = np.arange(1, na)[:, None] / na
            tb = np.arange(1, nb)[:, None] / nb
            ends = np.concatenate([c[0] + ta * (c[1] - c[0]), c[3] + ta * (c[2] - c[3]),
                                   c[0] + tb * (c[3] - c[0]), c[1] + tb * (c[2] - c[1])])
            e, _ = project_points(P, ends)
            k1, k2 = na - 1, nb - 1
            pairs = list(zip(e[:k1], e[k1:2 * k1])) + list(zip(e[2 * k1:2 * k1 + k2], e[2 * k1 + k2:]))
            for pa, pb in pairs:
                pt.line(pa, pb, col, 1, occlude=False)
    for r in fu.rods:
        uv, z = project_points(P, np.array([r.a, r.b]))
        if np.any(z <= 0.5) or not np.all(np.isfinite(uv)):
            continue
        pt.line(uv[0], uv[1], r.colour, max(1.0, f * r.d / float(z.mean())), r.occlude)


def draw_actors(img: np.ndarray, occ: np.ndarray, camera, figures: list[Figure],
                furn: list[Furniture], cmap=None, light: float = 1.0) -> list[bool]:
    """All figures and furniture, far to near; returns, per figure, whether it was drawn."""
    P = camera.P
    pt = Painter(img, occ, cmap)
    items = []
    for i, fg in enumerate(figures):
        _, z = project_points(P, np.array([[fg.foot[0], fg.foot[1], 0.9]]))
        items.append((float(z[0]), 0, i, fg))
    for fu in furn:
        _, z = project_points(P, fu.anchor[None])
        items.append((float(z[0]), 1, -1, fu))
    items.sort(key=lambda t: -t[0])
    drawn = [False] * len(figures)
    for z, kind, i, obj in items:
        if z <= 0.5:
            continue
        if kind == 0:
            drawn[i] = draw_figure(img, occ, P, obj, cmap, light)
        else:
            draw_furniture(pt, P, camera.focal_length, obj)
    return drawn
