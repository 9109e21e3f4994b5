"""Compiled inner loops of the refinement: robust residuals, cost and normal equations of
homographies against one distance-pyramid level, and the Levenberg-Marquardt search over
them.

This is the one place sportscal compiles Python (numba): the same computation as a chain
of numpy operations cost 0.4-1.3 ms per evaluation, almost all of it per-operation overhead
on arrays of a few thousand points, and a frame needs ~50 evaluations plus the LM
bookkeeping around each. Here an evaluation is tens of microseconds. The maths is
:mod:`sportscal_core.refine`'s (see there):

* forward residual: the observed truncated distance image sampled at the template points
  mapped by M (field metres -> level px, continuous pixel coordinates);
* backward residual: the template's top-down distance map (metres) sampled at each observed
  edge pixel mapped onto the field by M^-1, times the local image scale across the marking
  (px per metre), truncated;
* Geman-McClure robust cost scaled to 1 at the truncation, IRLS weights for the normal
  equations J^T W J and J^T W r with respect to vec(M) (row-major, 9 entries).

Bilinear sampling clamps at the border (OpenCV's BORDER_REPLICATE) with exact weights.
"""
from __future__ import annotations

import math

import cv2
import numba as nb
import numpy as np
from numba import types
from numba.extending import overload

_OUTSIDE = np.inf
"""Forward residual stored for template points outside the image (they are not counted)."""


def _value(maps, y, x, c):
    """maps[y, x, c] as a float: a float32 map's value, or a float16 map's stored as its
    uint16 bits (:func:`half_bits`; exact, so a kept float16 map needs no float32 copy)."""
    return float(maps[y, x, c])


@overload(_value)
def _value_compiled(maps, y, x, c):
    if maps.dtype == types.uint16:
        return lambda maps, y, x, c: _from_half(maps[y, x, c])
    return lambda maps, y, x, c: np.float64(maps[y, x, c])


@nb.njit(cache=True, nogil=True)
def _from_half(bits):
    """The float64 value of IEEE half-precision ``bits`` (uint16)."""
    b = np.int64(bits)
    sign = -1.0 if b & 0x8000 else 1.0
    exponent, mantissa = (b >> 10) & 0x1F, b & 0x3FF
    if exponent == 0:
        return sign * math.ldexp(float(mantissa), -24)  # zero and subnormals
    if exponent == 31:
        return sign * np.inf if mantissa == 0 else np.nan
    return sign * math.ldexp(float(1024 + mantissa), exponent - 25)


def half_bits(maps: np.ndarray) -> np.ndarray:
    """A map as the kernels read it in half precision: float16 values as uint16 bits (a
    view of ``maps`` when it is float16 already). A C-contiguous float32 map of at most 4
    channels is converted by OpenCV (SIMD: 0.2 ms for a 640x360x3 map, against 3.3 ms for
    numpy's float16 cast; the same bits, round to nearest even)."""
    if maps.dtype == np.float32 and maps.flags.c_contiguous and (
            maps.ndim == 2 or (maps.ndim == 3 and maps.shape[2] <= 4)):
        return cv2.convertFp16(maps).view(np.uint16)
    return np.asarray(maps, dtype=np.float16).view(np.uint16)


@nb.njit(cache=True, nogil=True, inline="always")
def _bilinear(maps, x, y):
    """(value, d/dx, d/dy) of an (h, w, 3) map (float32, or float16 as uint16 bits) at
    pixel-centre coordinates (x, y)."""
    h, w = maps.shape[0], maps.shape[1]
    x = min(max(x, 0.0), w - 1.0)
    y = min(max(y, 0.0), h - 1.0)
    x0, y0 = int(x), int(y)
    x1, y1 = min(x0 + 1, w - 1), min(y0 + 1, h - 1)
    fx, fy = x - x0, y - y0
    a, b = (1.0 - fx) * (1.0 - fy), fx * (1.0 - fy)
    c, d = (1.0 - fx) * fy, fx * fy
    out0 = (a * _value(maps, y0, x0, 0) + b * _value(maps, y0, x1, 0)
            + c * _value(maps, y1, x0, 0) + d * _value(maps, y1, x1, 0))
    out1 = (a * _value(maps, y0, x0, 1) + b * _value(maps, y0, x1, 1)
            + c * _value(maps, y1, x0, 1) + d * _value(maps, y1, x1, 1))
    out2 = (a * _value(maps, y0, x0, 2) + b * _value(maps, y0, x1, 2)
            + c * _value(maps, y1, x0, 2) + d * _value(maps, y1, x1, 2))
    return out0, out1, out2


@nb.njit(cache=True, nogil=True, inline="always")
def _fma32(a, b, c):
    """a * b + c of float32 values rounded once to float32 (exact product in float64)."""
    return np.float32(np.float64(a) * np.float64(b) + np.float64(c))


@nb.njit(cache=True, nogil=True, inline="always")
def _reflect(i, n):
    """Index i in [-1, n] of an axis of n pixels, reflected at the border as OpenCV's
    BORDER_REFLECT_101 (-1 -> 1, n -> n - 2)."""
    if i < 0:
        return min(1, n - 1)
    if i >= n:
        return max(n - 2, 0)
    return i


@nb.njit(cache=True, nogil=True, inline="always")
def _column_gradients(left, mid, right, side):
    """Sobel (d/dx, d/dy) at the middle two of four rows of pixel column ``mid`` (4-tuples of
    float32 values, rows top to bottom; ``left`` and ``right`` its neighbour columns), as
    ``cv2.Sobel(..., cv2.CV_32F, ksize=3, scale)`` computes them on this machine (``side``:
    the float32 scale): separable, the [1, 2, 1] smoothing times the scale a fused
    multiply-add. Returns (gx row 1, gx row 2, gy row 1, gy row 2)."""
    centre = np.float32(2.0) * side
    d0, d1, d2, d3 = (right[0] - left[0], right[1] - left[1], right[2] - left[2],
                      right[3] - left[3])
    s0 = _fma32(mid[0], centre, (left[0] + right[0]) * side)
    s1 = _fma32(mid[1], centre, (left[1] + right[1]) * side)
    s2 = _fma32(mid[2], centre, (left[2] + right[2]) * side)
    s3 = _fma32(mid[3], centre, (left[3] + right[3]) * side)
    return (_fma32(d0 + d2, side, d1 * centre), _fma32(d1 + d3, side, d2 * centre),
            s2 - s0, s3 - s1)


@nb.njit(cache=True, nogil=True, inline="always")
def _bilinear_sobel(dist, x, y, side):
    """(value, d/dx, d/dy) of an (h, w) float32 map and its 3x3 Sobel gradient (scale
    ``side``; BORDER_REFLECT_101) at pixel-centre coordinates 0 <= x < w - 1, 0 <= y < h - 1:
    the gradient of the four corner pixels computed here from their 4 x 4 neighbourhood, so
    the map needs no gradient channels."""
    h, w = dist.shape
    x0, y0 = int(x), int(y)
    fx, fy = x - x0, y - y0
    a, b = (1.0 - fx) * (1.0 - fy), fx * (1.0 - fy)
    c, d = (1.0 - fx) * fy, fx * fy
    r0, r3 = _reflect(y0 - 1, h), _reflect(y0 + 2, h)
    c0, c3 = _reflect(x0 - 1, w), _reflect(x0 + 2, w)
    left = (dist[r0, c0], dist[y0, c0], dist[y0 + 1, c0], dist[r3, c0])
    m0 = (dist[r0, x0], dist[y0, x0], dist[y0 + 1, x0], dist[r3, x0])
    m1 = (dist[r0, x0 + 1], dist[y0, x0 + 1], dist[y0 + 1, x0 + 1], dist[r3, x0 + 1])
    right = (dist[r0, c3], dist[y0, c3], dist[y0 + 1, c3], dist[r3, c3])
    gx00, gx10, gy00, gy10 = _column_gradients(left, m0, m1, side)
    gx01, gx11, gy01, gy11 = _column_gradients(m0, m1, right, side)
    out0 = a * m0[1] + b * m1[1] + c * m0[2] + d * m1[2]
    out1 = a * gx00 + b * gx01 + c * gx10 + d * gx11
    out2 = a * gy00 + b * gy01 + c * gy10 + d * gy11
    return out0, out1, out2


@nb.njit(cache=True, nogil=True, inline="always")
def _accumulate(jtj, jtr, j, weight, r):
    """Add weight * j j^T (upper triangle) and weight * j r to one candidate's sums."""
    for a in range(9):
        wa = weight * j[a]
        jtr[a] += wa * r
        for b in range(a, 9):
            jtj[a, b] += wa * j[b]


@nb.njit(cache=True, nogil=True)
def _ptz_homography(p, center, cx, cy, scale, base_tilt, h):
    """H (3, 3) into ``h`` of one PTZ camera: p log f (px), pan, tilt, roll (rad) [, centre
    (m), used instead of ``center`` when present]; see :func:`ptz_homographies`."""
    f = np.exp(p[0])
    cp, sp = np.cos(p[1]), np.sin(p[1])
    ct, st = np.cos(p[2]), np.sin(p[2])
    cr, sr = np.cos(p[3]), np.sin(p[3])
    cb, sb = np.cos(base_tilt), np.sin(base_tilt)
    if p.shape[0] > 4:
        c0, c1, c2 = p[4], p[5], p[6]
    else:
        c0, c1, c2 = center[0], center[1], center[2]
    # A = rot_z(roll) rot_x(tilt) rot_y(pan); R = A rot_x(base_tilt); H = K R [e1 e2 -C]
    a00, a01, a02 = cr * cp + sr * st * sp, sr * ct, sr * st * cp - cr * sp
    a10, a11, a12 = cr * st * sp - sr * cp, cr * ct, sr * sp + cr * st * cp
    a20, a21, a22 = ct * sp, -st, ct * cp
    r00, r01, r02 = a00, a01 * cb - a02 * sb, a01 * sb + a02 * cb
    r10, r11, r12 = a10, a11 * cb - a12 * sb, a11 * sb + a12 * cb
    r20, r21, r22 = a20, a21 * cb - a22 * sb, a21 * sb + a22 * cb
    t0 = -(r00 * c0 + r01 * c1 + r02 * c2)
    t1 = -(r10 * c0 + r11 * c1 + r12 * c2)
    t2 = -(r20 * c0 + r21 * c1 + r22 * c2)
    h[2, 0], h[2, 1], h[2, 2] = r20, r21, t2
    h[0, 0] = scale * (f * r00 + cx * r20)
    h[0, 1] = scale * (f * r01 + cx * r21)
    h[0, 2] = scale * (f * t0 + cx * t2)
    h[1, 0] = scale * (f * r10 + cy * r20)
    h[1, 1] = scale * (f * r11 + cy * r21)
    h[1, 2] = scale * (f * t1 + cy * t2)


@nb.njit(cache=True, nogil=True)
def ptz_homographies(params, centers, cx, cy, scale, base_tilt):
    """H (B, 3, 3) of PTZ cameras, ``scale`` times in x and y (a pyramid level); params
    (B, >= 4) log f (px), pan, tilt, roll (rad) [, centre (m)], centers (B, 3) used when
    params has no centre columns; principal point (cx, cy) px. The compiled twin of
    :func:`sportscal_core.camera.homographies` (test_refine checks they agree)."""
    h = np.empty((params.shape[0], 3, 3))
    for i in range(params.shape[0]):
        _ptz_homography(params[i], centers[i] if centers.shape[0] else params[i, 4:7], cx, cy,
                        scale, base_tilt, h[i])
    return h


@nb.njit(cache=True, nogil=True)
def points_near_view(m, points, width, height, margin):
    """(N,) bool: template points (N, 3) that some M (B, 3, 3) maps in front of the camera
    and at most ``margin`` of the image size (width x height px) beyond its border."""
    near = np.zeros(points.shape[0], np.bool_)
    lo_x, hi_x = -margin * width, (1.0 + margin) * width
    lo_y, hi_y = -margin * height, (1.0 + margin) * height
    for p in range(points.shape[0]):
        px, py, pw = points[p, 0], points[p, 1], points[p, 2]
        for i in range(m.shape[0]):
            qz = m[i, 2, 0] * px + m[i, 2, 1] * py + m[i, 2, 2] * pw
            if qz <= 0.0:
                continue
            u = (m[i, 0, 0] * px + m[i, 0, 1] * py + m[i, 0, 2] * pw) / qz
            v = (m[i, 1, 0] * px + m[i, 1, 1] * py + m[i, 1, 2] * pw) / qz
            if lo_x < u < hi_x and lo_y < v < hi_y:
                near[p] = True
                break
    return near


@nb.njit(cache=True, nogil=True)
def _inverse3(a, out):
    """Inverse of a 3x3 matrix into ``out``; False (out untouched) if singular or not finite."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    if not np.isfinite(det) or abs(det) < 1e-300:
        return False
    inv = 1.0 / det
    out[0, 0], out[1, 0], out[2, 0] = c00 * inv, c01 * inv, c02 * inv
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * inv
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * inv
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * inv
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * inv
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * inv
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * inv
    return True


@nb.njit(cache=True, nogil=True)
def _align_one(mi, problem, n_ref, with_normal, vi, rf, rb, jtj, jtr):
    """Robust cost and points in view of one homography M (3, 3) (see :func:`align_batch`);
    fills rf (N,), rb (K,) and, ``with_normal``, J^T W J (9, 9) and J^T W r (9) w.r.t.
    vec(M) into jtj, jtr (vi: 3x3 scratch). n_ref: template points in view at the start of
    an LM run (< 0: the current count); fewer in view later count as unaligned."""
    points, level_maps, edge_px, field_map, to_map, t, s2, backward_weight = problem
    n, k = points.shape[0], edge_px.shape[0]
    h, w = level_maps.shape[0], level_maps.shape[1]
    hm, wm = field_map.shape[0], field_map.shape[1]
    side = np.float32(to_map[3])
    rho_scale = (t * t + s2) / (t * t)
    rf[:] = _OUTSIDE
    rb[:] = t
    jtj[:] = 0.0
    jtr[:] = 0.0
    if not _inverse3(mi, vi):
        return 1.0, 0
    jf = np.zeros(9)
    jtj_f, jtr_f = np.zeros((9, 9)), np.zeros(9)
    jtj_b, jtr_b = np.zeros((9, 9)), np.zeros(9)
    rho_f = 0.0
    count = 0
    for p in range(n):
        px, py, pw = points[p, 0], points[p, 1], points[p, 2]
        qz = mi[2, 0] * px + mi[2, 1] * py + mi[2, 2] * pw
        if qz <= 1e-12:
            continue
        iz = 1.0 / qz
        u = (mi[0, 0] * px + mi[0, 1] * py + mi[0, 2] * pw) * iz
        v = (mi[1, 0] * px + mi[1, 1] * py + mi[1, 2] * pw) * iz
        if u < 0.5 or u > w - 0.5 or v < 0.5 or v > h - 0.5:
            continue
        d, gx, gy = _bilinear(level_maps, u - 0.5, v - 0.5)
        d = min(d, t)  # the maps may be truncated farther than this problem's truncation
        count += 1
        rf[p] = d
        rho_f += d * d / (d * d + s2) * rho_scale
        if with_normal and d < t:
            c0, c1 = gx * iz, gy * iz
            c2 = -(gx * u + gy * v) * iz
            jf[0], jf[1], jf[2] = c0 * px, c0 * py, c0 * pw
            jf[3], jf[4], jf[5] = c1 * px, c1 * py, c1 * pw
            jf[6], jf[7], jf[8] = c2 * px, c2 * py, c2 * pw
            _accumulate(jtj_f, jtr_f, jf, s2 / (d * d + s2) ** 2, d)
    n_ref = count if n_ref < 0 else max(n_ref, count)
    f = (rho_f + n_ref - count) / max(n_ref, 1) if count >= 8 else 1.0
    rho_b = 0.0
    for e in range(k):
        ex, ey, ew = edge_px[e, 0], edge_px[e, 1], edge_px[e, 2]
        yz = vi[2, 0] * ex + vi[2, 1] * ey + vi[2, 2] * ew
        r = t
        if yz > 1e-12:
            y0 = (vi[0, 0] * ex + vi[0, 1] * ey + vi[0, 2] * ew) / yz
            y1 = (vi[1, 0] * ex + vi[1, 1] * ey + vi[1, 2] * ew) / yz
            mx = y0 * to_map[0] + to_map[1]
            my = y1 * to_map[0] + to_map[2]
            if mx >= 0.0 and mx < wm - 1 and my >= 0.0 and my < hm - 1:
                dist, g0, g1 = _bilinear_sobel(field_map, mx, my, side)
                # d pixel / d field (2x2) at this point, and the image distance
                # field distance / |J^-T grad|; isotropic where the gradient is undefined
                qz = mi[2, 0] * y0 + mi[2, 1] * y1 + mi[2, 2]
                izb = 1.0 / qz
                ub = (mi[0, 0] * y0 + mi[0, 1] * y1 + mi[0, 2]) * izb
                vb = (mi[1, 0] * y0 + mi[1, 1] * y1 + mi[1, 2]) * izb
                j00 = (mi[0, 0] - ub * mi[2, 0]) * izb
                j01 = (mi[0, 1] - ub * mi[2, 1]) * izb
                j10 = (mi[1, 0] - vb * mi[2, 0]) * izb
                j11 = (mi[1, 1] - vb * mi[2, 1]) * izb
                det_j = abs(j00 * j11 - j01 * j10)
                g_norm = np.sqrt(g0 * g0 + g1 * g1)
                scale = np.sqrt(det_j)
                if g_norm > 0.3:
                    n0, n1 = g0 / g_norm, g1 / g_norm
                    a0 = j11 * n0 - j10 * n1
                    a1 = j00 * n1 - j01 * n0
                    norm = np.sqrt(a0 * a0 + a1 * a1)
                    scale = det_j / norm if norm > 0.0 else np.inf
                r = dist * scale
                if not np.isfinite(r) or r > t:
                    r = t
                if with_normal and r < t:
                    # d r / d M_ij = -scale (g' M^-1)_i y_j, g' = (g0, g1, -g.y)
                    g2 = -(g0 * y0 + g1 * y1)
                    for a in range(3):
                        cb = -scale * (g0 * vi[0, a] + g1 * vi[1, a] + g2 * vi[2, a])
                        jf[3 * a], jf[3 * a + 1], jf[3 * a + 2] = cb * y0, cb * y1, cb
                    _accumulate(jtj_b, jtr_b, jf, s2 / (r * r + s2) ** 2, r)
        rb[e] = r
        rho_b += r * r / (r * r + s2) * rho_scale
    b_cost = rho_b / k if k > 0 else 1.0
    if with_normal:
        wf, wb = 1.0 / max(count, 1), backward_weight / max(k, 1)
        for a in range(9):
            jtr[a] = wf * jtr_f[a] + wb * jtr_b[a]
            for b in range(a, 9):
                jtj[a, b] = jtj[b, a] = wf * jtj_f[a, b] + wb * jtj_b[a, b]
    return (f + backward_weight * b_cost) / (1.0 + backward_weight), count


@nb.njit(cache=True, nogil=True)
def align_batch(m, problem):
    """Residuals and robust cost of homographies M (B, 3, 3) (field metres -> level px); a
    singular or non-finite M explains nothing (cost 1).

    ``problem`` = (points, level_maps, edge_px, field_map, to_map, truncation, sigma2,
    backward_weight): points (N, 3) homogeneous template points (m); level_maps (h, w, 3)
    observed truncated distance (level px, truncated at or beyond ``truncation``) and its
    gradient, float32 or float16 as uint16 bits (:func:`half_bits`); edge_px (K, 3)
    homogeneous observed edge pixel centres (level px); field_map (hm, wm) float32 template
    distance (m; its gradient is computed where sampled: :func:`_bilinear_sobel`); to_map
    (4,) scale, x offset, y offset of field metres -> field-map pixels and the gradient's
    scale (1 / 8 px per field-map pixel, m); truncation (level px); sigma2 the Geman-McClure
    scale (px^2); the backward term's weight.

    Returns cost (B,) in [0, 1], n_in (B,) points in view, rf (B, N) forward residuals
    (inf outside the view) and rb (B, K) backward residuals.
    """
    nb_, n, k = m.shape[0], problem[0].shape[0], problem[2].shape[0]
    cost = np.ones(nb_)
    n_in = np.zeros(nb_, np.int64)
    rf = np.empty((nb_, n))
    rb = np.empty((nb_, k))
    jtj, jtr, vi = np.empty((9, 9)), np.empty(9), np.empty((3, 3))
    for i in range(nb_):
        cost[i], n_in[i] = _align_one(m[i], problem, -1, False, vi, rf[i], rb[i], jtj, jtr)
    return cost, n_in, rf, rb


CAMERA, HOMOGRAPHY = 0, 1
"""Parametrisations of :func:`lm_batch`."""
CAMERA_STEPS = np.array([1e-6, 1e-7, 1e-7, 1e-7, 1e-5, 1e-5, 1e-5])
"""Central-difference steps of log f, pan, tilt, roll (rad) and the centre (m)."""


@nb.njit(cache=True, nogil=True)
def _model(kind, p, center, m0, camera, out):
    """M (3, 3) into ``out`` of parameters p: a PTZ camera (``camera`` = cx, cy, scale,
    base tilt) or M0 (I + A(p)) with the 8 free entries of A."""
    if kind == CAMERA:
        _ptz_homography(p, center, camera[0], camera[1], camera[2], camera[3], out)
        return
    for i in range(3):
        for j in range(3):
            acc = m0[i, j]
            for k in range(3):
                if 3 * k + j < 8:
                    acc += m0[i, k] * p[3 * k + j]
            out[i, j] = acc


@nb.njit(cache=True, nogil=True)
def _model_jacobian(kind, p, center, m0, camera, out):
    """dvec(M)/dp (9, P) into ``out`` (central differences for the camera; exact for the
    homography, where it is constant)."""
    npar = p.shape[0]
    if kind == HOMOGRAPHY:
        out[:] = 0.0
        for q in range(npar):  # dM / dA_kj = M0[:, k] e_j^T
            k, j = q // 3, q % 3
            for i in range(3):
                out[3 * i + j, q] = m0[i, k]
        return
    hp, hm = np.empty((3, 3)), np.empty((3, 3))
    probe = p.copy()
    for q in range(npar):
        step = CAMERA_STEPS[q]
        probe[q] = p[q] + step
        _model(kind, probe, center, m0, camera, hp)
        probe[q] = p[q] - step
        _model(kind, probe, center, m0, camera, hm)
        probe[q] = p[q]
        for e in range(9):
            out[e, q] = (hp[e // 3, e % 3] - hm[e // 3, e % 3]) / (2.0 * step)


@nb.njit(cache=True, nogil=True)
def _solve_spd(a, b, x):
    """Solve a x = b for a small symmetric positive definite a (Cholesky); False if a is
    not positive definite."""
    n = a.shape[0]
    lo = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            acc = a[i, j]
            for k in range(j):
                acc -= lo[i, k] * lo[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                lo[i, i] = np.sqrt(acc)
            else:
                lo[i, j] = acc / lo[j, j]
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= lo[i, k] * x[k]
        x[i] = acc / lo[i, i]
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, n):
            acc -= lo[k, i] * x[k]
        x[i] = acc / lo[i, i]
    return True


@nb.njit(cache=True, nogil=True)
def lm_batch(kind, params, centers, m0, camera, problem, iterations):
    """Levenberg-Marquardt on the robust cost for each of B starts independently.

    kind: CAMERA (params (B, 4 or 7) log f, pan, tilt, roll [, centre]; centers (B, 3) when
    the centre is not a parameter; camera = (cx, cy, level scale, base tilt)) or HOMOGRAPHY
    (params (B, 8) of M0 (I + A); m0 (B, 3, 3)). A step is accepted only if the cost
    drops; the damping grows x8 on a rejected step (at most 4 tries per iteration) and
    shrinks x0.3 on an accepted one; a run ends after ``iterations`` or when an iteration
    gains less than 0.1 % of the cost. Points in view at the start are the reference: a
    step that moves the view off the markings does not look cheaper.

    Returns (params (B, P), cost (B,)).
    """
    nb_, npar = params.shape
    n, k = problem[0].shape[0], problem[2].shape[0]
    out = params.copy()
    cost = np.ones(nb_)
    rf, rb = np.empty(n), np.empty(k)
    jtj, jtr = np.empty((9, 9)), np.empty(9)
    vi, m, mt = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    d = np.empty((9, npar))
    a, g = np.empty((npar, npar)), np.empty(npar)
    damped, delta, trial = np.empty((npar, npar)), np.empty(npar), np.empty(npar)
    for b in range(nb_):
        p = out[b]
        center = centers[b] if centers.shape[0] else p[:3]
        start = m0[b] if m0.shape[0] else m
        _model(kind, p, center, start, camera, m)
        c, n_ref = _align_one(m, problem, -1, iterations > 0, vi, rf, rb, jtj, jtr)
        cost[b] = c
        if not c < 1.0:
            continue
        mu = 1e-3
        for it in range(iterations):
            if it:
                _align_one(m, problem, n_ref, True, vi, rf, rb, jtj, jtr)
            _model_jacobian(kind, p, center, start, camera, d)
            # normal equations in the parameters: D^T (J^T W J) D, D^T J^T W r
            for i in range(npar):
                acc = 0.0
                for e in range(9):
                    acc += d[e, i] * jtr[e]
                g[i] = -acc
                for j in range(i, npar):
                    acc = 0.0
                    for e in range(9):
                        de = 0.0
                        for f in range(9):
                            de += jtj[e, f] * d[f, j]
                        acc += d[e, i] * de
                    a[i, j] = a[j, i] = acc
            gain = 0.0
            for _ in range(4):
                for i in range(npar):
                    for j in range(npar):
                        damped[i, j] = a[i, j]
                    damped[i, i] += mu * (a[i, i] + 1e-12)
                if not _solve_spd(damped, g, delta):
                    mu *= 8.0
                    continue
                for i in range(npar):
                    trial[i] = p[i] + delta[i]
                _model(kind, trial, center, start, camera, mt)
                ct, _ = _align_one(mt, problem, n_ref, False, vi, rf, rb, jtj, jtr)
                if ct < c:
                    gain = c - ct
                    p[:] = trial
                    m[:] = mt
                    c = ct
                    mu = max(mu * 0.3, 1e-7)
                    break
                mu *= 8.0
            cost[b] = c
            if not gain > 1e-3 * c:
                break
    return out, cost


@nb.njit(cache=True, nogil=True)
def camera_normal_equations(p, center, camera, problem):
    """(cost, J^T W J (9, 9), J^T W r (9) w.r.t. vec(M), dvec(M)/dp (9, P)) of the robust
    cost at PTZ parameters p (log f, pan, tilt, roll [, centre]; ``center`` (3,) when p has
    no centre): what :func:`lm_batch` solves with, at p itself (camera and problem as there).
    D^T (J^T W J) D and D^T J^T W r are the Gauss-Newton matrix and gradient in p."""
    n, k = problem[0].shape[0], problem[2].shape[0]
    rf, rb = np.empty(n), np.empty(k)
    jtj, jtr = np.empty((9, 9)), np.empty(9)
    vi, m = np.empty((3, 3)), np.empty((3, 3))
    d = np.empty((9, p.shape[0]))
    _model(CAMERA, p, center, m, camera, m)
    cost, _ = _align_one(m, problem, -1, True, vi, rf, rb, jtj, jtr)
    _model_jacobian(CAMERA, p, center, m, camera, d)
    return cost, jtj, jtr, d
