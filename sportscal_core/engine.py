"""Camera pose engine, rendering half: field-marking edge images, surface masks, distance images.

Everything is rendered from homographies ``H_field_to_image`` (3x3, field metres (X, Y, 1) ->
homogeneous image pixels), because the field is the plane Z = 0 (see ``DESIGN.md``).

Conventions
-----------
* ``H`` is *not* assumed normalised (``H[2, 2]`` may be anything), but its sign matters: the
  third homogeneous coordinate ``w`` is positive for field points in front of the camera
  (``H = K R [r1 r2 -R C]`` gives that).  Points with ``w <= eps`` are behind the camera and
  never drawn.  ``-H`` therefore renders nothing.
* Pixel coordinates are OpenCV's: integer coordinates are pixel centres, the image covers
  ``[-0.5, w - 0.5] x [-0.5, h - 0.5]``.
* ``image_size`` is ``(width, height)`` in pixels; returned images are ``(h, w)`` or ``(N, h, w)``.

Clipping
--------
Lines are clipped in homogeneous coordinates before the perspective division: a field segment
maps to ``p(t) = (1 - t) H a + t H b``, linear in ``t``, and the visible part is the interval of
``t`` where ``w(t) > eps`` and ``xmin w <= x <= xmax w``, ``ymin w <= y <= ymax w`` (the image
plus a guard band).  That is Liang-Barsky on the homogeneous parametrisation (with Cohen-Sutherland
outcodes to accept/reject most segments without arithmetic).  Polygons (playing surface, painted
line strips) are clipped against the same five planes with Sutherland-Hodgman in homogeneous
coordinates.  After clipping every coordinate lies inside the guard band, so OpenCV's fixed-point
drawing never overflows and lines crossing behind the camera never wrap around.

Speed
-----
Per template the polyline points are stacked once (cached by template identity).  Projection,
outcodes and clipping are vectorised over a chunk of cameras; per image only the list of visible
runs (consecutive template points stay connected as one polyline) and a single ``cv2.polylines``
call remain.  Batches are split over a thread pool (OpenCV and numpy release the GIL).
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Iterator, Sequence

import cv2
import numpy as np

from .camera import NEAR_W, at_width

__all__ = [
    "SIMPLIFY_TOL_M",
    "default_line_width_px",
    "template_points",
    "render_edges",
    "render_edges_batch",
    "iter_render_edges",
    "render_surface_mask",
    "truncated_distance",
    "clear_cache",
]

SHIFT = 4  # fractional bits of the fixed-point coordinates handed to OpenCV (1/16 px)
_ONE = float(1 << SHIFT)
DEFAULT_LINE_WIDTH_PX = 4.0  # at the reference width (1 px at the 320 px feature input)
_CHUNK = 48  # cameras per vectorised chunk (keeps (chunk, P, 5) float64 in cache)
SIMPLIFY_TOL_M = 1e-3  # template polylines are thinned (Douglas-Peucker) to this deviation, m


# --------------------------------------------------------------------------- template cache


@dataclass(frozen=True)
class _Prepared:
    """Per-template arrays, computed once."""

    pts: np.ndarray  # (3, P) float64 homogeneous field points of all (simplified) polylines
    seg_ok: np.ndarray  # (P-1,) bool: points i and i+1 belong to the same polyline
    strip_pts: np.ndarray  # (3, T) homogeneous vertices of the painted-line strip polygons
    strip_pid: np.ndarray  # (T,) polygon index of each strip vertex (grouped, ascending)
    n_strips: int
    surface: np.ndarray  # (3, M) homogeneous vertices of the playing-surface polygon


_CACHE: dict[int, tuple[Any, _Prepared]] = {}
_CACHE_LOCK = threading.Lock()
_CACHE_MAX = 32


def clear_cache() -> None:
    """Forget all prepared templates."""
    with _CACHE_LOCK:
        _CACHE.clear()


def _prepare(template: Any) -> _Prepared:
    key = id(template)
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None and hit[0] is template:  # strong ref held: id cannot be reused
            return hit[1]
    prep = _build_prepared(template)
    with _CACHE_LOCK:
        if len(_CACHE) >= _CACHE_MAX:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = (template, prep)
    return prep


def template_points(template: Any) -> int:
    """Number of polyline points the renderer projects per camera (after thinning)."""
    return int(_prepare(template).pts.shape[1])


def _homog(p: np.ndarray) -> np.ndarray:
    return np.vstack([p.T, np.ones((1, len(p)))])


def _build_prepared(template: Any) -> _Prepared:
    polys = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in template.polylines]
    polys = [p for p in polys if len(p) >= 2]
    if not polys:
        raise ValueError(f"template {getattr(template, 'sport', '?')!r} has no polylines")
    polys = [p[rdp_keep(p, SIMPLIFY_TOL_M)] for p in polys]
    pts = np.concatenate(polys)
    poly_id = np.repeat(np.arange(len(polys)), [len(p) for p in polys])
    seg_ok = poly_id[:-1] == poly_id[1:]

    widths = np.broadcast_to(
        np.asarray(getattr(template, "line_widths", 0.12), dtype=np.float64).reshape(-1),
        (len(template.polylines),),
    )
    kept_widths = [w for p, w in zip(template.polylines, widths) if len(np.asarray(p).reshape(-1, 2)) >= 2]
    strips: list[np.ndarray] = []
    for p, wd in zip(polys, kept_widths):
        strips.extend(_strip_polygons(p, 0.5 * float(wd)))
    strip_pts = _homog(np.concatenate(strips)) if strips else np.zeros((3, 0))
    strip_pid = np.repeat(np.arange(len(strips)), [len(s) for s in strips]).astype(np.intp)

    surface = getattr(template, "surface", None)
    if surface is None:
        L, W = float(template.length), float(template.width)
        surface = np.array([[0, 0], [L, 0], [L, W], [0, W]], dtype=np.float64)
    surface = np.asarray(surface, dtype=np.float64).reshape(-1, 2)
    if len(surface) > 3 and np.allclose(surface[0], surface[-1]):
        surface = surface[:-1]
    return _Prepared(
        pts=np.ascontiguousarray(_homog(pts)),
        seg_ok=seg_ok,
        strip_pts=np.ascontiguousarray(strip_pts),
        strip_pid=strip_pid,
        n_strips=len(strips),
        surface=np.ascontiguousarray(_homog(surface)),
    )


def rdp_keep(p: np.ndarray, tol: float) -> np.ndarray:
    """Indices of the points of polyline ``p`` kept by Ramer-Douglas-Peucker at ``tol`` (m)."""
    keep = np.zeros(len(p), dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, len(p) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        d = p[j] - p[i]
        r = p[i + 1 : j] - p[i]
        norm = float(np.hypot(*d))
        dist = np.hypot(r[:, 0], r[:, 1]) if norm < 1e-12 else np.abs(d[0] * r[:, 1] - d[1] * r[:, 0]) / norm
        k = int(np.argmax(dist))
        if dist[k] > tol:
            mid = i + 1 + k
            keep[mid] = True
            stack += [(i, mid), (mid, j)]
    return np.flatnonzero(keep)


def _strip_polygons(p: np.ndarray, hw: float) -> list[np.ndarray]:
    """Field-metre polygons covering a painted line of half width ``hw`` (m) along polyline ``p``.

    Mitred offsets on both sides; open ends are extended by ``hw`` so that lines meeting at a
    corner give a square corner; a closed polyline is cut into two halves that overlap by one
    segment (one polygon with a hole would need even-odd filling, which breaks where lines cross).
    """
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(p, axis=0)) > 1e-12, axis=1)
    p = p[keep]
    if len(p) < 2 or hw <= 0:
        return []
    closed = len(p) >= 4 and np.allclose(p[0], p[-1])
    if closed:
        p = p[:-1]
        d = np.roll(p, -1, axis=0) - p  # segment i: p[i] -> p[i+1] (cyclic)
    else:
        d = np.diff(p, axis=0)
        p = p.copy()
        p[0] -= hw * d[0] / np.linalg.norm(d[0])
        p[-1] += hw * d[-1] / np.linalg.norm(d[-1])
        d = np.diff(p, axis=0)
    t = d / np.linalg.norm(d, axis=1, keepdims=True)
    nseg = np.stack([-t[:, 1], t[:, 0]], axis=1)  # left normals per segment
    if closed:
        n_in, n_out = np.roll(nseg, 1, axis=0), nseg  # segment before / after each vertex
    else:
        n_in = np.vstack([nseg[:1], nseg])
        n_out = np.vstack([nseg, nseg[-1:]])
    m = n_in + n_out
    m /= np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-12)
    cos = np.maximum(np.sum(m * n_out, axis=1, keepdims=True), 0.25)  # cap mitre at 4 hw
    off = m * (hw / cos)
    if not closed:
        return [np.vstack([p + off, (p - off)[::-1]])]
    k = len(p)
    half = k // 2
    idx = [np.arange(0, half + 2), np.arange(half, k + 2) % k]
    return [np.vstack([p[i] + off[i], (p[i] - off[i])[::-1]]) for i in idx if len(i) >= 2]


# --------------------------------------------------------------------------- helpers


def default_line_width_px(image_size: Sequence[int]) -> int:
    """Default constant line width (px): :data:`DEFAULT_LINE_WIDTH_PX` at the reference width
    (1 px at the feature's 320 px input), proportional otherwise."""
    return max(1, int(round(at_width(DEFAULT_LINE_WIDTH_PX, image_size[0]))))


def _as_batch(H: np.ndarray) -> tuple[np.ndarray, bool]:
    H = np.asarray(H, dtype=np.float64)
    if H.shape == (3, 3):
        return H[None], True
    if H.ndim != 3 or H.shape[1:] != (3, 3):
        raise ValueError(f"H must be (3,3) or (N,3,3), got {H.shape}")
    return H, False


TO_PIXEL_INDEX = np.array([[1.0, 0.0, -0.5], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]])
"""Continuous image coordinates (pixel (i, j) covers [i, i+1) x [j, j+1), so the principal
point w/2, h/2 is the true image centre) -> OpenCV's pixel-index coordinates (centres at
integers)."""


def _normalise(H: np.ndarray) -> np.ndarray:
    """Map to pixel-index coordinates and scale each H by a positive factor so max|H| = 1
    (keeps the sign of w); non-finite -> 0."""
    H = TO_PIXEL_INDEX @ H
    s = np.abs(H).reshape(len(H), -1).max(axis=1)
    good = np.isfinite(s) & (s > 0)
    Hn = np.zeros_like(H)
    Hn[good] = H[good] / s[good, None, None]
    return Hn


def _planes(w: int, h: int, guard: float) -> tuple[np.ndarray, np.ndarray]:
    """Clip planes c (5, 3) and offsets o (5,): inside iff c . p - o >= 0 (p homogeneous pixel)."""
    x0, x1 = -0.5 - guard, w - 0.5 + guard
    y0, y1 = -0.5 - guard, h - 0.5 + guard
    c = np.array([[0, 0, 1], [1, 0, -x0], [-1, 0, x1], [0, 1, -y0], [0, -1, y1]], dtype=np.float64)
    o = np.array([NEAR_W, 0, 0, 0, 0], dtype=np.float64)  # H scaled to max|H| = 1
    return c, o


def _guard_px(thickness: float) -> float:
    return 8.0 + 2.0 * float(thickness)


def _size(image_size: Sequence[int]) -> tuple[int, int]:
    w, h = int(image_size[0]), int(image_size[1])
    if w <= 0 or h <= 0:
        raise ValueError(f"image_size must be positive (width, height), got {image_size}")
    return w, h


# --------------------------------------------------------------------------- line clipping


def _visible_runs(
    Hn: np.ndarray, prep: _Prepared, w: int, h: int, guard: float
) -> tuple[list[np.ndarray], np.ndarray]:
    """Clip all template segments for a chunk of (normalised) cameras.

    Returns ``runs`` (list of (k, 2) int32 fixed-point vertex arrays, SHIFT fractional bits,
    ordered by image) and ``offsets`` (n+1,) so that image ``i`` owns ``runs[offsets[i]:offsets[i+1]]``.
    """
    n = len(Hn)
    offsets = np.zeros(n + 1, dtype=np.intp)
    c, o = _planes(w, h, guard)
    A = c @ Hn  # (n, 5, 3) plane rows in field coordinates
    A[:, 0, 2] -= o[0]  # every template point has p[2] == 1: fold the near-plane eps in
    G = A @ prep.pts  # (n, 5, P) plane values, inside iff >= 0
    neg = (G < 0).view(np.uint8)
    codes = neg[:, 0].copy()  # (n, P) Cohen-Sutherland outcodes
    for b in range(1, 5):
        codes |= neg[:, b] << b
    si, sj = np.nonzero((codes[:, :-1] & codes[:, 1:]) == 0)  # not trivially rejected
    keep = prep.seg_ok[sj]
    si, sj = si[keep], sj[keep]
    if len(si) == 0:
        return [], offsets
    P = G.shape[2]
    gidx = (si * (5 * P) + sj)[:, None] + np.arange(0, 5 * P, P)  # flat index of G[si, :, sj]
    Gf = G.reshape(-1)
    ga, gb = Gf.take(gidx), Gf.take(gidx + 1)  # (m, 5)
    m = len(si)
    t0 = np.zeros(m)
    t1 = np.ones(m)
    k = np.flatnonzero(codes[si, sj] | codes[si, sj + 1])  # crossing a plane: Liang-Barsky
    if len(k):
        g0, g1 = ga[k], gb[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            tc = g0 / (g0 - g1)
        t0[k] = np.where(g0 < 0, tc, 0.0).max(axis=1)
        t1[k] = np.where(g1 < 0, tc, 1.0).min(axis=1)
        vis = t0 < t1
        if not vis.all():
            si, sj, ga, gb, t0, t1 = si[vis], sj[vis], ga[vis], gb[vis], t0[vis], t1[vis]
            if len(si) == 0:
                return [], offsets
    # segment k continues the run of k-1 when it is the next segment of the same polyline in the
    # same image and neither is clipped at the shared point (seg_ok of both implies same polyline)
    start = np.ones(len(si), dtype=bool)
    start[1:] = ~((si[1:] == si[:-1]) & (sj[1:] == sj[:-1] + 1) & (t1[:-1] >= 1.0) & (t0[1:] <= 0.0))
    # homogeneous pixel coordinates back from the plane values: w, x, y
    x0, y0 = -c[1, 2], -c[3, 2]
    wa, wb = ga[:, 0] + o[0], gb[:, 0] + o[0]
    xa, xb = ga[:, 1] + x0 * wa, gb[:, 1] + x0 * wb
    ya, yb = ga[:, 3] + y0 * wa, gb[:, 3] + y0 * wb
    ws, we = wa + t0 * (wb - wa), wa + t1 * (wb - wa)
    xy = np.empty((len(si), 2, 2))
    xy[:, 0, 0] = (xa + t0 * (xb - xa)) / ws
    xy[:, 0, 1] = (ya + t0 * (yb - ya)) / ws
    xy[:, 1, 0] = (xa + t1 * (xb - xa)) / we
    xy[:, 1, 1] = (ya + t1 * (yb - ya)) / we
    emit = np.empty((len(si), 2), dtype=bool)
    emit[:, 0] = start
    emit[:, 1] = True
    emit = emit.ravel()
    verts = np.rint(xy.reshape(-1, 2)[emit] * _ONE).astype(np.int32)
    is_start = np.zeros((len(si), 2), dtype=bool)
    is_start[:, 0] = start
    bounds = np.flatnonzero(is_start.ravel()[emit]).tolist()
    bounds.append(len(verts))
    runs = [verts[bounds[r] : bounds[r + 1]] for r in range(len(bounds) - 1)]
    np.cumsum(np.bincount(si[start], minlength=n), out=offsets[1:])
    return runs, offsets


# --------------------------------------------------------------------------- polygon clipping


def _clip_polygons(
    V: np.ndarray, pid: np.ndarray, c: np.ndarray, o: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Sutherland-Hodgman in homogeneous coordinates for many polygons at once.

    ``V`` (T, 3) homogeneous vertices, ``pid`` (T,) polygon ids (each polygon contiguous, ids
    ascending).  Clips against every plane ``c[k] . p - o[k] >= 0``.  Returns the clipped
    vertices and their polygon ids (polygons may end up with 0, 1 or 2 vertices: drop them).
    """
    for ck, ok in zip(c, o):
        T = len(V)
        if T == 0:
            break
        g = V @ ck - ok
        ins = g >= 0
        if ins.all():
            continue
        idx = np.arange(T)
        first = np.ones(T, dtype=bool)
        first[1:] = pid[1:] != pid[:-1]
        last = np.ones(T, dtype=bool)
        last[:-1] = first[1:]
        gstart = np.maximum.accumulate(np.where(first, idx, 0))
        nxt = np.where(last, gstart, idx + 1)
        gn = g[nxt]
        cross = ins != ins[nxt]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(cross, g / (g - gn), 0.0)
        X = V + t[:, None] * (V[nxt] - V)
        keep = np.stack([ins, cross], axis=1).ravel()
        V = np.stack([V, X], axis=1).reshape(-1, 3)[keep]
        pid = np.repeat(pid, 2)[keep]
    return V, pid


def _clipped_polygons(
    Hn: np.ndarray, pts: np.ndarray, pid: np.ndarray, n_poly: int, w: int, h: int, guard: float
) -> tuple[list[np.ndarray], np.ndarray]:
    """Project and clip template polygons for a chunk of cameras.

    Returns ``polys`` (fixed-point int32 (k, 2) arrays with >= 3 vertices, ordered by image) and
    ``offsets`` (n+1,) so that image ``i`` owns ``polys[offsets[i]:offsets[i+1]]``.
    """
    n = len(Hn)
    V = (Hn @ pts).transpose(0, 2, 1).reshape(-1, 3)
    gid = (np.arange(n)[:, None] * n_poly + pid[None, :]).ravel()
    c, o = _planes(w, h, guard)
    V, gid = _clip_polygons(V, gid, c, o)
    offsets = np.zeros(n + 1, dtype=np.intp)
    if len(V) == 0:
        return [], offsets
    xy = np.rint(V[:, :2] / V[:, 2:] * _ONE).astype(np.int32)
    first = np.ones(len(gid), dtype=bool)
    first[1:] = gid[1:] != gid[:-1]
    starts = np.flatnonzero(first)
    ends = np.append(starts[1:], len(gid))
    good = (ends - starts) >= 3
    starts, ends = starts[good], ends[good]
    polys = [xy[s:e] for s, e in zip(starts.tolist(), ends.tolist())]
    img = gid[starts] // n_poly
    np.cumsum(np.bincount(img, minlength=n), out=offsets[1:])
    return polys, offsets


# --------------------------------------------------------------------------- edge images


def _render_chunk(
    Hc: np.ndarray,
    prep: _Prepared,
    w: int,
    h: int,
    thickness: int,
    line_type: int,
    physical: bool,
    supersample: int,
    out: np.ndarray,
) -> None:
    if physical:
        s = int(supersample)
        if s > 1:  # fine pixel centres: s * u + (s - 1) / 2
            S = np.array([[s, 0, (s - 1) / 2], [0, s, (s - 1) / 2], [0, 0, 1]], dtype=np.float64)
            Hc = S @ Hc
            line_type = cv2.LINE_8
        Hn = _normalise(Hc)
        polys, off = _clipped_polygons(Hn, prep.strip_pts, prep.strip_pid, prep.n_strips, w * s, h * s, 4.0)
        fine = np.empty((h * s, w * s), dtype=np.uint8) if s > 1 else None
        for i in range(len(Hn)):
            img = out[i] if fine is None else fine
            if fine is not None:
                fine[...] = 0
            for poly in polys[off[i] : off[i + 1]]:  # one call per strip: fillPoly is even-odd
                cv2.fillPoly(img, [poly], 255, line_type, SHIFT)
            if fine is not None:
                out[i] = cv2.resize(fine, (w, h), interpolation=cv2.INTER_AREA)
        return
    Hn = _normalise(Hc)
    runs, off = _visible_runs(Hn, prep, w, h, _guard_px(thickness))
    for i in range(len(Hn)):
        a, b = off[i], off[i + 1]
        if a != b:
            cv2.polylines(out[i], runs[a:b], False, 255, thickness, line_type, SHIFT)


_POOLS: dict[int, ThreadPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()


def _pool(workers: int) -> ThreadPoolExecutor:
    with _POOLS_LOCK:
        ex = _POOLS.get(workers)
        if ex is None:
            ex = _POOLS[workers] = ThreadPoolExecutor(workers, thread_name_prefix="sportscal-render")
        return ex


def _resolve_workers(workers: int | None) -> int:
    if workers is None:
        return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))
    return max(1, int(workers))


def render_edges(
    H: np.ndarray,
    template: Any,
    image_size: Sequence[int] = (320, 180),
    line_width_px: float | None = None,
    antialias: bool = True,
    physical_width: bool = False,
    supersample: int = 2,
    workers: int = 1,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Render the template's field markings, white (255) on black, uint8.

    Args:
        H: (3, 3) or (N, 3, 3) homographies field metres -> pixels (w > 0 in front).
        template: object with ``polylines`` (tuple of (K, 2) field metres), ``line_widths`` (m),
            ``surface``, ``length``, ``width`` (see ``sportscal_core.fields``).
        image_size: (width, height) px.
        line_width_px: constant stroke width in px, passed to OpenCV as its integer
            ``thickness`` (>= 1); default ``default_line_width_px(image_size)`` = 1 at 320x180,
            4 at 1280x720.  OpenCV strokes thickness t >= 2 about 2*floor((t+1)/2)+1 px wide
            (t=1: 1 px, ~1.35 px of ink with LINE_AA; t=4: 5 px, ~5.4 px), so the default keeps
            the ink width proportional to the image width.
        antialias: ``cv2.LINE_AA`` (else ``LINE_8``).
        physical_width: draw the painted width ``template.line_widths`` (m) in perspective
            instead: every line is filled as its projected strip polygon (exact, not a
            per-polyline approximation; ``line_width_px`` is then ignored).  Several times slower.
        supersample: physical mode only.  s > 1 (default 2): strips filled without
            antialiasing at s x the resolution and area-averaged down (coverage alpha; OpenCV's
            inclusive fill rule widens a strip by about 1/s px).  1: filled at the output
            resolution with ``antialias`` (widens by about 1.5 px with LINE_AA).
        workers: threads for a batch (chunks of 48 cameras rendered concurrently; OpenCV and
            most numpy work release the GIL).
        out: optional preallocated uint8 (h, w) / (N, h, w) array; it is cleared first.

    Template polylines are thinned once (Douglas-Peucker, ``SIMPLIFY_TOL_M`` = 1 mm) and cached
    per template object; consecutive points stay one ``cv2.polylines`` run until clipped.

    Returns:
        uint8 (h, w) for a single H, (N, h, w) for a batch.
    """
    Hb, single = _as_batch(H)
    w, h = _size(image_size)
    prep = _prepare(template)
    n = len(Hb)
    clear = False
    if out is None:
        out = np.zeros((n, h, w), dtype=np.uint8)  # calloc: pages are zeroed on first touch
    else:
        if out.dtype != np.uint8 or out.shape[-2:] != (h, w) or not out.flags.c_contiguous:
            raise ValueError("out must be a C-contiguous uint8 array of shape (N, h, w)")
        out = out.reshape(n, h, w)
        clear = True  # cleared chunk by chunk by the workers (cache-warm, in parallel)
    thickness = default_line_width_px((w, h)) if line_width_px is None else max(1, int(round(line_width_px)))
    if int(supersample) < 1:
        raise ValueError(f"supersample must be >= 1, got {supersample}")
    line_type = cv2.LINE_AA if antialias else cv2.LINE_8
    workers = _resolve_workers(workers)
    chunk = _CHUNK if not physical_width else 8
    spans = [(s, min(s + chunk, n)) for s in range(0, n, chunk)]

    def job(span: tuple[int, int]) -> None:
        s, e = span
        if clear:
            out[s:e] = 0
        _render_chunk(Hb[s:e], prep, w, h, thickness, line_type, physical_width, supersample, out[s:e])

    if workers == 1 or len(spans) == 1:
        for sp in spans:
            job(sp)
    else:
        list(_pool(workers).map(job, spans))
    return out[0] if single else out


def render_edges_batch(
    H: np.ndarray,
    template: Any,
    image_size: Sequence[int] = (320, 180),
    workers: int | None = None,
    **kwargs: Any,
) -> np.ndarray:
    """``render_edges`` for an (N, 3, 3) batch on ``workers`` threads (default: all usable CPUs)."""
    return render_edges(H, template, image_size, workers=_resolve_workers(workers), **kwargs)


def iter_render_edges(
    H: np.ndarray,
    template: Any,
    image_size: Sequence[int] = (320, 180),
    batch: int = 512,
    workers: int | None = None,
    **kwargs: Any,
) -> Iterator[tuple[int, np.ndarray]]:
    """Yield ``(start, images)`` for consecutive slices of ``batch`` cameras (bounded memory).

    The yielded buffer is reused: copy it if you keep it past the next iteration.
    """
    Hb, _ = _as_batch(H)
    w, h = _size(image_size)
    buf = np.zeros((min(batch, len(Hb)), h, w), dtype=np.uint8)
    for s in range(0, len(Hb), batch):
        e = min(s + batch, len(Hb))
        view = buf[: e - s]
        render_edges(Hb[s:e], template, (w, h), workers=_resolve_workers(workers), out=view, **kwargs)
        yield s, view


# --------------------------------------------------------------------------- surface mask


def render_surface_mask(
    H: np.ndarray,
    template: Any,
    image_size: Sequence[int] = (320, 180),
    soft_border_px: float = 0,
    antialias: bool = False,
) -> np.ndarray:
    """uint8 mask (255 = playing surface) of ``template.surface`` seen through ``H``.

    The polygon is clipped against the near plane and a guard band (homogeneous
    Sutherland-Hodgman), then filled.  With ``soft_border_px > 0`` the mask gets an outward alpha
    ramp: a pixel at Euclidean distance d px outside the surface has ``255 * max(0, 1 - d /
    soft_border_px)`` (inside stays 255); the ramp also sees surface just outside the frame.

    Returns (h, w) for a (3, 3) H, (N, h, w) for (N, 3, 3).
    """
    Hb, single = _as_batch(H)
    w, h = _size(image_size)
    prep = _prepare(template)
    pad = int(np.ceil(soft_border_px)) if soft_border_px > 0 else 0
    Wp, Hp = w + 2 * pad, h + 2 * pad
    Tpad = np.array([[1, 0, pad], [0, 1, pad], [0, 0, 1]], dtype=np.float64)
    Hn = _normalise(Tpad @ Hb)
    n = len(Hb)
    pid = np.zeros(prep.surface.shape[1], dtype=np.intp)
    polys, off = _clipped_polygons(Hn, prep.surface, pid, 1, Wp, Hp, 4.0)
    line_type = cv2.LINE_AA if antialias else cv2.LINE_8
    out = np.zeros((n, h, w), dtype=np.uint8)
    canvas = np.zeros((Hp, Wp), dtype=np.uint8)
    for i in range(n):
        canvas[...] = 0
        if off[i + 1] > off[i]:
            cv2.fillPoly(canvas, polys[off[i] : off[i + 1]], 255, line_type, SHIFT)
        if pad:
            outside = (canvas < 128).astype(np.uint8)
            d = cv2.distanceTransform(outside, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
            ramp = np.clip(255.0 * (1.0 - d / float(soft_border_px)), 0, 255)
            out[i] = np.maximum(canvas, np.rint(ramp).astype(np.uint8))[pad : pad + h, pad : pad + w]
        else:
            out[i] = canvas
    return out[0] if single else out


# --------------------------------------------------------------------------- distance images


def truncated_distance(
    edges: np.ndarray,
    truncation_px: float,
    threshold: int = 128,
    precise: bool = True,
) -> np.ndarray:
    """Truncated L2 distance (px, float32) from every pixel to the nearest edge pixel.

    Edge pixels are ``edges >= threshold``.  Distances above ``truncation_px`` (and every pixel of
    an image without edges) are set to ``truncation_px``.  ``precise`` uses
    ``DIST_MASK_PRECISE`` (exact Euclidean), else the 5x5 mask approximation.
    Accepts (h, w) or (N, h, w); returns the same shape.
    """
    e = np.asarray(edges)
    single = e.ndim == 2
    if single:
        e = e[None]
    if e.ndim != 3:
        raise ValueError(f"edges must be (h, w) or (N, h, w), got {np.shape(edges)}")
    mask = cv2.DIST_MASK_PRECISE if precise else cv2.DIST_MASK_5
    trunc = np.float32(truncation_px)
    out = np.empty(e.shape, dtype=np.float32)
    for i in range(len(e)):
        src = (e[i] < threshold).astype(np.uint8)  # nonzero = not an edge
        d = cv2.distanceTransform(src, cv2.DIST_L2, mask)
        np.minimum(d, trunc, out=out[i])
    return out[0] if single else out
