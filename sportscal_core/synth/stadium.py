"""Everything around the playing surface: advertising boards (walls along the surface with
coloured panels and white text), the crowd on tilted stands behind them, the arena background,
and the broadcaster's on-screen graphics (score bug, clock).

Walls and stands are 3-D planes texture-mapped through the camera's projection matrix.  Only
walls the camera sees from the inside (their outward normal points away from the camera) are
built: those occlude nothing but ground outside them, so the playing surface stays fully visible
and the ground, stands and walls can be painted back to front without a depth buffer.  The
near-side boards (between camera and field) are left out, as if the camera looked over them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from ..camera import at_width
from .geometry import fill, plane_homography, project_polygon, rdp, render_patch
from .style import BOARD_WORDS, FrameStyle
from .surface import SHADE_ONE

_FONTS = (cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_TRIPLEX,
          cv2.FONT_HERSHEY_COMPLEX)


@dataclass(frozen=True)
class Wall:
    """A vertical board segment from ``p0`` to ``p1`` (field XY, walking clockwise around the
    field, so text reads left to right from inside), ``height`` m, starting at perimeter
    coordinate ``s0`` m; ``normal`` points outwards."""

    p0: np.ndarray
    p1: np.ndarray
    height: float
    s0: float
    normal: np.ndarray

    @property
    def length(self) -> float:
        return float(np.hypot(*(self.p1 - self.p0)))


def wall_outline(template: Any, style: FrameStyle) -> np.ndarray:
    """Clockwise closed outline (k, 2) (first point not repeated) along which boards stand."""
    surf = np.asarray(template.surface, dtype=np.float64)
    if template.sport == "ice_hockey":
        # the boards follow the rink's rounded outline, just outside it (the painted boards
        # line and the simplified corners stay on the ice)
        closed = rdp(np.vstack([surf, surf[:1]]), 0.05)[:-1]
        d_in = closed - np.roll(closed, 1, axis=0)
        d_out = np.roll(closed, -1, axis=0) - closed
        n = np.column_stack([d_in[:, 1], -d_in[:, 0]]) / np.hypot(*d_in.T)[:, None] + \
            np.column_stack([d_out[:, 1], -d_out[:, 0]]) / np.hypot(*d_out.T)[:, None]
        n /= np.hypot(*n.T)[:, None]
        out = closed + 0.12 * n
    else:
        g = max(0.3, style.board_gap_m)
        x0, y0 = surf.min(axis=0) - g
        x1, y1 = surf.max(axis=0) + g
        out = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return out[::-1].copy()  # counter-clockwise -> clockwise


def visible_walls(template: Any, style: FrameStyle, camera) -> tuple[list[Wall], np.ndarray]:
    """The back-facing wall segments (see module doc) and the whole clockwise outline."""
    out = wall_outline(template, style)
    c = camera.center[:2]
    walls = []
    s = 0.0
    height = 1.07 if template.sport == "ice_hockey" else style.board_height_m
    for i in range(len(out)):
        p0, p1 = out[i], out[(i + 1) % len(out)]
        d = p1 - p0
        ln = float(np.hypot(*d))
        if ln < 1e-6:
            continue
        n = np.array([-d[1], d[0]]) / ln  # left normal of a clockwise edge = outwards
        if np.dot(c - 0.5 * (p0 + p1), n) < 0:
            walls.append(Wall(p0, p1, height, s, n))
        s += ln
    return walls, out


class BoardTexture:
    """Advertising panels along the whole wall perimeter (random colours and words)."""

    def __init__(self, style: FrameStyle, rng: np.random.Generator, perimeter: float, height: float,
                 hockey: bool, cmap=None) -> None:
        self.style = style
        self.cmap = cmap
        self.height = height
        self.hockey = hockey
        panels = []
        s = -rng.uniform(0, 6)
        cols = style.board_colours
        while s < perimeter + 12:
            ln = rng.uniform(4.0, 12.0) if not hockey else rng.uniform(2.0, 5.0)
            col = cols[int(rng.integers(0, len(cols)))]
            word = BOARD_WORDS[int(rng.integers(0, len(BOARD_WORDS)))]
            white_bg = min(col) > 200
            text = (30.0, 30.0, 30.0) if white_bg else style.board_text_colour
            if hockey and rng.random() < 0.3:
                panels.append((s, s + ln, None, "", text, 0, False, 0))
            else:
                panels.append((s, s + ln, col, word, text, int(rng.integers(0, len(_FONTS))),
                               bool(rng.random() < 0.35), int(rng.integers(0, 3))))
            s += ln
        self.panels = panels

    def make(self, s0: float):
        """Texture function for a wall starting at perimeter coordinate ``s0``: plane coordinates
        (a along the wall, b down from its top edge)."""

        def tex(a0: float, b0: float, ppm: float, tw: int, th: int) -> np.ndarray:
            st = self.style
            img = np.empty((th, tw, 3), np.uint8)
            hgt = self.height
            if self.hockey:
                img[:] = (235, 238, 238)
            else:
                img[:] = (40, 40, 40)

            def px(a: float, b: float) -> tuple[int, int]:
                return int(round((a - a0) * ppm)), int(round((b - b0) * ppm))

            lo, hi = s0 + a0, s0 + a0 + tw / ppm
            ptop, pbot = (0.12 * hgt, 0.78 * hgt) if self.hockey else (0.04 * hgt, 0.96 * hgt)
            for (ps, pe, col, word, tcol, font, border, layout) in self.panels:
                if pe < lo or ps > hi or col is None:
                    continue
                x0, y0 = px(ps - s0, ptop)
                x1, y1 = px(pe - s0, pbot)
                cv2.rectangle(img, (x0, y0), (x1, y1), col, -1)
                if border:  # white edge lines (what fools naive line detectors)
                    t = max(1, int(round(0.04 * ppm)))
                    cv2.rectangle(img, (x0 + t, y0 + t), (x1 - t, y1 - t), (250, 250, 250), t)
                if word and (y1 - y0) >= 5:
                    th_px = 0.55 * (y1 - y0)
                    (w1, h1), _ = cv2.getTextSize(word, _FONTS[font], 1.0, 2)
                    scale = min(th_px / max(h1, 1), 0.85 * (x1 - x0) / max(w1, 1))
                    if scale * h1 >= 3:
                        thick = max(1, int(round(scale * 2.2)))
                        (tw1, th1), _ = cv2.getTextSize(word, _FONTS[font], scale, thick)
                        cx = x0 + (x1 - x0 - tw1) // 2 if layout != 1 else x0 + int(0.06 * (x1 - x0))
                        cy = y0 + (y1 - y0 + th1) // 2
                        cv2.putText(img, word, (cx, cy), _FONTS[font], scale, tcol, thick, cv2.LINE_AA)
            if self.hockey:  # yellow kick plate at the bottom
                _, yk = px(0, 0.85 * hgt)
                img[max(0, yk):] = np.asarray(st.line_colours[2] if len(st.line_colours) > 2
                                              else (40, 200, 230))
            else:  # dark frame top and bottom
                _, yt = px(0, 0.04 * hgt)
                _, yb = px(0, 0.96 * hgt)
                img[:max(0, yt)] = 30
                img[max(0, yb):] = 30
            return self.cmap.image(img) if self.cmap is not None else img

        return tex


def wall_homography(P: np.ndarray, wall: Wall) -> np.ndarray:
    """Plane coordinates (a along the wall, b down from its top) -> pixels."""
    d = (wall.p1 - wall.p0) / wall.length
    return plane_homography(P, [wall.p0[0], wall.p0[1], wall.height], [d[0], d[1], 0.0], [0.0, 0.0, -1.0])


@dataclass(frozen=True)
class Stand:
    """A tilted stand behind a straight wall: plane origin (front edge), along-axis, up-slope axis,
    patch extent (a0, a1, 0, depth), and the vertical fascia below its front edge."""

    origin: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    rect: tuple[float, float, float, float]
    fascia: np.ndarray  # (4, 3) corners
    distance: float


def stands(walls: list[Wall], style: FrameStyle, camera, min_len: float = 5.0) -> list[Stand]:
    """Stands behind the visible straight walls, far ones first."""
    out = []
    c = camera.center
    ca, sa = np.cos(style.stand_angle), np.sin(style.stand_angle)
    for w in walls:
        if w.length < min_len:
            continue
        d = np.append((w.p1 - w.p0) / w.length, 0.0)
        n = np.append(w.normal, 0.0)
        base = style.stand_base_m
        front = np.append(w.p0, 0.0) + style.stand_gap_m * n
        origin = front + np.array([0.0, 0.0, base])
        e2 = ca * n + np.array([0.0, 0.0, sa])
        ext = style.stand_gap_m + 3.0
        rect = (-ext, w.length + ext, 0.0, style.stand_depth_m)
        fascia = np.array([front - ext * d, front + (w.length + ext) * d,
                           origin + (w.length + ext) * d, origin - ext * d])
        mid = origin + 0.5 * w.length * d + 0.5 * style.stand_depth_m * e2
        out.append(Stand(origin, d, e2, rect, fascia, float(np.linalg.norm(mid - c))))
    return sorted(out, key=lambda s: -s.distance)


class CrowdTexture:
    """Seated spectators: one random shirt colour (and skin tone) per seat, empty seats,
    darker towards the back of the stand (4 channels: BGR + shade)."""

    SEAT_A = 0.55
    SEAT_B = 0.85

    def __init__(self, style: FrameStyle, rng: np.random.Generator) -> None:
        self.style = style
        n = 4096
        shirts = np.column_stack([rng.uniform(0, 360, n), rng.uniform(0.0, 0.9, n), rng.uniform(0.2, 1.0, n)])
        team = rng.random(n) < 0.35  # supporters in team colours
        tc = np.array([style.kits[0].shirt, style.kits[1].shirt])[rng.integers(0, 2, n)]
        rgb = _hsv_to_bgr(shirts) * style.crowd_brightness
        rgb[team] = tc[team] * style.crowd_brightness
        skin = np.array([(170, 190, 230), (130, 160, 210), (90, 120, 170), (60, 80, 120)], float)
        seat = np.asarray(style.seat_colour, float)
        table = np.empty((3, n, 3), np.float32)
        table[0] = seat * 0.7
        table[1] = rgb
        table[2] = skin[rng.integers(0, len(skin), n)] * (0.7 + 0.3 * style.crowd_brightness)
        self.table = np.clip(table, 0, 255).astype(np.uint8)
        self.present = (rng.random(n) < rng.uniform(0.75, 1.0)).astype(np.uint8)
        self.rng_noise = np.random.default_rng(rng.integers(2**63))

    def __call__(self, a0: float, b0: float, ppm: float, tw: int, th: int) -> np.ndarray:
        A = a0 + (np.arange(tw) + 0.5) / ppm
        B = b0 + (np.arange(th) + 0.5) / ppm
        ia, fa = np.divmod(A / self.SEAT_A, 1.0)
        ib, fb = np.divmod(B / self.SEAT_B, 1.0)
        ia = (ia.astype(np.int64) * 2654435761) % 4096
        ib = (ib.astype(np.int64) * 40503) % 4096
        idx = (ia[None, :].astype(np.int32) ^ ib[:, None].astype(np.int32))
        body = ((fa > 0.12) & (fa < 0.88))[None, :] & ((fb > 0.1) & (fb < 0.62))[:, None]
        head = ((fa > 0.3) & (fa < 0.7))[None, :] & ((fb >= 0.62) & (fb < 0.88))[:, None]
        part = (body.view(np.uint8) + head.view(np.uint8)) * self.present[idx]
        rgb = self.table[part, idx]
        depth = max(self.style.stand_depth_m, 1.0)
        shade = (SHADE_ONE * (1.0 - 0.45 * np.clip(B / depth, 0, 1))).astype(np.uint8)
        return cv2.merge([*cv2.split(rgb), np.repeat(shade[:, None], tw, axis=1)])


def _hsv_to_bgr(hsv: np.ndarray) -> np.ndarray:
    img = np.empty((1, len(hsv), 3), np.float32)
    img[0, :, 0] = hsv[:, 0]
    img[0, :, 1] = hsv[:, 1]
    img[0, :, 2] = hsv[:, 2] * 255
    return cv2.cvtColor(img, cv2.COLOR_HSV2BGR)[0].astype(np.float64)


def background(size: tuple[int, int], style: FrameStyle, rng: np.random.Generator) -> np.ndarray:
    """(h, w, 4) arena background (vertical gradient with structure) + neutral shade channel."""
    w, h = size
    top, bot = (np.asarray(c, np.float32) for c in style.background_colours)
    t = np.linspace(0, 1, h, dtype=np.float32)[:, None]
    col = np.empty((h, 1, 4), np.uint8)
    col[:, 0, :3] = np.clip(top[None, :] * (1 - t) + bot[None, :] * t, 0, 255)
    col[:, 0, 3] = SHADE_ONE
    out = cv2.resize(col, (w, h), interpolation=cv2.INTER_NEAREST)
    # roof girders / floodlight gantries: a few dark and bright bands
    for _ in range(int(rng.integers(0, 4))):
        y = int(rng.integers(0, max(1, h // 2)))
        th = int(rng.integers(1, max(2, h // 40)))
        v = float(rng.uniform(20, 200))
        cv2.line(out, (0, y), (w - 1, y + int(rng.integers(-h // 8, h // 8 + 1))), (v, v, v, SHADE_ONE), th)
    return out


# --------------------------------------------------------------------------- overlays


def draw_overlay(img: np.ndarray, occ: np.ndarray, style: FrameStyle, rng: np.random.Generator) -> None:
    """Score bug (team codes, score, clock) and a channel logo at fixed screen positions;
    drawn into ``img`` and marked in the occluder mask ``occ``."""
    if not style.overlay:
        return
    h, w = img.shape[:2]
    s = at_width(1.0, w)
    bw, bh = int(300 * s), int(34 * s)
    x0 = int(40 * s) if style.overlay_corner == 0 else w - int(40 * s) - bw
    y0 = int(28 * s)
    box, accent = style.overlay_colours
    roi = img[y0:y0 + bh, x0:x0 + bw]
    roi[:] = (0.25 * roi + 0.75 * np.asarray(box, np.float32)).astype(np.uint8)
    occ[y0:y0 + bh, x0:x0 + bw] = 255
    cw = int(70 * s)
    cv2.rectangle(img, (x0 + int(100 * s), y0), (x0 + int(100 * s) + cw, y0 + bh - 1), accent, -1)
    scale = 0.75 * s
    th = max(1, int(round(2 * s)))
    font = cv2.FONT_HERSHEY_DUPLEX
    yb = y0 + int(25 * s)
    a, b = style.team_codes
    cv2.putText(img, a, (x0 + int(12 * s), yb), font, scale, (250, 250, 250), th, cv2.LINE_AA)
    cv2.putText(img, f"{style.score[0]}-{style.score[1]}", (x0 + int(110 * s), yb), font, scale,
                (20, 20, 20), th, cv2.LINE_AA)
    cv2.putText(img, b, (x0 + int(180 * s), yb), font, scale, (250, 250, 250), th, cv2.LINE_AA)
    cv2.putText(img, style.clock, (x0 + int(238 * s), yb), font, 0.6 * s, (250, 250, 250),
                max(1, th - 1), cv2.LINE_AA)
    if rng.random() < 0.6:  # channel logo, opposite corner
        text = "LIVE" if rng.random() < 0.5 else "HD"
        lx = w - int(130 * s) if style.overlay_corner == 0 else int(40 * s)
        ly = int(60 * s)
        x0, y0, x1, y1 = max(0, lx - 4), max(0, ly - int(40 * s)), min(w, lx + int(125 * s)), min(h, ly + int(12 * s))
        m = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.putText(m, text, (lx - x0, ly - y0), cv2.FONT_HERSHEY_TRIPLEX, 1.1 * s, 255,
                    max(1, int(3 * s)), cv2.LINE_AA)
        sel = m > 0
        roi = img[y0:y1, x0:x1]
        roi[sel] = (0.35 * roi[sel] + 0.65 * 245).astype(np.uint8)
        occ[y0:y1, x0:x1][sel] = 255


def fascia_polygon(P: np.ndarray, stand: Stand, size: tuple[int, int], scale: float):
    """Pixel-index polygon (canvas at ``scale``) of a stand's vertical front fascia, or None."""
    c = stand.fascia
    o = c[0]
    e1 = c[1] - c[0]
    e2 = c[3] - c[0]
    L1, L2 = np.linalg.norm(e1), np.linalg.norm(e2)
    if L2 < 0.05:
        return None
    G = plane_homography(P, o, e1 / L1, e2 / L2)
    return project_polygon(G, np.array([[0, 0], [L1, 0], [L1, L2], [0, L2]]), size, scale)


def render_stands(canvas: np.ndarray, P: np.ndarray, stand_list: list[Stand], style: FrameStyle,
                  rng: np.random.Generator, scale: float) -> None:
    """Crowd stands (and their fascias) onto the 4-channel canvas, far ones first."""
    if not stand_list:
        return
    crowd = CrowdTexture(style, rng)
    h, w = canvas.shape[:2]
    fcol = tuple(float(v) * 0.6 for v in style.seat_colour) + (float(SHADE_ONE),)
    for st in stand_list:
        G = plane_homography(P, st.origin, st.e1, st.e2)
        render_patch(canvas, G, st.rect, crowd, scale=scale, max_ppm=8.0, max_texels=100_000,
                     interp=cv2.INTER_LINEAR)
        poly = fascia_polygon(P, st, (w, h), scale)
        if poly is not None:
            fill(canvas, poly, fcol)


def render_walls(img: np.ndarray, P: np.ndarray, walls: list[Wall], perimeter: float,
                 style: FrameStyle, rng: np.random.Generator, hockey: bool,
                 cmap=None) -> list[np.ndarray]:
    """Advertising boards onto the full-resolution frame; returns their pixel-index polygons."""
    if not walls:
        return []
    tex = BoardTexture(style, rng, perimeter, walls[0].height, hockey, cmap)
    polys = []
    h, w = img.shape[:2]
    cm = cmap.colour if cmap is not None else (lambda c: tuple(float(v) for v in c))
    plain = cm((235, 238, 238))
    kick = cm(style.line_colours[2] if len(style.line_colours) > 2 else (40, 200, 230))
    for wl in walls:
        G = wall_homography(P, wl)
        if wl.length < 3.0:  # short pieces (rounded rink corners): plain boards, kick plate
            hb = 0.85 * wl.height
            for (b0, b1), col in (((0.0, hb), plain), ((hb, wl.height), kick)):
                poly = project_polygon(G, np.array([[0, b0], [wl.length, b0], [wl.length, b1], [0, b1]]),
                                       (w, h), 1.0)
                if poly is not None:
                    fill(img, poly, col)
                    polys.append(poly)
            continue
        poly = render_patch(img, G, (0.0, wl.length, 0.0, wl.height), tex.make(wl.s0), scale=1.0,
                            max_ppm=80.0, max_texels=200_000)
        if poly is not None:
            polys.append(poly)
    return polys
