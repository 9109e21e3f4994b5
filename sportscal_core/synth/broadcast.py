"""Synthetic broadcast frames with ground truth: ``render_broadcast_frame`` and ``sample_frame``.

A frame is composed back to front (see the sibling modules for each layer):

1. arena background, then the *ground* (field plane: surface texture, zones, lighting, roof and
   player shadows; ``surface.GroundTexture``) warped through ``H_field_to_image``, then the crowd
   stands (``stadium``), on a half-resolution canvas (the ground's albedo and shade are smooth);
2. upsampled to the frame size; the advertising boards at full resolution;
3. the painted lines at their physical width (``engine.render_edges(physical_width=True)``, one
   call per line colour), composited with wear and the ground's shade (shadows cross lines);
4. players, officials, goals and nets (``actors``), far to near, each also marked as occluder;
5. camera: blur (motion or defocus), white balance / gamma / contrast, sensor noise;
6. broadcaster graphics (score bug, logo), then a JPEG round trip.

Ground truth: ``markings`` = painted lines at least half covering a pixel
(``render_edges(..., physical_width=True) >= 128``), not faded away, and not hidden by an
occluder; ``surface`` = the template surface (``render_surface_mask``) with an outward linear
alpha ramp of random width (30..50 px at 1280 px, scaled with the width; paper Sec. IV-A).

All randomness comes from the ``rng`` argument: the same generator state gives the same frame.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from ..camera import PTZCamera, at_width
from ..engine import render_edges, render_surface_mask
from ..fields import load_template
from . import actors, effects, stadium
from .effects import ColourMap
from .geometry import fill, project_polygon, render_patch
from .style import FrameStyle
from .surface import SHADE_ONE, GroundTexture, line_groups, sub_template

__all__ = ["SyntheticFrame", "render_broadcast_frame", "sample_frame", "soft_surface_mask",
           "MARKING_ALPHA", "VISIBLE_OPACITY"]

MARKING_ALPHA = 128
"""A pixel is a marking where the painted line covers at least half of it (as the detector
tests score against ``render_edges(physical_width=True) >= 128``)."""
VISIBLE_OPACITY = 0.4
"""... and where the paint's opacity after wear is at least this."""


@dataclass(frozen=True, eq=False)
class SyntheticFrame:
    """One generated frame and its ground truth (all at ``camera.image_size``).

    Attributes:
        image: (h, w, 3) uint8 BGR.
        markings: (h, w) uint8, 255 = a visible painted marking pixel (occluders removed).
        surface: (h, w) uint8 playing-surface mask, 255 inside, linear alpha ramp outside.
        homography: (3, 3) H_field_to_image of ``camera``.
        occluders: (h, w) uint8, 255 where players, officials, goals/posts or on-screen
            graphics hide the ground.
        boards: (h, w) uint8, 255 on the advertising boards (white text and edges there are
            not field markings).
        camera: the camera the frame was rendered from.
        style: the ``FrameStyle`` used.
        figures: the players and officials drawn in the frame (``actors.Figure``: field
            position of the feet, height).
        soft_border_px: width of the surface mask's alpha ramp in this frame, px.
        timing_ms: wall time per stage.
    """

    image: np.ndarray
    markings: np.ndarray
    surface: np.ndarray
    homography: np.ndarray
    occluders: np.ndarray
    boards: np.ndarray
    camera: PTZCamera
    style: FrameStyle
    figures: tuple = ()
    soft_border_px: float = 0.0
    timing_ms: dict = field(default_factory=dict)


# --------------------------------------------------------------------------- surface mask


def soft_surface_mask(H: np.ndarray, template: Any, image_size: tuple[int, int],
                      border_px: float) -> np.ndarray:
    """``render_surface_mask`` with an outward linear alpha ramp ``border_px`` wide:
    255 on the surface, ``255 (1 - d / border_px)`` (at most 253) at distance d px (from the pixel
    centre to the projected outline, exactly) outside it.  ``render_surface_mask(...,
    soft_border_px=)`` measures d to the nearest *rasterised* surface pixel instead; the two
    ramps differ by about 1 px.

    The hard part is exactly ``render_surface_mask(H, template, image_size)``.  The ramp comes
    from the exact signed distance to the projected (clipped) surface outline, evaluated on a
    grid of every 16th pixel and interpolated bilinearly (exact along straight edges, where the
    signed distance is linear), ~10x faster than a full-resolution distance transform.
    """
    w, h = image_size
    if border_px <= 0:
        return render_surface_mask(H, template, (w, h))
    hard = np.zeros((h, w), np.uint8)
    inner = project_polygon(H, template.surface, (w, h), 1.0, guard=4.0)
    if inner is None:  # = render_surface_mask: same clipping (4 px guard), fixed point, LINE_8
        return hard
    fill(hard, inner, 255)
    poly = project_polygon(H, template.surface, (w, h), 1.0, guard=border_px + 24.0)
    closed = cv2.approxPolyDP(poly.astype(np.float32).reshape(-1, 1, 2), 0.3, True).reshape(-1, 2)
    closed = np.vstack([closed, closed[:1]]).astype(np.float64)
    a, b = closed[:-1], closed[1:]
    k = 16
    nx, ny = -(-w // k) + 2, -(-h // k) + 2  # grid nodes j = -1 .. at index coords j k + (k-1)/2
    gx = (np.arange(nx, dtype=np.float64) - 1) * k + (k - 1) / 2.0
    gy = (np.arange(ny, dtype=np.float64) - 1) * k + (k - 1) / 2.0
    # squared distance of every node to every edge segment, (ny, nx, m), and the inside test
    # (the outline is convex: inside = on the inner side of every edge)
    e = (b - a).astype(np.float32)
    ee = np.maximum(np.sum(e * e, axis=1), np.float32(1e-12))
    rx = gx.astype(np.float32)[None, :, None] - a[:, 0].astype(np.float32)  # (1, nx, m)
    ry = gy.astype(np.float32)[:, None, None] - a[:, 1].astype(np.float32)  # (ny, 1, m)
    t = np.clip((rx * e[:, 0] + ry * e[:, 1]) / ee, 0.0, 1.0)
    qx, qy = rx - t * e[:, 0], ry - t * e[:, 1]
    d = np.sqrt(np.min(qx * qx + qy * qy, axis=2))
    area2 = float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
    cross = (e[:, 0] * ry - e[:, 1] * rx) * np.float32(np.sign(area2))
    sd = np.where(np.all(cross >= 0, axis=2), -d, d)
    # ramp r = 1 - sd / border stored as uint16 (r + 0.5) * 2^13 with r clipped to [-0.5, 2]:
    # linear across the boundary and past the ramp's end, so the interpolation stays exact
    # there; resized so that node j lands on index coordinate j k + (k-1)/2 (OpenCV's
    # pixel-centre convention), cropped, offset removed, scaled to 0..253 (255 is left to the
    # exact hard mask)
    one = 1 << 13
    r = ((np.clip(1.0 - sd / border_px, -0.5, 2.0) + 0.5) * one + 0.5).astype(np.uint16)
    up = cv2.resize(r, (nx * k, ny * k), interpolation=cv2.INTER_LINEAR)[k:k + h, k:k + w]
    up = cv2.subtract(cv2.min(up, one // 2 + 254 * 32), one // 2)
    soft = cv2.convertScaleAbs(up, alpha=255.0 / one)
    return np.maximum(hard, soft)


# --------------------------------------------------------------------------- lines


def _lines(img: np.ndarray, shade_canvas: np.ndarray, cscale: float, H: np.ndarray, template: Any,
           style: FrameStyle, rng: np.random.Generator, cmap: ColourMap
           ) -> tuple[np.ndarray, np.ndarray]:
    """Composite the painted lines into ``img`` (sparse: only pixels the paint touches).

    Returns the flat pixel indices of the marking candidates (paint covering >= half the pixel
    and not faded below ``VISIBLE_OPACITY``) and the flat indices of all painted pixels.
    """
    h, w = img.shape[:2]
    groups = line_groups(template, len(style.line_colours))
    # worn patches: low-frequency opacity map (image-anchored cells of ~60 px)
    gy, gx = max(2, h // 60), max(2, w // 60)
    wear_grid = (1.0 - style.line_wear * np.clip(rng.normal(0.35, 0.45, (gy, gx)), 0, 1)).astype(np.float32)
    speckle = style.line_speckle
    ch, cw = shade_canvas.shape[:2]
    flat_img = img.reshape(-1, 3)
    cand, painted = [], []
    for g in range(int(groups.max()) + 1):
        sub = sub_template(template, groups, g)
        if sub is None:
            continue
        a = render_edges(H, sub, (w, h), physical_width=True)
        nz = cv2.findNonZero(a)
        if nz is None:
            continue
        xs, ys = nz[:, 0, 0], nz[:, 0, 1]
        idx = ys.astype(np.intp) * w + xs
        av = a.reshape(-1)[idx]
        # wear opacity: bilinear lookup of the grid at the pixel centres
        mx = ((xs.astype(np.float32) + 0.5) * np.float32(gx / w) - 0.5).reshape(-1, 1)
        my = ((ys.astype(np.float32) + 0.5) * np.float32(gy / h) - 0.5).reshape(-1, 1)
        op = cv2.remap(wear_grid, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()
        cand.append(idx[(av >= MARKING_ALPHA) & (op >= VISIBLE_OPACITY)])
        painted.append(idx)
        if speckle > 0:
            op = op * (1.0 - np.float32(speckle) * rng.random(len(idx), dtype=np.float32) ** 2)
        al = (av.astype(np.float32) * np.float32(1 / 255.0)) * op
        sy = np.minimum((ys * cscale).astype(np.intp), ch - 1)
        sx = np.minimum((xs * cscale).astype(np.intp), cw - 1)
        sh = shade_canvas[sy, sx].astype(np.float32) * np.float32(1.0 / SHADE_ONE)
        col = np.asarray(style.line_colours[g], np.float32)[None, :] * sh[:, None]
        col *= np.float32(1.0) + np.float32(0.03) * rng.standard_normal((len(idx), 1), dtype=np.float32)
        col = cmap.image(np.clip(col, 0, 255).astype(np.uint8)).astype(np.float32)
        px = flat_img[idx].astype(np.float32)
        flat_img[idx] = np.clip(px + al[:, None] * (col - px), 0, 255).astype(np.uint8)
    empty = np.zeros(0, np.intp)
    return (np.concatenate(cand) if cand else empty), (np.concatenate(painted) if painted else empty)


# --------------------------------------------------------------------------- frame


def _ground_extent(template: Any, style: FrameStyle, outline: np.ndarray) -> tuple[float, float, float, float]:
    """Field rectangle holding all ground the camera can see in front of the walls and stands."""
    x0, y0 = outline.min(axis=0)
    x1, y1 = outline.max(axis=0)
    m = style.stand_gap_m + 1.0
    return (x0 - m, x1 + m, y0 - 60.0, y1 + m)


def render_broadcast_frame(camera: PTZCamera, template: Any, rng: np.random.Generator,
                           style: FrameStyle | None = None) -> SyntheticFrame:
    """Render one synthetic broadcast frame of ``template`` seen by ``camera`` (see module doc).

    Args:
        camera: the broadcast camera; the frame has ``camera.image_size``.
        template: a field template (``sportscal_core.fields.load_template``).
        rng: source of all randomness (same state -> identical frame).
        style: the look; default ``FrameStyle.sample(template.sport, rng)``.
    """
    t0 = time.perf_counter()
    times: dict[str, float] = {}
    last = [t0]

    def lap(name: str) -> None:
        now = time.perf_counter()
        times[name] = (now - last[0]) * 1e3
        last[0] = now

    if style is None:
        style = FrameStyle.sample(template.sport, rng)
    w, h = camera.image_size
    scale = at_width(1.0, w)
    H = camera.homography
    P = camera.P
    cs = 0.5 if (w >= 640 and w % 2 == 0 and h % 2 == 0) else 1.0
    cw, ch = int(w * cs), int(h * cs)
    cmap = ColourMap(style)

    # ---- scene content (positions first: the shadows go into the ground texture)
    figures = actors.sample_figures(template, style, camera, rng)
    furn = actors.furniture(template, style, rng)
    walls, outline = stadium.visible_walls(template, style, camera)
    perimeter = float(np.sum(np.hypot(*np.diff(np.vstack([outline, outline[:1]]), axis=0).T)))
    stand_list = stadium.stands(walls, style, camera)
    extent = _ground_extent(template, style, outline)
    lap("setup")

    # ---- half-resolution canvas: background, ground, stands; shaded, colour curve, upsampled
    canvas = stadium.background((cw, ch), style, rng)
    ground = GroundTexture(template, style, rng, extent, actors.shadow_polygons(figures, style))
    render_patch(canvas, H, extent, ground, scale=cs, max_ppm=80.0, max_texels=120_000)
    lap("ground")
    stadium.render_stands(canvas, P, stand_list, style, rng, cs)
    lap("stands")
    shade = canvas[:, :, 3]
    half = cv2.multiply(cv2.cvtColor(canvas, cv2.COLOR_BGRA2BGR), cv2.cvtColor(shade, cv2.COLOR_GRAY2BGR),
                        scale=1.0 / SHADE_ONE, dtype=cv2.CV_8U)
    half = cv2.LUT(half, cmap.lut)
    img = cv2.resize(half, (w, h), interpolation=cv2.INTER_LINEAR) if cs != 1.0 else half
    lap("compose")

    # ---- boards, lines, actors
    board_polys = stadium.render_walls(img, P, walls, perimeter, style, rng,
                                       template.sport == "ice_hockey", cmap)
    boards = np.zeros((h, w), np.uint8)
    fill(boards, board_polys, 255)
    lap("boards")
    cand, _ = _lines(img, shade, cs, H, template, style, rng, cmap)
    lap("lines")
    occ = np.zeros((h, w), np.uint8)
    light = float(np.clip(1.0 + 0.5 * style.light_gradient, 0.8, 1.1))
    drawn = actors.draw_actors(img, occ, camera, figures, furn, cmap.colour, light)
    lap("actors")

    # ---- camera and transmission
    img = effects.blur(img, style, scale)
    effects.add_noise(img, style, rng)
    stadium.draw_overlay(img, occ, style, rng)
    img = effects.jpeg(img, style.jpeg_quality)
    lap("camera")

    # ---- ground truth
    boards[occ > 0] = 0
    markings = np.zeros(h * w, np.uint8)
    if len(cand):
        markings[cand[occ.reshape(-1)[cand] == 0]] = 255
    markings = markings.reshape(h, w)
    boards[markings > 0] = 0  # paint at a board's foot is drawn over it (the line is in front)
    border = style.soft_border_px * scale
    surface = soft_surface_mask(H, template, (w, h), border)
    lap("truth")
    times["total"] = (time.perf_counter() - t0) * 1e3
    return SyntheticFrame(image=img, markings=markings, surface=surface, homography=H, occluders=occ,
                          boards=boards, camera=camera, style=style,
                          figures=tuple(f for f, d in zip(figures, drawn) if d),
                          soft_border_px=border, timing_ms=times)


def sample_frame(sport: str, prior: Any, rng: np.random.Generator,
                 image_size: tuple[int, int] = (1280, 720), min_surface: float = 0.3,
                 min_markings: float = 0.002, tries: int = 50) -> SyntheticFrame:
    """A frame of ``sport`` from a camera drawn from ``prior`` (a ``VenuePrior`` or the name/path
    for ``load_prior``) and a style drawn for the sport, all from ``rng``.

    Cameras that see too little of the field (surface under ``min_surface`` of the frame or
    visible markings under ``min_markings``) are redrawn, up to ``tries`` times.
    """
    from ..prior import load_prior

    if isinstance(prior, str):
        prior = load_prior(prior)
    template = load_template(sport)
    w, h = image_size
    cam = None
    for _ in range(tries):
        c = prior.pick(rng).sample(1, seed=int(rng.integers(2**31)))[0]
        c = c.scaled((w, h)) if tuple(c.image_size) != (w, h) else c
        sw, sh = max(64, w // 8), max(36, h // 8)
        Hs = c.scaled((sw, sh)).homography
        surf = render_surface_mask(Hs, template, (sw, sh))
        lines = render_edges(Hs, template, (sw, sh), line_width_px=1)
        cam = c
        if (surf >= 128).mean() >= min_surface and (lines > 0).mean() >= min_markings * 4:
            break
    style = FrameStyle.sample(sport, rng)
    return render_broadcast_frame(cam, template, rng, style)
