"""Classical (weight-free) field-marking detector: colour segmentation + ridge filter.

The baseline for the paper's two-stage detector (Sec. 3.3: segment the playing surface first so
that ad boards and the crowd cannot produce markings, then find the markings on it).  No weights,
a few milliseconds per 1280x720 frame on two CPU cores.

Stages (the frame is first reduced by an integer factor to about ``work_width`` px wide, 640 by
default; the surface is found at half that again; both outputs are resized back to the input's
size, pixel-aligned):

1. **Playing surface** (colour input).  The surface's own colours are estimated per frame
   (``surface_colours``: k-means in Lab over the smooth pixels of the lower three quarters; a
   grass pitch, a clay court, a blue court with a green surround, wood), never a fixed green.
   Pixels of one of those colours (by hue for coloured surfaces, so sun and shadow match; by
   chroma for grey ones) are surface candidates.  An
   opening removes specks, a closing bridges the painted lines; the big connected components
   touching the bottom edge are kept (else the largest one, if big enough).  The result is made
   column-convex: every column is filled between its top-most and bottom-most surface pixel
   (players, lines and the ball inside the field become surface), and the top and bottom
   boundaries are median-filtered across columns, which removes the notches players standing on
   the boundary leave without biasing a sloping touchline.  Ad boards, the crowd and on-screen
   graphics are not a surface colour and lie above the top boundary, so they are outside.
   Mono input: candidates are smooth (low local standard deviation: the crowd is textured) and
   within an intensity band around the lower half's histogram peak, reaching down to
   ``mono_shadow`` times it; the rest is the same.
2. **Markings**.  Painted lines are white: bright in all three channels.  The "whiteness"
   ``min(B, G, R)`` (= V (1 - S) of HSV) is high on lines and low on grass, yellow/red/blue
   shirts and green boards (mono input: the intensity).  A line of width ``w < 2 tau`` is a
   *ridge* of whiteness: brighter than both pixels ``tau`` away across it.  For each of four
   directions (0, 45, 90, 135 deg) the ridge strength is ``min(I(p) - I(p - tau d),
   I(p) - I(p + tau d))`` and the response is the maximum over directions (the two axis-aligned
   tests first average along the line, for faint distant lines).  Step edges (mowing stripes,
   shadow borders, the bottom of an ad board) and anything wider than ``2 tau`` (shirts, boards)
   give no response, by construction.  The threshold is relative to the local grass whiteness
   (a masked mean over the surface on a coarse grid), so the contrast needed is the same in sun
   and shadow; hysteresis (weak pixels join pieces holding strong ones) keeps faint lines whole.
   Markings may lie a few px beyond the surface mask (the far touchline or a baseline runs
   along the surface's edge, next to the boards; the ridge test ignores the boards' step
   edge).  Occluders are cut out with a margin: thick white blobs (an opening of the whiteness
   mask wider than any line) and pixels that are neither a surface colour, nor one mixed with
   white paint, nor bright (players' shirts, shorts, skin, boots, graphics boxes; mono: pixels
   much darker than the grass), which removes white socks and shirt trims.  Connected pieces
   that are too short or hold too few strong pixels (balls, specks) are dropped, and so are
   short compact ones (not line-like: watermark logos, letters painted on a court, player
   fragments, goal-net patches). Lettering (small holes close together: a watermark or a
   caption written over the pitch) is cut out first, and a row or column at the frame's edge
   lit over most of its length (an encoder's padding) is cleared.
   On a light surface (``dark_surface_whiteness``: white ice, a light wooden floor) the same
   ridge test also runs with its signs turned, for markings darker than the surface, and
   only occluders wider than a line are cut out (coloured paint is no surface colour either).

Width prior: lines (12 cm) appear about 2..8 px wide at 1280x720; ``tau`` is chosen from
``max_line_width_px`` (at 1280 px width) scaled to the working resolution.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from ..camera import REFERENCE_WIDTH_PX
from .base import Detection, validate_image
from .surface_colours import SurfaceColours, fit_surface_colours

__all__ = ["ClassicalParams", "ClassicalDetector", "IndoorDetector", "INDOOR_DARK_WHITENESS"]

INDOOR_DARK_WHITENESS = 100.0
"""``dark_surface_whiteness`` of ``classical-indoor``: the light wooden floor of the
basketball dev clip has a mean whiteness (min(B, G, R)) of 119-121 over its surface mask, white
ice 192-205; grass, clay and the hard courts of the dev set 41-109 (measured 2026-12-22)."""



@dataclass(frozen=True)
class ClassicalParams:
    """Tuning of ``ClassicalDetector``: defaults first tuned on the two WorldCup frames and the
    synthetic frame of ``test/test_detect_classical.py``; the surface colours, margins and
    shape filter on the dev part of the real-footage manifest (``sportscal_core/footage``; the
    two WorldCup frames are now a check only).

    Sizes named ``_px`` are pixels of a 1280 px wide frame (scaled to the working resolution;
    a 1920 px frame of the same view has the same sizes in working pixels).
    """

    work_width: int = 640
    """Internal working width for the markings, px (the surface uses half of it)."""
    max_line_width_px: float = 8.0
    """Widest painted line expected at 1280 px width; sets the ridge offset tau."""
    ridge_rel: float = 0.18
    """Ridge threshold relative to the local grass whiteness."""
    ridge_abs: float = 10.0
    """Ridge threshold floor, whiteness levels (0..255)."""
    hysteresis: float = 0.7
    """Weak threshold / strong threshold: weak pixels join pieces that hold strong ones."""
    mono_shadow: float = 0.45
    """Mono input: surface intensities reach down to this times the grass level (shadows)."""
    mono_dark: float = 0.8
    """Mono input: pixels darker than this times the local grass level are occluders."""
    occluder_margin_px: float = 6.0
    """Line pixels this close to an occluder (player, thick white blob) are dropped."""
    surface_margin_px: float = -4.0
    """Markings must lie this far inside the surface mask (negative: may lie this far outside
    it, for lines along its edge)."""
    top_margin_px: float = 0.0
    """Extra cut below the surface's top boundary (0: the ridge test already ignores the step
    edge at the bottom of the ad boards, and the far touchline often runs close to them)."""
    min_length_px: float = 32.0
    """Connected marking pieces shorter than this (bounding-box diagonal) are dropped."""
    min_area_px: float = 24.0
    """... and pieces with fewer strong pixels than this (px^2 at 1280 width)."""
    min_elongation: float = 4.0
    """Pieces shorter than ``long_px`` must be line-like: the ratio of their principal axes
    at least this (watermark logos, letters painted on a court, player fragments and goal-net
    patches are compact)."""
    dark_surface_whiteness: float = 256.0
    """On a surface whose mean whiteness is at least this, markings darker than the surface
    are found as well (a ridge of darkness: coloured lines on white ice, dark lines on a
    light wooden floor; white lines still count). Above 255 (the default): white markings
    only, as on grass, clay and hard courts, where a dark ridge is a shadow, a seam or a
    player's leg. :class:`IndoorDetector` sets :data:`INDOOR_DARK_WHITENESS`."""
    long_px: float = 120.0
    """Pieces at least this long (bounding-box diagonal, px at 1280 width) are kept whatever
    their shape (a whole centre circle, a penalty box corner)."""
    frame_border_px: float = 4.0
    """Rows and columns this close to the frame's edge (px at 1280 width, beyond the ridge
    test's reach) hold no marking that runs along the edge: where one of them is lit over
    ``frame_border_share`` of its length, it is cleared. Encoders pad a frame whose height is
    no multiple of 16 (360, 1080 rows) and capture leaves dark or tinted rows and columns at
    its edges, which the ridge test takes for a line along the edge; markings crossing the
    edge light a few px of such a row and are kept. On the Japan qualifier dev clip (640x360)
    a tinted 3-row band above a dark last row lit a full-width line on every frame, which
    the searches fitted as the near touchline."""
    frame_border_share: float = 0.3
    """See ``frame_border_px``."""
    lettering_holes: int = 4
    """Where this many holes of at most ``lettering_hole_px`` across lie close together in
    the marking mask, that region is lettering, not markings, and is cut out (a line through
    it loses only that stretch): a broadcaster's watermark or a caption over the pitch (the
    Japan qualifier dev clip's "2022 FIFA ..." watermark on its steep shots: 14 such holes),
    a logo, a goal net's mesh. Markings enclose few holes, and large ones (a penalty area,
    a service box, the centre circle)."""
    lettering_hole_px: float = 24.0
    """Largest hole of lettering, px at 1280 width (letters' counters and gaps)."""


def _odd(n: float) -> int:
    k = max(1, int(round(n)))
    return k if k % 2 else k + 1


def _median_1d(v: np.ndarray, k: int) -> np.ndarray:
    """Running median of a 1-D int array (window k, odd, edges replicated)."""
    if k <= 1 or v.size < 3:
        return v
    k = min(k, v.size if v.size % 2 else v.size - 1)
    r = k // 2
    p = np.pad(v, r, mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(p, k)
    return np.partition(win, r, axis=1)[:, r]


def _elongation(lab: np.ndarray, n: int, which: np.ndarray) -> np.ndarray:
    """(n,) ratio of the principal axes (major / minor, from second moments) of the labelled
    pieces flagged in ``which`` (inf for a one-pixel-wide straight piece; 0 where not
    flagged)."""
    sel = which[lab]
    ys, xs = np.nonzero(sel)
    ids = lab[ys, xs]
    xs, ys = xs.astype(np.float64), ys.astype(np.float64)
    cnt = np.maximum(np.bincount(ids, minlength=n), 1)
    mx, my = (np.bincount(ids, v, n) / cnt for v in (xs, ys))
    cxx = np.bincount(ids, xs * xs, n) / cnt - mx * mx + 1 / 12
    cyy = np.bincount(ids, ys * ys, n) / cnt - my * my + 1 / 12
    cxy = np.bincount(ids, xs * ys, n) / cnt - mx * my
    half_tr, det = (cxx + cyy) / 2, np.sqrt(((cxx - cyy) / 2) ** 2 + cxy ** 2)
    ratio = np.sqrt((half_tr + det) / np.maximum(half_tr - det, 1e-9))
    return np.where(which, ratio, 0.0)


def _lettering(mask: np.ndarray, hole_px: float, min_holes: int) -> np.ndarray | None:
    """uint8 {0, 255} mask of the lettering on a marking mask, or None without any: the
    regions where at least ``min_holes`` holes of at most ``hole_px`` across lie within
    ``hole_px`` of one another (the counters of letters and digits), each hole's box grown
    by ``hole_px``."""
    contours, hierarchy = cv2.findContours(mask, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    if hierarchy is None:
        return None
    boxes = [cv2.boundingRect(c) for c, (_, _, _, parent) in zip(contours, hierarchy[0])
             if parent >= 0 and cv2.contourArea(c) <= hole_px * hole_px]
    if len(boxes) < min_holes:
        return None
    holes = np.zeros_like(mask)
    for x, y, w, h in boxes:
        holes[y : y + h, x : x + w] = 255
    reach = max(1, int(round(hole_px)))
    grown = cv2.dilate(holes, np.ones((2 * reach + 1, 2 * reach + 1), np.uint8))
    n, lab = cv2.connectedComponents(grown, connectivity=8)
    centres = np.array([(y + h // 2, x + w // 2) for x, y, w, h in boxes])
    many = np.bincount(lab[centres[:, 0], centres[:, 1]], minlength=n) >= min_holes
    many[0] = False
    return (many[lab].astype(np.uint8) * np.uint8(255)) if many.any() else None


def _clear_edge_lines(mask: np.ndarray, r0: int, frame_h: int, reach: int,
                      share: float) -> None:
    """Zero the rows and columns of a marking mask (rows ``r0..`` of a ``frame_h``-row frame)
    within ``reach`` px of the frame's edges that are lit over ``share`` of their length
    (in place)."""
    h, w = mask.shape
    rows = [r for r in (*range(reach - r0), *range(frame_h - reach - r0, h)) if 0 <= r < h]
    cols = [*range(min(reach, w)), *range(max(0, w - reach), w)]
    for r in rows:
        if cv2.countNonZero(mask[r]) > share * w:
            mask[r] = 0
    for c in cols:
        if cv2.countNonZero(mask[:, c]) > share * h:
            mask[:, c] = 0


def _upsample(img: np.ndarray, k: int, size: tuple[int, int]) -> np.ndarray:
    """Resize ``img`` by the integer factor ``k`` (bilinear) and replicate its last column/row
    out to ``size`` = (w, h) (the remainder cropped before the reduction)."""
    hh, ww = img.shape[:2]
    out = img if k == 1 else cv2.resize(img, (ww * k, hh * k), interpolation=cv2.INTER_LINEAR)
    dx, dy = size[0] - ww * k, size[1] - hh * k
    if dx or dy:
        out = cv2.copyMakeBorder(out, 0, dy, 0, dx, cv2.BORDER_REPLICATE)
    return out


class ClassicalDetector:
    """Colour-segmentation + ridge-filter marking detector (no weights).  See module doc."""

    name = "classical"

    def __init__(self, params: ClassicalParams | None = None, **overrides: object) -> None:
        p = params or ClassicalParams()
        if overrides:
            unknown = set(overrides) - set(ClassicalParams.__dataclass_fields__)
            if unknown:
                raise ValueError(f"unknown classical detector parameter(s): {sorted(unknown)}")
            p = ClassicalParams(**{**p.__dict__, **overrides})
        if p.work_width < 64:
            raise ValueError(f"work_width must be >= 64, got {p.work_width}")
        self.params = p

    # ------------------------------------------------------------------ public

    def detect(self, image_bgr: np.ndarray) -> Detection:
        """Markings and surface of one frame; see ``MarkingDetector.detect``."""
        t0 = time.perf_counter()
        img = validate_image(image_bgr)
        h, w = img.shape[:2]
        colour = img.ndim == 3
        # integer reduction factor k (OpenCV's fast area path; exact pixel correspondence):
        # work pixel (i, j) covers input pixels [k i, k i + k) x [k j, k j + k); the right and
        # bottom remainder (< k px) is cropped here and replicated back at the end
        k = max(1, int(round(w / self.params.work_width)))
        ww, wh = w // k, h // k
        small = img if k == 1 else cv2.resize(img[: wh * k, : ww * k], (ww, wh),
                                              interpolation=cv2.INTER_AREA)
        sw, sh = ww // 2, wh // 2
        tiny = cv2.resize(small[: 2 * sh, : 2 * sw], (sw, sh), interpolation=cv2.INTER_AREA)
        lab = cv2.cvtColor(small, cv2.COLOR_BGR2LAB) if colour else None
        t1 = time.perf_counter()

        surf_s, colours = self._surface(tiny, lab)
        surf_w = _upsample(surf_s, 2, (ww, wh))
        t2 = time.perf_counter()

        band, r0 = self._markings(small, tiny, surf_s, surf_w, colours, lab,
                                    ww / REFERENCE_WIDTH_PX)
        t3 = time.perf_counter()

        # the markings live in a band of rows (zero above and below it): upsample the band only
        edges = np.zeros((h, w), np.uint8)
        if band is not None:
            y0, y1 = r0 * k, (r0 + band.shape[0]) * k
            if r0 + band.shape[0] == wh:
                y1 = h  # the last band row also covers the cropped remainder
            edges[y0:y1] = _upsample(band, k, (w, y1 - y0))
        surface = _upsample(surf_s, 2 * k, (w, h))
        t4 = time.perf_counter()
        ms = lambda a, b: (b - a) * 1e3  # noqa: E731
        timing = {"resize": ms(t0, t1), "surface": ms(t1, t2), "markings": ms(t2, t3),
                  "upsample": ms(t3, t4), "total": ms(t0, t4)}
        return Detection(edges, surface, timing)

    # ------------------------------------------------------------------ surface

    def _surface(self, tiny: np.ndarray, lab: np.ndarray | None
                 ) -> tuple[np.ndarray, SurfaceColours | None]:
        """(uint8 {0, 255} surface mask at the tiny resolution, the frame's surface colours
        (None for mono input or no dominant colour)); ``lab``: the working-resolution frame
        in Lab (None for mono input)."""
        sh, sw = tiny.shape[:2]
        empty = np.zeros((sh, sw), np.uint8)
        cand, dom = (self._surface_colour(lab, (sw, sh)) if lab is not None
                     else (self._surface_mono(tiny), None))
        if cand is None:
            return empty, dom
        k = max(1, int(round(sw / 320.0)))
        cand = cv2.morphologyEx(cand, cv2.MORPH_OPEN, np.ones((2 * k + 1, 2 * k + 1), np.uint8))
        cand = cv2.morphologyEx(cand, cv2.MORPH_CLOSE, np.ones((4 * k + 1, 4 * k + 1), np.uint8))
        n, lab, stats, _ = cv2.connectedComponentsWithStats(cand, connectivity=4)
        if n <= 1:
            return empty, dom
        area = stats[:, cv2.CC_STAT_AREA].copy()
        area[0] = 0
        bottom = (stats[:, cv2.CC_STAT_TOP] + stats[:, cv2.CC_STAT_HEIGHT]) >= sh - 1
        bottom[0] = False
        big = area >= 0.02 * sh * sw
        if (bottom & big).any():
            # the field: every big component touching the bottom edge (a hard shadow border
            # can split the grass into several)
            keep = bottom & big & (area >= 0.1 * area[bottom].max())
        elif area.max() >= 0.05 * sh * sw:
            keep = area == area.max()
        else:
            return empty, dom
        comp = lab == int(np.argmax(keep)) if keep.sum() == 1 else keep[lab]
        has = comp.any(axis=0)
        top = np.where(has, comp.argmax(axis=0), sh)
        bot = np.where(has, sh - 1 - comp[::-1].argmax(axis=0), -1)
        kw = _odd(sw / 20.0)
        top = _median_1d(top, kw)
        bot = _median_1d(bot, kw)
        rows = np.arange(sh)[:, None]
        mask = ((rows >= top[None, :]) & (rows <= bot[None, :])).view(np.uint8) * np.uint8(255)
        return mask, dom

    @staticmethod
    def _surface_colour(lab: np.ndarray, size: tuple[int, int]
                        ) -> tuple[np.ndarray | None, SurfaceColours | None]:
        """(uint8 surface-colour candidate mask of the tiny frame, the frame's surface colours),
        or (None, None) without a dominant smooth colour in the lower part. ``lab``: the
        working-resolution frame in Lab; ``size``: (w, h) of the tiny frame."""
        lab_tiny = cv2.resize(lab[: 2 * size[1], : 2 * size[0]], size,
                              interpolation=cv2.INTER_AREA)
        colours = fit_surface_colours(lab_tiny)
        if colours is None:
            return None, None
        return colours.member(lab_tiny), colours

    def _surface_mono(self, tiny: np.ndarray) -> np.ndarray | None:
        p = self.params
        sh = tiny.shape[0]
        g = tiny
        lower = g[sh // 2 :]
        hist = np.bincount(lower.ravel(), minlength=256).astype(np.float64)
        smooth = np.convolve(hist, np.ones(9) / 9.0, mode="same")
        g0 = int(np.argmax(smooth))
        above = np.nonzero(smooth >= 0.1 * smooth[g0])[0]
        tol = int(np.clip(max(g0 - above.min(), above.max() - g0), 10, 40))
        f = g.astype(np.float32)
        mean = cv2.blur(f, (5, 5))
        std = np.sqrt(np.maximum(cv2.blur(f * f, (5, 5)) - mean * mean, 0))
        # intensity band around the grass level, wide below it (shadows keep their texture and
        # stay smooth), plus smoothness: the crowd is textured, the grass is not
        lo, hi = min(g0 - tol, p.mono_shadow * g0), g0 + tol
        cand = (mean >= lo) & (mean <= hi) & (std <= np.maximum(6.0, 0.12 * mean))
        if cand[sh // 2 :].mean() < 0.15:
            return None
        return cand.view(np.uint8) * np.uint8(255)

    # ------------------------------------------------------------------ markings

    def _markings(self, small: np.ndarray, tiny: np.ndarray, surf_s: np.ndarray,
                  surf_w: np.ndarray, colours: SurfaceColours | None, lab: np.ndarray | None,
                  s: float) -> np.ndarray:
        """(uint8 {0, 255} marking mask of the rows r0.. of the working resolution, r0); the
        rows outside that band hold no markings ((None, 0): none at all).  s = work px per px
        of a 1280 px wide frame."""
        p = self.params
        wh, ww = small.shape[:2]
        # ---- where markings may be: the surface, eroded (and cut below its top boundary)
        e = int(round(abs(p.surface_margin_px) * s))
        grow = cv2.erode if p.surface_margin_px > 0 else cv2.dilate
        inside = grow(surf_w, np.ones((2 * e + 1, 2 * e + 1), np.uint8)) if e else surf_w
        inside = cv2.compare(inside, 128, cv2.CMP_GE)
        shift = int(round(p.top_margin_px * s))
        if shift > 0:
            below = np.zeros_like(inside)
            cv2.bitwise_and(inside[shift:], inside[:-shift], dst=below[shift:])
            inside = below
        rows = np.flatnonzero(inside.any(axis=1))
        tau = max(1, int(np.ceil(p.max_line_width_px * s / 2.0)) + 1)
        if rows.size == 0 or ww <= 2 * tau + 2:
            return None, 0
        # everything below works on the band of rows holding surface (plus the filter reach)
        pad = 2 * tau + 2
        r0, r1 = max(0, int(rows[0]) - pad), min(wh, int(rows[-1]) + 1 + pad)
        if r1 - r0 <= 2 * tau + 2:
            return None, 0
        band = small[r0:r1]
        inside = inside[r0:r1]
        bh = r1 - r0
        colour = band.ndim == 3
        if colour:
            b, g, r = cv2.split(band)
            white = cv2.min(cv2.min(b, g), r)
            tb, tg, tr = cv2.split(tiny)
            white_t = cv2.min(cv2.min(tb, tg), tr)
        else:
            white, white_t = band, tiny
        # ---- local grass whiteness (mean over the surface, on a coarse grid) and the ridge
        # threshold relative to it: the same relative contrast in sun and in shadow
        m = surf_s >= 128
        sh, sw = tiny.shape[:2]
        cell = 16 if min(sh, sw) >= 32 else 1  # grid cells of 16x16 tiny pixels
        gy, gx = -(-sh // cell), -(-sw // cell)  # padded up to whole cells: fast area path
        num = np.zeros((gy * cell, gx * cell), np.float32)
        den = np.zeros_like(num)
        num[:sh, :sw] = np.where(m, white_t, 0)
        den[:sh, :sw] = m
        num = cv2.resize(num, (gx, gy), interpolation=cv2.INTER_AREA)
        den = cv2.resize(den, (gx, gy), interpolation=cv2.INTER_AREA)
        glob = float(white_t[m].mean()) if m.any() else float(white_t.mean())
        bg = np.where(den > 0.05, num / np.maximum(den, 1e-6), glob)
        thr_c = np.clip(np.maximum(p.ridge_abs, p.ridge_rel * bg), 1, 255)
        big = (max(ww, 2 * cell * gx), max(wh, 2 * cell * gy))
        thr = _upsample(thr_c.astype(np.uint8), 2 * cell, big)[r0:r1, :ww]
        bgw = _upsample(np.clip(bg, 0, 255).astype(np.uint8), 2 * cell, big)[r0:r1, :ww]
        # ---- ridge of whiteness in four directions; the axis-aligned tests see the image
        # smoothed along the line direction (more signal on faint, distant lines)
        td = max(1, int(round(tau / np.sqrt(2.0))))
        L = max(3, _odd(12 * s))
        along_x = cv2.blur(white, (L, 1))  # for near-horizontal lines (offset along y)
        along_y = cv2.blur(white, (1, L))  # for near-vertical lines (offset along x)
        dark = glob >= p.dark_surface_whiteness
        ridge = np.zeros((bh, ww), np.uint8)
        inner = ridge[tau:-tau, tau:-tau]
        for img, (dy, dx) in ((along_x, (tau, 0)), (along_y, (0, tau)),
                              (white, (td, td)), (white, (td, -td))):
            c = img[tau:-tau, tau:-tau]
            a = img[tau - dy : bh - tau - dy, tau - dx : ww - tau - dx]
            bb = img[tau + dy : bh - tau + dy, tau + dx : ww - tau + dx]
            cv2.max(inner, cv2.min(cv2.subtract(c, a), cv2.subtract(c, bb)), dst=inner)
            if dark:  # narrower than 2 tau and darker than both sides
                cv2.max(inner, cv2.min(cv2.subtract(a, c), cv2.subtract(bb, c)), dst=inner)
        strong = cv2.compare(ridge, thr, cv2.CMP_GT)
        weak = cv2.compare(ridge, cv2.multiply(thr, p.hysteresis, dtype=cv2.CV_8U), cv2.CMP_GT)
        _clear_edge_lines(weak, r0, wh, tau + int(np.ceil(p.frame_border_px * s)),
                          p.frame_border_share)
        # ---- occluders: thick white blobs (an opening wider than any line) and pixels that are
        # neither grass-coloured nor white (players, shorts, boots); line pixels near them are
        # not markings (white socks, shirt trims, numbers)
        bright = cv2.compare(white, cv2.add(bgw, thr), cv2.CMP_GT)
        kb = np.ones((2 * tau + 1, 2 * tau + 1), np.uint8)
        occ = cv2.morphologyEx(bright, cv2.MORPH_OPEN, kb)
        if colour and colours is not None:
            # neither a surface colour nor bright: players' shirts, shorts, skin, boots
            other = cv2.bitwise_and(cv2.bitwise_not(colours.member(lab[r0:r1], painted=True)),
                                    cv2.bitwise_not(bright))
        elif colour:
            other = np.zeros_like(bright)
        else:  # mono: no colour, but shorts, boots and shadows are darker than the grass
            other = cv2.compare(white, cv2.multiply(bgw, p.mono_dark), cv2.CMP_LT)
        # (with dark markings, only what is wider than a line: the lines are not a surface
        # colour either)
        ko = tau + 1 if dark else 2
        other = cv2.morphologyEx(other, cv2.MORPH_OPEN, np.ones((ko, ko), np.uint8))
        occ = cv2.bitwise_or(occ, other)
        eo = max(1, int(round(p.occluder_margin_px * s)))
        occ = cv2.dilate(occ, np.ones((2 * eo + 1, 2 * eo + 1), np.uint8))
        inside = cv2.bitwise_and(inside, cv2.bitwise_not(occ))
        weak = cv2.bitwise_and(weak, inside)
        letters = _lettering(weak, p.lettering_hole_px * s, p.lettering_holes)
        if letters is not None:
            weak = cv2.bitwise_and(weak, cv2.bitwise_not(letters))
        # ---- hysteresis: pieces of the weak mask that are long enough and hold enough strong
        # pixels; specks, short pieces (balls, boots) and weak-only noise are dropped
        ltype = cv2.CV_16U if bh * ww < 4 * 65535 else cv2.CV_32S  # <= N/4 8-connected pieces
        n, lab, stats, _ = cv2.connectedComponentsWithStats(weak, connectivity=8, ltype=ltype)
        if n <= 1:
            return None, 0
        n_strong = np.bincount(lab[strong > 0], minlength=n)
        diag = np.hypot(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT])
        keep = (diag >= p.min_length_px * s) & (n_strong >= p.min_area_px * s * s)
        short = keep & (diag < p.long_px * s)
        keep &= ~short | (_elongation(lab, n, short) >= p.min_elongation)
        keep[0] = False
        if not keep.any():
            return None, 0
        return np.take(keep.astype(np.uint8) * np.uint8(255), lab), r0


class IndoorDetector(ClassicalDetector):
    """``classical-indoor``: the classical detector that also finds markings darker than a
    light surface (``dark_surface_whiteness`` = :data:`INDOOR_DARK_WHITENESS`)."""

    name = "classical-indoor"

    def __init__(self, params: ClassicalParams | None = None, **overrides: object) -> None:
        super().__init__(params, **{"dark_surface_whiteness": INDOOR_DARK_WHITENESS,
                                    **overrides})
