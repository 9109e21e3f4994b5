"""Evaluation metrics: IoU_part, IoU_whole, reprojection errors, WorldCup helpers.

Frames and units (see DESIGN.md):

* Every homography is ``H_field_to_image``: a 3x3 array mapping field metres
  ``(X, Y, 1)`` on the plane Z = 0 to pixels ``(u, v, 1)`` of the full-resolution
  frame, up to an arbitrary non-zero scale (of either sign).
* ``image_size`` is ``(width, height)`` in pixels; the image is the continuous
  rectangle ``[0, width] x [0, height]``.
* ``field_rect`` is ``(x0, y0, x1, y1)`` in field metres, ``x0 < x1``, ``y0 < y1``.

Visibility rule (which points of the field plane a homography "sees")
--------------------------------------------------------------------
A homography is only defined up to scale, so the sign of the homogeneous ``w`` of
``H @ (X, Y, 1)`` alone cannot say whether a point is in front of the camera. The rule
used here: the ray through the **image centre** is assumed to meet the field plane in
front of the camera (true for every broadcast camera, which looks down at the pitch).
With ``q = inv(H) @ (w/2, h/2, 1)``, ``s = sign(q[2])``; a field point is in front iff
``s * (H @ (X, Y, 1))[2] > 0``, and *visible* iff it is in front and its projection lies
in the image rectangle. Equivalently: an image point sees the field plane iff it lies on
the same side of the horizon line (third row of ``inv(H)``) as the image centre. The rule
is invariant to the scale of ``H`` (any sign). In the degenerate case where the horizon
passes exactly through the image centre, ``s = -sign(det H)`` is used (valid for an
un-mirrored camera above the field, with a right-handed field frame, Z up).

Implementation
--------------
Under this rule each of "in front", "u >= 0", "u <= w", "v >= 0", "v <= h" is a linear
half-plane in field coordinates (e.g. ``u <= w`` <=> ``s (w h3 - h1) . P >= 0`` given
``s h3 . P > 0``). The region a homography sees is therefore the field rectangle clipped by
five half-planes: a convex polygon, computed exactly (Sutherland-Hodgman) and measured
with the shoelace formula. This is the literature's "warp the image rectangle into the
template plane" (Sharma et al.; Chen & Little, SCCvSD ``iou_util``) without the
rasterisation step, so it has no quantisation error; a grid mode (``resolution_m``) samples
the field at cell centres like the literature's template masks, for cross-checks.
SCCvSD's own numbers come from a 1-yard template raster (115 x 74 samples) and so differ
from the exact value by up to about a percent.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from .camera import NEAR_W

__all__ = [
    "WORLDCUP_FIELD_RECT",
    "WORLDCUP_IMAGE_SIZE",
    "WORLDCUP_TEMPLATE_TO_FIELD",
    "YARD_M",
    "front_sign",
    "iou_part",
    "iou_whole",
    "load_worldcup_homographies",
    "reprojection_error_m",
    "reprojection_error_px",
    "summarize",
    "visible_polygon",
    "worldcup_homography_to_field",
]

YARD_M: float = 0.9144
"""One yard in metres."""

WORLDCUP_TEMPLATE_TO_FIELD: np.ndarray = np.array(
    [[YARD_M, 0.0, 0.0], [0.0, -YARD_M, YARD_M * 74.0], [0.0, 0.0, 1.0]]
)
"""M: UoT template yards (x_t, y_t, 1) -> field metres (X, Y, 1); X = 0.9144 x_t,
Y = 0.9144 (74 - y_t). ``H_template_to_image = H_field_to_image @ M``."""
WORLDCUP_TEMPLATE_TO_FIELD.setflags(write=False)

WORLDCUP_FIELD_RECT: tuple[float, float, float, float] = (0.0, 0.0, 115.0 * YARD_M, 74.0 * YARD_M)
"""The 115 x 74 yd template rectangle in field metres: (0, 0, 105.156, 67.6656)."""

WORLDCUP_IMAGE_SIZE: tuple[int, int] = (1280, 720)
"""(width, height) in pixels of the WorldCup 2014 frames."""

Rect = Sequence[float]
Polygon = list[tuple[float, float]]


# --------------------------------------------------------------------------- validation
def _as_h(H: object, name: str) -> np.ndarray:
    a = np.asarray(H, dtype=np.float64)
    if a.shape != (3, 3):
        raise ValueError(f"{name}: expected a 3x3 homography, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: homography has non-finite entries")
    n = np.linalg.norm(a)
    if n == 0.0:
        raise ValueError(f"{name}: homography is all zeros")
    a = a / n  # conditioning only; every metric is scale invariant
    if abs(np.linalg.det(a)) < 1e-14:
        raise ValueError(f"{name}: homography is singular")
    return a


def _as_rect(field_rect: Rect) -> tuple[float, float, float, float]:
    try:
        x0, y0, x1, y1 = (float(v) for v in field_rect)
    except (TypeError, ValueError) as e:
        raise ValueError(f"field_rect must be (x0, y0, x1, y1) in metres: {e}") from None
    if not (x1 > x0 and y1 > y0) or not all(map(math.isfinite, (x0, y0, x1, y1))):
        raise ValueError(f"field_rect must satisfy x0 < x1, y0 < y1 (got {field_rect!r})")
    return x0, y0, x1, y1


def _as_size(image_size: Sequence[int]) -> tuple[float, float]:
    try:
        w, h = (float(v) for v in image_size)
    except (TypeError, ValueError) as e:
        raise ValueError(f"image_size must be (width, height) in pixels: {e}") from None
    if not (w > 0 and h > 0) or not (math.isfinite(w) and math.isfinite(h)):
        raise ValueError(f"image_size must be positive (got {image_size!r})")
    return w, h


# --------------------------------------------------------------------------- geometry
def front_sign(H: np.ndarray, image_size: Sequence[int]) -> float:
    """Sign s (+1 or -1) such that field points in front of the camera of ``H`` have
    ``s * (H @ (X, Y, 1))[2] > 0`` (module docstring: image-centre rule).

    ``H``: H_field_to_image, any scale; ``image_size``: (width, height) px.
    """
    Hn = _as_h(H, "H")
    w, h = _as_size(image_size)
    q2 = np.linalg.solve(Hn, np.array([w / 2.0, h / 2.0, 1.0]))[2]
    if q2 != 0.0:
        return 1.0 if q2 > 0 else -1.0
    return -1.0 if np.linalg.det(Hn) > 0 else 1.0


def _rect_poly(r: tuple[float, float, float, float]) -> Polygon:
    x0, y0, x1, y1 = r
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _clip(poly: Polygon, a: float, b: float, c: float) -> Polygon:
    """Sutherland-Hodgman: keep the part of convex ``poly`` with a x + b y + c >= 0."""
    n = len(poly)
    if n == 0:
        return poly
    vals = [a * x + b * y + c for x, y in poly]
    if min(vals) >= 0.0:
        return poly
    if max(vals) < 0.0:
        return []
    out: Polygon = []
    for i in range(n):
        j = (i + 1) % n
        p, vp, vq = poly[i], vals[i], vals[j]
        if vp >= 0.0:
            out.append(p)
        if (vp >= 0.0) != (vq >= 0.0):
            q = poly[j]
            t = vp / (vp - vq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _area(poly: Polygon) -> float:
    """Shoelace area (absolute) of a simple polygon."""
    n = len(poly)
    if n < 3:
        return 0.0
    s = 0.0
    xp, yp = poly[-1]
    for x, y in poly:
        s += xp * y - x * yp
        xp, yp = x, y
    return abs(s) * 0.5


def _view_halfplanes(Hn: np.ndarray, image_size: Sequence[int]) -> list[tuple[float, float, float]]:
    """Five half-planes (a, b, c): a X + b Y + c >= 0 in field metres, whose intersection
    is the part of the field plane that ``Hn`` sees (in front and inside the image)."""
    w, h = _as_size(image_size)
    S = front_sign(Hn, image_size) * Hn
    h1, h2, h3 = S[0], S[1], S[2]
    rows = (h3, h1, w * h3 - h1, h2, h * h3 - h2)
    return [(float(r[0]), float(r[1]), float(r[2])) for r in rows]


def visible_polygon(H: np.ndarray, image_size: Sequence[int], field_rect: Rect) -> Polygon:
    """Exact region of ``field_rect`` seen by ``H`` (H_field_to_image), as a convex polygon
    of field points in metres (empty list when nothing is seen)."""
    poly = _rect_poly(_as_rect(field_rect))
    for a, b, c in _view_halfplanes(_as_h(H, "H"), image_size):
        poly = _clip(poly, a, b, c)
    return poly


def _visible_mask_grid(Hn: np.ndarray, image_size: Sequence[int], xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    w, h = _as_size(image_size)
    S = front_sign(Hn, image_size) * Hn
    X, Y = xs[None, :], ys[:, None]
    pw = S[2, 0] * X + (S[2, 1] * Y + S[2, 2])
    pu = S[0, 0] * X + (S[0, 1] * Y + S[0, 2])
    pv = S[1, 0] * X + (S[1, 1] * Y + S[1, 2])
    return (pw > NEAR_W * np.abs(S).max()) & (pu >= 0) & (pu <= w * pw) & (pv >= 0) & (pv <= h * pw)


# --------------------------------------------------------------------------- IoU
def iou_part(
    H_est: np.ndarray,
    H_true: np.ndarray,
    image_size: Sequence[int],
    field_rect: Rect,
    resolution_m: float | None = None,
) -> float:
    """IoU_part: area of ``field_rect`` seen by both homographies over the area seen by
    either (visibility rule in the module docstring).

    ``H_est``, ``H_true``: H_field_to_image (any scale/sign); ``image_size``: (width,
    height) px of the frame; ``field_rect``: (x0, y0, x1, y1) field metres.
    ``resolution_m=None`` (default): exact polygon areas (no quantisation, ~0.1 ms).
    A float: sample the rectangle at cell centres of that spacing in metres (literature
    style raster; quantisation error ~ perimeter * resolution / area).
    Returns a value in [0, 1]; 0.0 when neither sees any of the rectangle.
    """
    He, Ht = _as_h(H_est, "H_est"), _as_h(H_true, "H_true")
    rect = _as_rect(field_rect)
    if resolution_m is not None:
        r = float(resolution_m)
        if not r > 0:
            raise ValueError(f"resolution_m must be > 0 (got {resolution_m!r})")
        x0, y0, x1, y1 = rect
        nx, ny = max(1, round((x1 - x0) / r)), max(1, round((y1 - y0) / r))
        xs = x0 + (np.arange(nx) + 0.5) * ((x1 - x0) / nx)
        ys = y0 + (np.arange(ny) + 0.5) * ((y1 - y0) / ny)
        me = _visible_mask_grid(He, image_size, xs, ys)
        mt = _visible_mask_grid(Ht, image_size, xs, ys)
        union = int(np.count_nonzero(me | mt))
        return float(np.count_nonzero(me & mt)) / union if union else 0.0

    pe = _view_halfplanes(He, image_size)
    pt = _view_halfplanes(Ht, image_size)
    base = _rect_poly(rect)
    poly_e = base
    for hp in pe:
        poly_e = _clip(poly_e, *hp)
    poly_t = base
    for hp in pt:
        poly_t = _clip(poly_t, *hp)
    poly_i = poly_e
    for hp in pt:
        poly_i = _clip(poly_i, *hp)
    a_e, a_t, a_i = _area(poly_e), _area(poly_t), _area(poly_i)
    union = a_e + a_t - a_i
    if union <= 0.0:
        return 0.0
    return float(min(1.0, max(0.0, a_i / union)))


def iou_whole(
    H_est: np.ndarray,
    H_true: np.ndarray,
    field_rect: Rect,
    image_size: Sequence[int] | None = None,
) -> float:
    """IoU_whole: IoU in the field plane of ``field_rect`` R and its image
    G = T(R), T = inv(H_true) @ H_est (template warped into the image by H_est, then back
    to the field by the ground truth). Exact polygon areas.

    ``H_est``, ``H_true``: H_field_to_image (any scale/sign); ``field_rect``: field metres.
    ``image_size`` (width, height) px, optional: when given, points of R behind the
    estimated camera, or whose pixel is above the true horizon (its true ray misses the
    ground), have no ground image and are dropped from G (visibility rule in the module
    docstring). Without it G is the plain projective image of R.
    If G is unbounded (R's estimated image crosses the true horizon, i.e. T sends part of
    R to infinity) the IoU is 0.0 (its limit).
    """
    He, Ht = _as_h(H_est, "H_est"), _as_h(H_true, "H_true")
    rect = _as_rect(field_rect)
    T = np.linalg.solve(Ht, He)
    T = T / np.linalg.norm(T)
    poly = _rect_poly(rect)
    if image_size is not None:
        se = front_sign(He, image_size)
        st = front_sign(Ht, image_size)
        poly = _clip(poly, *(float(v) for v in se * He[2]))
        want = se * st  # required sign of (T P)[2] for a pixel on the true ground side
    else:
        want = 0.0
    if len(poly) < 3:
        return 0.0
    t1, t2, t3 = T[0], T[1], T[2]
    ws = [t3[0] * x + t3[1] * y + t3[2] for x, y in poly]
    scale = float(np.abs(t3).sum()) * max(1.0, *(abs(v) for v in rect))
    eps = 1e-12 * scale
    if min(ws) > eps:
        sigma = 1.0
    elif max(ws) < -eps:
        sigma = -1.0
    else:  # the vanishing line of T meets R (or V): G is unbounded, IoU -> 0
        return 0.0
    if want and sigma != want:
        return 0.0  # every estimated pixel is above the true horizon: G is empty

    def mapped(p: Polygon) -> Polygon:
        out = []
        for x, y in p:
            wq = t3[0] * x + t3[1] * y + t3[2]
            out.append(((t1[0] * x + t1[1] * y + t1[2]) / wq, (t2[0] * x + t2[1] * y + t2[2]) / wq))
        return out

    a_g = _area(mapped(poly))
    # G ∩ R = T(V ∩ T^-1(R)); T^-1(R) is 4 half-planes in the estimate's field coordinates
    x0, y0, x1, y1 = rect
    inter = poly
    for row in (t1 - x0 * t3, x1 * t3 - t1, t2 - y0 * t3, y1 * t3 - t2):
        r = sigma * row
        inter = _clip(inter, float(r[0]), float(r[1]), float(r[2]))
    a_i = _area(mapped(inter))
    a_r = (x1 - x0) * (y1 - y0)
    union = a_g + a_r - a_i
    if not union > 0.0 or not math.isfinite(union):
        return 0.0
    return float(min(1.0, max(0.0, a_i / union)))


# --------------------------------------------------------------------------- reprojection
def _project(H: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Homogeneous projection of (N, 2) points: returns (xy (N, 2), w (N,))."""
    ph = pts @ H[:, :2].T + H[:, 2]
    w = ph[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = ph[:, :2] / w[:, None]
    return xy, w


def _as_points(points: object, name: str) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1 and p.shape == (2,):
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name}: expected an (N, 2) array, got shape {p.shape}")
    return p


def reprojection_error_px(
    H_est: np.ndarray,
    H_true: np.ndarray,
    points_field: np.ndarray,
    image_size: Sequence[int] | None = None,
) -> np.ndarray:
    """Per-point image distance (pixels) between the projections of field points
    ``points_field`` ((N, 2) metres, e.g. template marking points) under ``H_est`` and
    ``H_true`` (H_field_to_image, any scale/sign).

    With ``image_size`` (width, height) px: points not visible under ``H_true`` (behind it
    or outside the image) give NaN, points visible under H_true but behind the estimated
    camera give +inf. Without it every point gets its plain projective distance.
    Returns an (N,) float array.
    """
    He, Ht = _as_h(H_est, "H_est"), _as_h(H_true, "H_true")
    p = _as_points(points_field, "points_field")
    xe, we = _project(He, p)
    xt, wt = _project(Ht, p)
    err = np.linalg.norm(xe - xt, axis=1)
    if image_size is not None:
        w, h = _as_size(image_size)
        vis = (front_sign(Ht, image_size) * wt > 0) & (xt[:, 0] >= 0) & (xt[:, 0] <= w)
        vis &= (xt[:, 1] >= 0) & (xt[:, 1] <= h)
        err = np.where(front_sign(He, image_size) * we > 0, err, np.inf)
        err = np.where(vis, err, np.nan)
    return err


def reprojection_error_m(
    H_est: np.ndarray,
    H_true: np.ndarray,
    image_points: np.ndarray,
    image_size: Sequence[int] | None = None,
) -> np.ndarray:
    """Per-point field distance (metres) between the back-projections of image points
    ``image_points`` ((N, 2) pixels) onto the field plane by ``inv(H_est)`` and
    ``inv(H_true)`` (H_field_to_image, any scale/sign).

    With ``image_size`` (width, height) px: pixels above the true horizon (their true ray
    misses the ground) give NaN; pixels on the true ground but above the estimated horizon
    give +inf. Returns an (N,) float array.
    """
    He, Ht = _as_h(H_est, "H_est"), _as_h(H_true, "H_true")
    p = _as_points(image_points, "image_points")
    Ie, It = np.linalg.inv(He), np.linalg.inv(Ht)
    fe, qe = _project(Ie, p)
    ft, qt = _project(It, p)
    err = np.linalg.norm(fe - ft, axis=1)
    if image_size is not None:
        # ground side of the horizon <=> (inv(H) x)[2] has the sign of the image centre's
        err = np.where(front_sign(He, image_size) * qe > 0, err, np.inf)
        err = np.where(front_sign(Ht, image_size) * qt > 0, err, np.nan)
    return err


def summarize(values: Iterable[float]) -> dict[str, float]:
    """Summary statistics for benches: mean, median, p95, std (population), n.

    NaNs are ignored (``n`` counts the rest); +inf propagates into mean/std/p95.
    Empty input gives NaN statistics and n = 0.
    """
    v = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=np.float64).ravel()
    v = v[~np.isnan(v)]
    if v.size == 0:
        nan = float("nan")
        return {"mean": nan, "median": nan, "p95": nan, "std": nan, "n": 0}
    with np.errstate(invalid="ignore"):
        return {
            "mean": float(np.mean(v)),
            "median": float(np.median(v)),
            "p95": float(np.percentile(v, 95)),
            "std": float(np.std(v)),
            "n": int(v.size),
        }


# --------------------------------------------------------------------------- WorldCup
def worldcup_homography_to_field(H_template_to_image: np.ndarray) -> np.ndarray:
    """UoT template-yard homography -> H_field_to_image (= H_t @ inv(M), M =
    ``WORLDCUP_TEMPLATE_TO_FIELD``). Scale as given (not normalised)."""
    Ht = np.asarray(H_template_to_image, dtype=np.float64)
    if Ht.shape != (3, 3):
        raise ValueError(f"expected a 3x3 homography, got shape {Ht.shape}")
    return Ht @ np.linalg.inv(WORLDCUP_TEMPLATE_TO_FIELD)


def load_worldcup_homographies(path: str | Path) -> dict[int, np.ndarray]:
    """Load ``train_val_homographies.json`` (key ``homography_template_yd_to_image_px``:
    {frame number: 3x3 template yards -> pixels}) and return {frame: H_field_to_image}
    (field metres -> pixels of the 1280x720 frame).

    Raises ValueError naming ``path`` and the reason when the file is missing, is not
    JSON, lacks the key, or holds a key/value that is not a frame number / finite
    non-singular 3x3 matrix.
    """
    path = Path(path)
    key = "homography_template_yd_to_image_px"
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except OSError as e:
        raise ValueError(f"{path}: cannot read: {e.strerror or e}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON: {e}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get(key), dict):
        raise ValueError(f"{path}: expected a JSON object with an object under {key!r}")
    out: dict[int, np.ndarray] = {}
    for k, v in doc[key].items():
        try:
            frame = int(k)
        except ValueError:
            raise ValueError(f"{path}: key {k!r} under {key!r} is not a frame number") from None
        try:
            Ht = np.array(v, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{path}: frame {k}: homography is not a numeric 3x3 array") from None
        if Ht.shape != (3, 3) or not np.all(np.isfinite(Ht)):
            raise ValueError(f"{path}: frame {k}: homography is not a finite 3x3 array")
        if not np.any(Ht) or abs(np.linalg.det(Ht / np.linalg.norm(Ht))) < 1e-14:
            raise ValueError(f"{path}: frame {k}: homography is singular")
        out[frame] = worldcup_homography_to_field(Ht)
    if not out:
        raise ValueError(f"{path}: no homographies under {key!r}")
    return out
