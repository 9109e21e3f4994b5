"""PTZ broadcast camera model (Chen & Little, eq. 4) and homography <-> camera conversions.

Conventions (DESIGN.md):

* Field frame ``field``: metres, origin at the near-left corner, X along the near touchline,
  Y away from the main camera, Z up. The playing surface is the plane Z = 0.
* Camera frame: OpenCV optical convention (x right, y down, z forward).
* ``P = K R [I | -C]`` with ``K = [[f, 0, cx], [0, f, cy], [0, 0, 1]]`` (principal point at the
  image centre, square pixels, no distortion) and
  ``R = S_roll(roll) Q_tilt(tilt) Q_pan(pan) S_basetilt(base_tilt)`` mapping field to camera
  coordinates. All factors are passive rotations (see :func:`rot_x`). The roll turns the
  picture about the optical axis, after pan and tilt: the paper's eq. 4 puts it before the
  pan (about the field's Y axis), where for a camera looking along X (behind a goal, a tennis
  end camera) it is the same turn as the tilt and no parameter is left to turn the picture;
  for the paper's main camera (|roll| < 0.5 deg) the two agree to well under a pixel.
* ``base_tilt = -pi/2`` makes the camera level: at ``pan = tilt = roll = 0`` it looks along +Y.
* **Pan positive turns the view to the right (towards +X); tilt negative looks down.**
  Angles are radians.
* ``H_field_to_image = K R [e1 e2 -C]`` maps field points (X, Y, 1) to pixels; its sign is
  kept so that the homogeneous w is positive for points in front of the camera.

All functions are vectorised: angles may be scalars or arrays of shape (N,), centres (3,)
or (N, 3); results gain a leading N axis accordingly.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

BASE_TILT_LEVEL = -np.pi / 2
"""Base tilt (rad) of a level camera: with it, pan = tilt = 0 looks along field +Y."""

ImageSize = tuple[int, int]
"""(width, height) in pixels."""

REFERENCE_WIDTH_PX = 1280
"""Pixel sizes in settings and thresholds (line widths, tolerances, truncations, lengths) are
given for a frame this wide and scale with a frame's width (:func:`at_width`)."""


def at_width(px: float, width: float) -> float:
    """``px`` given for a :data:`REFERENCE_WIDTH_PX`-wide frame, for a frame ``width`` px
    wide."""
    return px * width / REFERENCE_WIDTH_PX


def _passive_rotation(a: np.ndarray | float, i: int, j: int) -> np.ndarray:
    """Passive rotation by ``a`` rad in the (i, j) plane: R_ii = R_jj = c, R_ij = s,
    R_ji = -s, 1 on the remaining axis; shape (..., 3, 3)."""
    a = np.asarray(a, dtype=np.float64)
    r = np.zeros(a.shape + (3, 3))
    c, s = np.cos(a), np.sin(a)
    r[..., 3 - i - j, 3 - i - j] = 1.0
    r[..., i, i] = r[..., j, j] = c
    r[..., i, j] = s
    r[..., j, i] = -s
    return r


def rot_x(a: np.ndarray | float) -> np.ndarray:
    """Passive rotation about x by ``a`` rad: ``[[1,0,0],[0,c,s],[0,-s,c]]``; shape (..., 3, 3)."""
    return _passive_rotation(a, 1, 2)


def rot_y(a: np.ndarray | float) -> np.ndarray:
    """Passive rotation about y by ``a`` rad: ``[[c,0,-s],[0,1,0],[s,0,c]]``; shape (..., 3, 3)."""
    return _passive_rotation(a, 2, 0)


def rot_z(a: np.ndarray | float) -> np.ndarray:
    """Passive rotation about z by ``a`` rad: ``[[c,s,0],[-s,c,0],[0,0,1]]``; shape (..., 3, 3)."""
    return _passive_rotation(a, 0, 1)


def ptz_rotation(pan, tilt, roll=0.0, base_tilt=BASE_TILT_LEVEL) -> np.ndarray:
    """World-to-camera rotation ``S_roll Q_tilt Q_pan S_basetilt``; angles in rad, (..., 3, 3).

    ``rot_z(roll) @ rot_x(tilt) @ rot_y(pan)`` is written out (the refinement builds it ~50
    times per frame), then multiplied by ``rot_x(base_tilt)``."""
    shape = np.broadcast_shapes(*(np.shape(v) for v in (pan, tilt, roll, base_tilt)))
    cp, sp = np.cos(pan), np.sin(pan)
    ct, st = np.cos(tilt), np.sin(tilt)
    cr, sr = np.cos(roll), np.sin(roll)
    a = np.empty(shape + (3, 3))
    a[..., 0, 0] = cr * cp + sr * st * sp
    a[..., 0, 1] = sr * ct
    a[..., 0, 2] = sr * st * cp - cr * sp
    a[..., 1, 0] = cr * st * sp - sr * cp
    a[..., 1, 1] = cr * ct
    a[..., 1, 2] = sr * sp + cr * st * cp
    a[..., 2, 0], a[..., 2, 1], a[..., 2, 2] = ct * sp, -st, ct * cp
    return a @ rot_x(base_tilt)


def ptz_angles(rotation: np.ndarray, base_tilt=BASE_TILT_LEVEL) -> tuple[np.ndarray, ...]:
    """Inverse of :func:`ptz_rotation`: (pan, tilt, roll) in rad from R (..., 3, 3); pan in
    (-pi, pi], tilt in [-pi/2, pi/2]."""
    m = np.asarray(rotation, dtype=np.float64) @ np.swapaxes(rot_x(base_tilt), -1, -2)
    pan = np.arctan2(m[..., 2, 0], m[..., 2, 2])
    tilt = np.arcsin(np.clip(-m[..., 2, 1], -1.0, 1.0))
    roll = np.arctan2(m[..., 0, 1], m[..., 1, 1])
    return pan, tilt, roll


def aim_points(pan, tilt, roll, center, base_tilt=BASE_TILT_LEVEL) -> np.ndarray:
    """Where the optical axes of PTZ cameras meet the ground (field frame, m): (..., 2);
    NaN for an axis level with or above the horizon. Angles in rad, centres (..., 3) m."""
    axis = ptz_rotation(pan, tilt, roll, base_tilt)[..., 2, :]
    c = np.asarray(center, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(axis[..., 2] < 0, -c[..., 2] / axis[..., 2], np.nan)
    return c[..., :2] + s[..., None] * axis[..., :2]


def intrinsics(focal_length, image_size: ImageSize) -> np.ndarray:
    """K (..., 3, 3) for focal length(s) in px and the principal point at the image centre."""
    f = np.asarray(focal_length, dtype=np.float64)
    k = np.zeros(f.shape + (3, 3))
    k[..., 0, 0] = k[..., 1, 1] = f
    k[..., 0, 2] = image_size[0] / 2.0
    k[..., 1, 2] = image_size[1] / 2.0
    k[..., 2, 2] = 1.0
    return k


def homographies(focal_length, pan, tilt, roll, center, image_size: ImageSize,
                 base_tilt=BASE_TILT_LEVEL) -> np.ndarray:
    """H_field_to_image (..., 3, 3) of PTZ cameras; f in px, angles in rad, centre in m.

    H = K R [e1 e2 -C]: its columns are K r1, K r2 and -K R C (r_i the columns of R)."""
    kr = ptz_rotation(pan, tilt, roll, base_tilt)
    f = np.asarray(focal_length, dtype=np.float64)[..., None]
    kr[..., :2, :] *= f[..., None]
    kr[..., 0, :] += image_size[0] / 2.0 * kr[..., 2, :]
    kr[..., 1, :] += image_size[1] / 2.0 * kr[..., 2, :]
    c = np.asarray(center, dtype=np.float64)
    shape = np.broadcast_shapes(kr.shape[:-2], c.shape[:-1])
    h = np.empty(shape + (3, 3))
    h[..., :2] = kr[..., :2]
    h[..., 2] = -(kr @ c[..., None])[..., 0]
    return h


NEAR_W = 1e-9
"""The one "in front of the camera" test (:func:`to_image`): a point maps to w > NEAR_W times
max|H|, H's sign as built (:func:`homography`: w is the depth along the optical axis), so the
test does not depend on H's scale; the renderer clips at the same near plane."""


def to_image(h: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) and in-front flags (N,) of points mapped by H (3, 3): field points (N, 2)
    or homogeneous (N, 3); or by a projection P (3, 4): points (N, 3) in metres. A point at
    w = 0 maps to inf/nan (flagged behind)."""
    p = np.asarray(points, dtype=np.float64)
    q = p @ h.T if p.shape[-1] == h.shape[1] else p @ h[:, :-1].T + h[:, -1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return q[:, :2] / q[:, 2:3], q[:, 2] > NEAR_W * np.abs(h).max()


def apply_homography(h: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map (N, 2) or homogeneous (N, 3) points by H (3, 3); returns (N, 2) (points with w = 0
    become inf/nan)."""
    return to_image(h, points)[0]


def front_of_camera(h: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) bool: field points (N, 2) or (N, 3) in front of the camera of H (:data:`NEAR_W`)."""
    return to_image(h, points)[1]


@dataclass(frozen=True)
class PTZCamera:
    """One broadcast camera: focal length (px), pan/tilt/roll (rad), centre (m, field frame)."""

    focal_length: float
    pan: float
    tilt: float
    center: np.ndarray
    image_size: ImageSize = (1280, 720)
    roll: float = 0.0
    base_tilt: float = BASE_TILT_LEVEL
    _c: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        c = np.array(self.center, dtype=np.float64).reshape(3)
        c.setflags(write=False)
        object.__setattr__(self, "center", c)
        values = (self.focal_length, self.pan, self.tilt, self.roll, self.base_tilt, *c)
        if not np.all(np.isfinite(values)):
            raise ValueError(f"camera parameters must be finite, got {values}")
        if self.focal_length <= 0:
            raise ValueError(f"focal length must be positive, got {self.focal_length}")
        if self.image_size[0] <= 0 or self.image_size[1] <= 0:
            raise ValueError(f"image size must be positive, got {self.image_size}")

    @property
    def K(self) -> np.ndarray:  # noqa: N802 (standard symbol)
        """Intrinsic matrix (3, 3)."""
        return intrinsics(self.focal_length, self.image_size)

    @property
    def R(self) -> np.ndarray:  # noqa: N802
        """World-to-camera rotation (3, 3)."""
        return ptz_rotation(self.pan, self.tilt, self.roll, self.base_tilt)

    @property
    def horizon_roll(self) -> float:
        """Rotation of the picture about the optical axis against a level horizon (rad,
        (-pi, pi], the sign of ``roll``): with the roll about the optical axis, ``roll`` itself
        for a camera with the field below it; near +-pi for one upside down."""
        r = self.R
        return float(np.arctan2(-r[0, 2], -r[1, 2]))

    @property
    def P(self) -> np.ndarray:  # noqa: N802
        """Projection matrix K R [I | -C] (3, 4)."""
        return self.K @ self.R @ np.hstack([np.eye(3), -self.center[:, None]])

    @property
    def homography(self) -> np.ndarray:
        """H_field_to_image (3, 3) of the plane Z = 0."""
        return homographies(self.focal_length, self.pan, self.tilt, self.roll, self.center,
                            self.image_size, self.base_tilt)

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) of field points (N, 2) on Z = 0 or (N, 3)."""
        p = np.asarray(points, dtype=np.float64)
        if p.shape[-1] == 2:
            p = np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)
        q = (p - self.center) @ (self.K @ self.R).T
        with np.errstate(divide="ignore", invalid="ignore"):
            return q[..., :2] / q[..., 2:3]

    def back_project(self, pixels: np.ndarray) -> np.ndarray:
        """Field points (N, 2) on Z = 0 seen at pixels (N, 2); NaN where the ray misses the plane."""
        uv = np.asarray(pixels, dtype=np.float64)
        rays = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1) @ \
            np.linalg.inv(self.K @ self.R).T
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -self.center[2] / rays[..., 2]
        s = np.where(s > 0, s, np.nan)
        return self.center[:2] + s[..., None] * rays[..., :2]

    def scaled(self, image_size: ImageSize) -> "PTZCamera":
        """The same camera for a resized image (focal length scales with the width)."""
        return replace(self, focal_length=self.focal_length * image_size[0] / self.image_size[0],
                       image_size=image_size)

    @classmethod
    def from_projection(cls, p: np.ndarray, image_size: ImageSize,
                        base_tilt: float = BASE_TILT_LEVEL) -> "PTZCamera":
        """Camera nearest to a 3x4 P (RQ via the known K shape: square pixels, centred)."""
        p = np.asarray(p, dtype=np.float64)
        m = p[:, :3]
        center = -np.linalg.solve(m, p[:, 3])
        k0 = intrinsics(1.0, image_size)
        a = np.linalg.solve(k0, m)  # = s * diag(f, f, 1) R
        scale = np.linalg.norm(a[2])
        a = a / (scale if np.linalg.det(a) > 0 else -scale)
        f = float(np.linalg.norm(a[:2], axis=1).mean())
        r = nearest_rotation(a / np.array([[f], [f], [1.0]]))
        pan, tilt, roll = ptz_angles(r, base_tilt)
        return cls(f, float(pan), float(tilt), center, image_size, float(roll), base_tilt)


def nearest_rotation(m: np.ndarray) -> np.ndarray:
    """Closest rotation (Frobenius) to (..., 3, 3) matrices, via SVD."""
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    u = u.copy()
    u[..., :, 2] *= d[..., None]
    return u @ vt


@dataclass(frozen=True)
class CameraBatch:
    """N PTZ cameras as arrays: f (N,) px, pan/tilt/roll (N,) rad, centre (N, 3) m."""

    focal_length: np.ndarray
    pan: np.ndarray
    tilt: np.ndarray
    roll: np.ndarray
    center: np.ndarray
    image_size: ImageSize = (1280, 720)
    base_tilt: float = BASE_TILT_LEVEL

    PARAMETERS = ("focal_length_px", "pan_rad", "tilt_rad", "roll_rad", "cx_m", "cy_m", "cz_m")
    """Column names of :meth:`as_array`."""

    def __len__(self) -> int:
        return len(self.focal_length)

    def __getitem__(self, i: int) -> PTZCamera:
        return PTZCamera(float(self.focal_length[i]), float(self.pan[i]), float(self.tilt[i]),
                         self.center[i], self.image_size, float(self.roll[i]), self.base_tilt)

    def scaled(self, image_size: ImageSize) -> "CameraBatch":
        """The same cameras for a resized image (focal length scales with the width)."""
        return replace(self, focal_length=self.focal_length * image_size[0] / self.image_size[0],
                       image_size=image_size)

    def homographies(self, image_size: ImageSize | None = None) -> np.ndarray:
        """H_field_to_image (N, 3, 3), optionally for a resized image (f scales with width)."""
        c = self.scaled(image_size) if image_size else self
        return homographies(c.focal_length, c.pan, c.tilt, c.roll, c.center, c.image_size,
                            c.base_tilt)

    def as_array(self) -> np.ndarray:
        """(N, 7) float64 columns :attr:`PARAMETERS`."""
        return np.column_stack([self.focal_length, self.pan, self.tilt, self.roll, self.center])

    @classmethod
    def from_array(cls, a: np.ndarray, image_size: ImageSize = (1280, 720),
                   base_tilt: float = BASE_TILT_LEVEL) -> "CameraBatch":
        """Inverse of :meth:`as_array`."""
        a = np.asarray(a, dtype=np.float64)
        return cls(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4:7], image_size, base_tilt)
