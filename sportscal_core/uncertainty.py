"""Covariance of a refined camera from the refinement's own normal equations.

At its solution the robust alignment (:mod:`sportscal_core.refine`) is locally a weighted
least-squares problem: every template point in view (forward residual) and every observed
edge pixel (backward residual) inside the truncation is one observation with the IRLS weight
``w = (s^2 / (r^2 + s^2))^2`` (1 at r = 0, s the Geman-McClure scale). Taking them as
independent with one variance sigma^2, estimated from the weighted residuals, the camera
parameters have the Gauss-Newton covariance ``sigma^2 (sum w J^T J)^-1``. Residuals past the
truncation have no gradient and no weight, so a view with fewer markings (fewer, less spread
observations) gets a larger covariance. Neighbouring points of one marking are not
independent, so the figure is a lower bound of the real spread (``bench video`` prints the
measured errors beside it).
"""
from __future__ import annotations

import numpy as np

from .alignment_kernel import align_batch, camera_normal_equations, ptz_homographies


def camera_covariance(problem: tuple, params: np.ndarray, camera: tuple,
                      free_center: bool) -> np.ndarray:
    """Covariance (P, P) of the PTZ parameters (log f, pan, tilt, roll rad [, centre m]: P
    = 7 when ``free_center``, else 4 with the centre ``params[4:7]`` held) of the camera
    ``params`` (7,) on one level's problem (the kernels' view, :func:`align_batch`);
    ``camera`` = (cx, cy, level scale, base tilt). Variances of log f are relative:
    (sigma_f / f)^2. Infinite where the views' markings do not determine the parameters."""
    _, _, edge_px, _, _, t, s2, backward_weight = problem
    params = np.ascontiguousarray(params, dtype=np.float64)
    p = params if free_center else np.ascontiguousarray(params[:4])
    center = np.ascontiguousarray(params[4:7])
    cam = np.asarray(camera, dtype=np.float64)
    _, n_in, rf, rb = align_batch(ptz_homographies(params[None], np.zeros((0, 3)), *camera),
                                  problem)
    # the kernel averages each term over its points; undo it to weigh every point alike
    forward = _normal_matrix(p, center, cam, problem[:7] + (0.0,))
    info = forward * max(int(n_in[0]), 1)
    if backward_weight > 0 and len(edge_px):
        both = _normal_matrix(p, center, cam, problem)
        info = info + (both - forward) * len(edge_px) / backward_weight
    r = np.concatenate([rf[0][rf[0] < t], rb[0][rb[0] < t]])
    w = (s2 / (r * r + s2)) ** 2
    dof = w.sum() - len(p)
    unknown = np.full((len(p), len(p)), np.inf)
    if not dof > 0:
        return unknown
    try:
        return (w * r * r).sum() / dof * np.linalg.inv(s2 * info)
    except np.linalg.LinAlgError:
        return unknown


def _normal_matrix(p: np.ndarray, center: np.ndarray, camera: np.ndarray,
                   problem: tuple) -> np.ndarray:
    """D^T (J^T W J) D (P, P) of :func:`camera_normal_equations`."""
    _, jtj, _, d = camera_normal_equations(p, center, camera, problem)
    return d.T @ jtj @ d
