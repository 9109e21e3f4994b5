"""Recover a PTZ camera from a homography H_field_to_image.

Two steps, both vectorised numpy:

1. :func:`decompose_homography`: closed form. With K = diag(f, f, 1) about the image centre,
   ``K^-1 H ~ [r1 r2 t]``; orthogonality and equal norms of r1, r2 give f, then R and
   ``C = -R^T t`` (sign chosen so the camera is above the field, C_z > 0).
2. :func:`fit_camera`: Levenberg-Marquardt over (log f, pan, tilt, roll[, C]) minimising the
   pixel distance between the camera's projection and H on an image grid of ground points.
   With ``center`` given only f, pan, tilt and roll move (a camera on a known base).

A general homography has 8 degrees of freedom and this camera 7 (4 with a fixed centre), so
the fit is the nearest physical camera, not an exact inverse.
"""
from __future__ import annotations

import numpy as np

from .camera import BASE_TILT_LEVEL, ImageSize, PTZCamera, homographies, intrinsics, \
    nearest_rotation, ptz_angles, to_image

GRID = (16, 9)
"""Image grid (columns, rows) of the fit residuals."""


def normalize_homography(h: np.ndarray, image_size: ImageSize) -> np.ndarray:
    """H scaled to unit Frobenius norm and signed so that w > 0 in front of the camera."""
    h = np.asarray(h, dtype=np.float64)
    if h.shape != (3, 3) or not np.all(np.isfinite(h)):
        raise ValueError(f"homography must be a finite 3x3 matrix, got {h!r}")
    h = h / max(np.linalg.norm(h), 1e-300)
    if abs(np.linalg.det(h)) < 1e-12:
        raise ValueError("homography is singular")
    _, _, center, _ = _decompose(h, image_size)
    return h if center[2] > 0 else -h


def _decompose(h: np.ndarray, image_size: ImageSize):
    """(f, R, C, lambda-signed H) of the closed-form decomposition, no sign fix-up of H."""
    a = np.linalg.solve(intrinsics(1.0, image_size), h)
    a1, a2 = a[:, 0], a[:, 1]
    # Unknown u = 1 / f^2: u (a1x a2x + a1y a2y) + a1z a2z = 0 and
    # u (|a1xy|^2 - |a2xy|^2) + (a1z^2 - a2z^2) = 0, solved in least squares.
    b = np.array([a1[0] * a2[0] + a1[1] * a2[1], a1[:2] @ a1[:2] - a2[:2] @ a2[:2]])
    c = np.array([a1[2] * a2[2], a1[2] ** 2 - a2[2] ** 2])
    u = -(b @ c) / (b @ b) if b @ b > 0 else 0.0
    f = 1.0 / np.sqrt(u) if u > 0 else float(image_size[0])
    m = a / np.array([[f], [f], [1.0]])
    lam = 0.5 * (np.linalg.norm(m[:, 0]) + np.linalg.norm(m[:, 1]))
    r1, r2 = m[:, 0] / lam, m[:, 1] / lam
    r = nearest_rotation(np.stack([r1, r2, np.cross(r1, r2)], axis=1))
    center = -r.T @ (m[:, 2] / lam)
    if center[2] < 0:  # the other sign of lambda: camera above the plane
        r = r @ np.diag([-1.0, -1.0, 1.0])
        center = -r.T @ (-m[:, 2] / lam)
    return f, r, center, h


def decompose_homography(h: np.ndarray, image_size: ImageSize,
                         base_tilt: float = BASE_TILT_LEVEL) -> PTZCamera:
    """Closed-form camera (f, pan, tilt, roll, C) of a homography; approximate for noisy H."""
    f, r, center, _ = _decompose(normalize_homography(h, image_size), image_size)
    pan, tilt, roll = ptz_angles(r, base_tilt)
    return PTZCamera(float(f), float(pan), float(tilt), center, image_size, float(roll),
                     base_tilt)


def ground_grid(h: np.ndarray, image_size: ImageSize, grid: tuple[int, int] = GRID,
                max_distance_m: float = 1e4) -> tuple[np.ndarray, np.ndarray]:
    """Image grid pixels (N, 2) that see the ground under H, and their field points (N, 2)."""
    w, hgt = image_size
    u, v = np.meshgrid(np.linspace(0, w, grid[0]), np.linspace(0, hgt, grid[1]))
    px = np.stack([u.ravel(), v.ravel()], axis=1)
    pts, front = to_image(np.linalg.inv(h), px)  # front: the pixel's ray meets the ground ahead
    pts = pts[front]
    near = np.linalg.norm(pts, axis=1) < max_distance_m
    return px[front][near], pts[near]


def _residuals(params: np.ndarray, fixed_center: np.ndarray | None, base_tilt: float,
               image_size: ImageSize, field_pts: np.ndarray, target_px: np.ndarray) -> np.ndarray:
    """Pixel residuals (B, 2N) for parameter rows (B, 4 or 7)."""
    center = params[:, 4:7] if fixed_center is None else fixed_center
    hs = homographies(np.exp(params[:, 0]), params[:, 1], params[:, 2], params[:, 3], center,
                      image_size, base_tilt)
    q = np.einsum("bij,nj->bni", hs, np.concatenate([field_pts, np.ones((len(field_pts), 1))], 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        proj = q[..., :2] / q[..., 2:3]
    res = (proj - target_px).reshape(len(params), -1)
    return np.where(np.isfinite(res), res, 1e6)


def fit_camera(h: np.ndarray, image_size: ImageSize, center: np.ndarray | None = None,
               initial: PTZCamera | None = None, base_tilt: float = BASE_TILT_LEVEL,
               iterations: int = 50) -> PTZCamera:
    """Nearest PTZ camera to H_field_to_image (pixel least squares on a ground grid).

    ``center`` (m, field frame) fixes the camera position; otherwise it is estimated too.
    ``initial`` seeds the search (default: the closed-form decomposition).
    """
    h = normalize_homography(h, image_size)
    cam0 = initial if initial is not None else decompose_homography(h, image_size, base_tilt)
    target_px, field_pts = ground_grid(h, image_size)
    if len(field_pts) < 4:
        raise ValueError("homography shows too little of the ground plane to fit a camera")
    fixed = None if center is None else np.asarray(center, dtype=np.float64).reshape(3)
    p = np.array([np.log(cam0.focal_length), cam0.pan, cam0.tilt, cam0.roll])
    if fixed is None:
        p = np.concatenate([p, cam0.center])
    steps = np.array([1e-6, 1e-7, 1e-7, 1e-7, 1e-5, 1e-5, 1e-5])[:len(p)]
    args = (fixed, base_tilt, image_size, field_pts, target_px)
    r = _residuals(p[None], *args)[0]
    cost, mu = r @ r, 1e-3
    for _ in range(iterations):
        probe = np.concatenate([p + np.diag(steps), p - np.diag(steps)])
        rp = _residuals(probe, *args)
        jac = ((rp[:len(p)] - rp[len(p):]) / (2 * steps[:, None])).T
        jtj, jtr = jac.T @ jac, jac.T @ r
        improved = False
        while mu < 1e10:
            delta = np.linalg.solve(jtj + mu * np.diag(np.diag(jtj) + 1e-12), -jtr)
            r_new = _residuals((p + delta)[None], *args)[0]
            if r_new @ r_new < cost:
                p, r, mu, improved = p + delta, r_new, mu * 0.3, True
                break
            mu *= 10
        if not improved:
            break
        converged = cost - r @ r < 1e-10 * max(cost, 1.0)
        cost = r @ r
        if converged:
            break
    return PTZCamera(float(np.exp(p[0])), float(p[1]), float(p[2]),
                     p[4:7] if fixed is None else fixed, image_size, float(p[3]), base_tilt)
