"""Plane geometry for the synthetic broadcast generator: clipped projection of planar patches and
perspective texture mapping of a patch into (a region of) an image.

Coordinates: image points are *continuous* pixel coordinates (pixel i covers [i, i + 1), as
``sportscal_core.camera``); OpenCV drawing and warping use pixel-index coordinates (centres at
integers), i.e. continuous - 0.5.  A canvas may be a reduced copy of the frame: ``scale`` is its
size over the frame's (0.5 for a half-resolution canvas), so continuous canvas = scale * frame.

A planar patch is described by a 3x3 ``G`` mapping patch coordinates (a, b) (metres) to
homogeneous frame pixels, with ``w > 0`` in front of the camera (as ``PTZCamera.homography`` and
:func:`plane_homography` build it).  Textures are sampled in patch metres: texel (v, u) of a
texture covering ``a0.., b0..`` at ``ppm`` texels per metre has its centre at
``(a0 + (u + 0.5) / ppm, b0 + (v + 0.5) / ppm)``.
"""
from __future__ import annotations

from typing import Callable

import cv2
import numpy as np

from ..engine import rdp_keep

SHIFT = 4
"""Fractional bits handed to OpenCV's drawing functions (1/16 px)."""
_ONE = float(1 << SHIFT)
W_EPS = 1e-6


def plane_homography(P: np.ndarray, origin, e1, e2) -> np.ndarray:
    """3x3 map of plane coordinates (a, b) -> homogeneous pixels for the 3-D plane
    ``origin + a e1 + b e2`` seen by projection matrix ``P`` (3, 4)."""
    P = np.asarray(P, dtype=np.float64)
    o = np.append(np.asarray(origin, dtype=np.float64), 1.0)
    return np.column_stack([P[:, :3] @ np.asarray(e1, float), P[:, :3] @ np.asarray(e2, float), P @ o])


def canvas_matrix(scale: float) -> np.ndarray:
    """Frame continuous pixels -> canvas pixel-index coordinates for a canvas ``scale`` x the frame."""
    return np.array([[scale, 0.0, -0.5], [0.0, scale, -0.5], [0.0, 0.0, 1.0]])


def clip_polygon(V: np.ndarray, size: tuple[int, int], guard: float = 8.0) -> np.ndarray | None:
    """Clip homogeneous pixel-index vertices ``V`` (k, 3) of a convex or simple polygon against
    ``w > eps`` and the image (index coordinates [-0.5, w - 0.5]) plus ``guard`` px (Sutherland-
    Hodgman in homogeneous coordinates, so edges passing behind the camera are cut correctly).
    Returns (m, 2) pixel-index vertices, or None when nothing is left."""
    V = np.asarray(V, dtype=np.float64)
    s = float(np.abs(V).max()) if V.size else 0.0
    if not np.isfinite(s) or s == 0:
        return None
    pts = (V / s).tolist()
    w, h = size
    x0, x1, y0, y1 = -0.5 - guard, w - 0.5 + guard, -0.5 - guard, h - 0.5 + guard
    # plane values g(p) = c . p - o for: w > eps, x >= x0 w, x <= x1 w, y >= y0 w, y <= y1 w
    planes = ((0.0, 0.0, 1.0, W_EPS), (1.0, 0.0, -x0, 0.0), (-1.0, 0.0, x1, 0.0),
              (0.0, 1.0, -y0, 0.0), (0.0, -1.0, y1, 0.0))
    for cx, cy, cw, o in planes:
        if not pts:
            return None
        g = [cx * p[0] + cy * p[1] + cw * p[2] - o for p in pts]
        if min(g) >= 0:
            continue
        if max(g) < 0:
            return None
        out = []
        n = len(pts)
        for k in range(n):
            p, q = pts[k], pts[(k + 1) % n]
            gp, gq = g[k], g[(k + 1) % n]
            if gp >= 0:
                out.append(p)
            if (gp >= 0) != (gq >= 0):
                t = gp / (gp - gq)
                out.append([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2])])
        pts = out
    if len(pts) < 3:
        return None
    a = np.asarray(pts)
    return a[:, :2] / a[:, 2:3]


def project_polygon(G: np.ndarray, pts: np.ndarray, size: tuple[int, int], scale: float = 1.0,
                    guard: float = 8.0) -> np.ndarray | None:
    """Pixel-index vertices (m, 2) on a canvas of ``size`` (= ``scale`` x the frame) of the plane
    polygon ``pts`` (k, 2) seen through ``G``, clipped; None when invisible."""
    p = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    V = np.column_stack([p, np.ones(len(p))]) @ (canvas_matrix(scale) @ G).T
    return clip_polygon(V, size, guard)


def fixed(pts: np.ndarray) -> np.ndarray:
    """Pixel-index float vertices -> OpenCV fixed-point int32 (SHIFT fractional bits)."""
    return np.rint(np.asarray(pts) * _ONE).astype(np.int32)


def fill(img: np.ndarray, polys: list[np.ndarray] | np.ndarray, colour, antialias: bool = False) -> None:
    """Fill pixel-index polygon(s) (float vertices) with ``colour`` (in place)."""
    if isinstance(polys, np.ndarray):
        polys = [polys]
    polys = [fixed(p) for p in polys if p is not None and len(p) >= 3]
    if polys:
        cv2.fillPoly(img, polys, colour, cv2.LINE_AA if antialias else cv2.LINE_8, SHIFT)


def max_stretch(G: np.ndarray, ab: np.ndarray) -> float:
    """Largest pixels-per-metre of ``G`` (patch metres -> pixels) over patch points ``ab`` (n, 2)
    (the largest singular value of the Jacobian, in closed form)."""
    ab = np.asarray(ab, dtype=np.float64).reshape(-1, 2)
    q = np.column_stack([ab, np.ones(len(ab))]) @ G.T
    ok = q[:, 2] > 0
    if not ok.any():
        return 0.0
    q = q[ok]
    wv = q[:, 2]
    xy = q[:, :2] / wv[:, None]
    J = (G[None, :2, :2] - xy[:, :, None] * G[None, 2, :2][:, None, :]) / wv[:, None, None]
    ssq = np.sum(J * J, axis=(1, 2))
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    s2 = 0.5 * (ssq + np.sqrt(np.maximum(ssq * ssq - 4 * det * det, 0.0)))
    return float(np.sqrt(s2.max()))


TexFn = Callable[[float, float, float, float, float], np.ndarray]
"""``make(a0, b0, ppm, tw, th) -> (th, tw, C) uint8``: texels of a patch region (see module doc)."""


def render_patch(dst: np.ndarray, G: np.ndarray, rect: tuple[float, float, float, float],
                 make: TexFn, scale: float = 1.0, max_ppm: float = 64.0, max_texels: int = 400_000,
                 min_ppm: float = 0.5, interp: int = cv2.INTER_LINEAR) -> np.ndarray | None:
    """Texture-map the patch ``rect`` = (a0, a1, b0, b1) seen through ``G`` into ``dst``.

    ``dst`` is a canvas ``scale`` x the frame; only the visible part of the patch is textured,
    at the patch's largest on-screen pixels per metre (capped by ``max_ppm`` and ``max_texels``).
    ``make`` renders the texels.  Pixels outside the patch are left alone.  Returns the clipped
    pixel-index polygon of the patch on the canvas (None when invisible).
    """
    h, w = dst.shape[:2]
    a0, a1, b0, b1 = rect
    corners = np.array([[a0, b0], [a1, b0], [a1, b1], [a0, b1]], dtype=np.float64)
    poly = project_polygon(G, corners, (w, h), scale, guard=2.0)
    if poly is None:
        return None
    Gc = canvas_matrix(scale) @ G
    # visible part of the patch: the clipped polygon back in patch coordinates
    Gi = np.linalg.inv(Gc)
    q = np.column_stack([poly, np.ones(len(poly))]) @ Gi.T
    ab = q[:, :2] / q[:, 2:3]
    va0, vb0 = np.maximum(ab.min(axis=0), [a0, b0])
    va1, vb1 = np.minimum(ab.max(axis=0), [a1, b1])
    if not (va1 > va0 and vb1 > vb0):
        return None
    ppm = float(np.clip(max_stretch(Gc, ab), min_ppm, max_ppm))
    area = (va1 - va0) * (vb1 - vb0)
    if area * ppm * ppm > max_texels:
        ppm = max(min_ppm * 0.1, float(np.sqrt(max_texels / area)))
    pad = 2.0 / ppm
    va0, vb0 = max(a0, va0 - pad), max(b0, vb0 - pad)
    va1, vb1 = min(a1, va1 + pad), min(b1, vb1 + pad)
    tw = max(2, int(np.ceil((va1 - va0) * ppm)))
    th = max(2, int(np.ceil((vb1 - vb0) * ppm)))
    tex = make(va0, vb0, ppm, tw, th)
    S = np.array([[1.0 / ppm, 0.0, va0 + 0.5 / ppm], [0.0, 1.0 / ppm, vb0 + 0.5 / ppm], [0.0, 0.0, 1.0]])
    M = Gc @ S
    x0 = max(0, int(np.floor(poly[:, 0].min())))
    y0 = max(0, int(np.floor(poly[:, 1].min())))
    x1 = min(w, int(np.ceil(poly[:, 0].max())) + 1)
    y1 = min(h, int(np.ceil(poly[:, 1].max())) + 1)
    if x1 <= x0 or y1 <= y0:
        return None
    Mr = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]]) @ M
    roi = dst[y0:y1, x0:x1]
    # the texture region is convex, so w > 0 at its corners means it lies wholly in front of the
    # camera: no pixel can sample it through a ray behind the camera
    tc = np.array([[0, 0, 1], [tw, 0, 1], [tw, th, 1], [0, th, 1]], dtype=np.float64) @ M.T
    if np.all(tc[:, 2] > 0):
        cv2.warpPerspective(tex, Mr, (x1 - x0, y1 - y0), dst=roi, flags=interp,
                            borderMode=cv2.BORDER_TRANSPARENT)
    else:
        tmp = cv2.warpPerspective(tex, Mr, (x1 - x0, y1 - y0), flags=interp,
                                  borderMode=cv2.BORDER_CONSTANT)
        m = np.zeros((y1 - y0, x1 - x0), np.uint8)
        fill(m, poly - [x0, y0], 255)
        np.copyto(roi, tmp.reshape(roi.shape), where=(m > 0).reshape(m.shape + (1,) * (roi.ndim - 2)))
    return poly


def project_points(P: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Continuous pixels (n, 2) and camera depths (n,) of 3-D field points X (n, 3)."""
    X = np.asarray(X, dtype=np.float64).reshape(-1, 3)
    q = X @ P[:, :3].T + P[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        return q[:, :2] / q[:, 2:3], q[:, 2]


def rdp(p: np.ndarray, tol: float) -> np.ndarray:
    """Ramer-Douglas-Peucker simplification of an open polyline (k, 2)."""
    return p[rdp_keep(p, tol)]
