"""One centre for a broadcast camera from many of its frames.

In one frame the camera centre, pan and zoom trade off against each other (a flat valley of
the alignment cost: a camera moved along its view and zoomed out looks almost the same), so
a frame refined from a slightly wrong start stays near it. Frames of the same camera at
other pan, tilt and zoom see that valley in other directions, so together they pin the
centre down. :func:`fit_center` minimises the sum of the frames' robust alignment costs
(:mod:`~sportscal_core.refine`, on each frame's finest distance level) over f, pan, tilt and
roll per frame and one centre C shared by all: Levenberg-Marquardt whose normal equations
are block-arrow shaped (4 x 4 per frame, 3 x 3 for the centre), solved through the Schur
complement on the centre for all frames at once. Units: log f of f in px, angles rad, centre
m in the field frame. :class:`CenterSamples` keeps the frames of one camera to fit, on a finer level
than tracking's (:data:`SAMPLE_CONFIG`).
"""
from __future__ import annotations

from concurrent.futures import Executor, Future
from dataclasses import dataclass, field, replace

import numpy as np

from .alignment_kernel import align_batch, camera_normal_equations, half_bits, ptz_homographies
from .camera import PTZCamera
from .fields import FieldTemplate
from .refine import DistancePyramid, RefineConfig, ViewProblem, observe, view_problem

MAX_SAMPLES = 40
"""Frames a :class:`CenterSamples` keeps; when full, every other one is dropped, so the kept
ones stay spread over the whole stretch. At least ``TrackerConfig.center_frames`` (a first
fit uses them all: 24 left 13 of the bundled bag's first 25 and its p95 position error went
from 0.57 to 3 m)."""


@dataclass(frozen=True)
class CenterFit:
    """Result of :func:`fit_center`."""

    center: np.ndarray   # (3,) shared camera centre, m, field frame
    cameras: np.ndarray  # (N, 4) log f (px), pan, tilt, roll (rad) of each frame at it
    cost: float          # summed robust cost of the frames (each 0 perfect .. 1)
    start_cost: float    # the same at the start


def _costs(views: list[ViewProblem], params: np.ndarray, center: np.ndarray) -> np.ndarray:
    """Robust cost (N,) of each frame at its parameters (N, 4) and the centre (3,)."""
    p = np.concatenate([params, np.broadcast_to(center, (len(params), 3))], axis=1)
    return np.array([align_batch(ptz_homographies(p[i:i + 1], np.zeros((0, 3)), *v.camera),
                                 v.problem)[0][0] for i, v in enumerate(views)])


def _normal_equations(views: list[ViewProblem], params: np.ndarray, center: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton matrices (N, 7, 7) and gradients (N, 7) of each frame's cost in
    (log f, pan, tilt, roll, centre)."""
    a, g = np.empty((len(views), 7, 7)), np.empty((len(views), 7))
    for i, v in enumerate(views):
        _, jtj, jtr, d = camera_normal_equations(np.concatenate([params[i], center]), center,
                                                 v.camera, v.problem)
        a[i], g[i] = d.T @ jtj @ d, d.T @ jtr
    return a, g


def fit_center(views: list[ViewProblem], cameras: np.ndarray, center: np.ndarray,
               iterations: int = 30) -> CenterFit:
    """The centre (m) shared by frames of one camera (their problems ``views``), from
    starting cameras (N, 4: log f px, pan, tilt, roll rad) and a starting ``center`` (3,).
    ValueError for fewer than two frames."""
    if len(views) < 2:
        raise ValueError(f"a centre fit needs at least two frames, got {len(views)}")
    params = np.asarray(cameras, dtype=np.float64).copy()
    center = np.asarray(center, dtype=np.float64).copy()
    cost = start = float(_costs(views, params, center).sum())
    mu, eye4 = 1e-3, np.eye(4)
    for _ in range(iterations):
        a, g = _normal_equations(views, params, center)
        aa, ab, ga = a[:, :4, :4], a[:, :4, 4:], g[:, :4]
        ac, gc = a[:, 4:, 4:].sum(0), g[:, 4:].sum(0)
        gain = 0.0
        for _ in range(6):
            ad = aa + mu * (aa * eye4 + 1e-12 * eye4)
            ainv_b = np.linalg.solve(ad, ab)
            ainv_g = np.linalg.solve(ad, ga[..., None])[..., 0]
            schur = ac + mu * np.diag(np.diag(ac) + 1e-12) - np.einsum("nki,nkj->ij", ab, ainv_b)
            try:
                dc = np.linalg.solve(schur, -(gc - np.einsum("nki,nk->i", ab, ainv_g)))
            except np.linalg.LinAlgError:
                mu *= 8.0
                continue
            dp = -(ainv_g + ainv_b @ dc)
            new = float(_costs(views, params + dp, center + dc).sum())
            if new < cost:
                gain, params, center, cost = cost - new, params + dp, center + dc, new
                mu = max(mu * 0.3, 1e-7)
                break
            mu *= 8.0
        if not gain > 1e-4 * cost:
            break
    return CenterFit(center, params, cost, start)


SAMPLE_CONFIG = RefineConfig(level_widths=(640,), truncation_px=(16.0,), max_model_points=(600,),
                             max_observed_points=(1200,))
"""The level the frames are fitted on: finer and with a tighter truncation than tracking's
(320 px, 48 px), whose cost is least with the centre 0.3-0.6 m off along the view on
``bench video`` sequences (seeds 1 and 2) and several metres off on the bundled bag's first
second (classical detector, zoomed-in views), where clutter within the truncation pulls it.
640 px and 16 px: 0.1-0.3 m on the sequences, 0.6 m after 25 frames of the bag and 0.05 m
after 50."""


@dataclass(frozen=True)
class _Unmade:
    """A kept frame whose :class:`ViewProblem` is not made yet: its edge image at the
    samples' level size (uint8, 0.2 MB at 640x360) and its camera for that size."""

    edges: np.ndarray
    camera: PTZCamera


@dataclass
class CenterSamples:
    """Frames of one camera kept for :func:`fit_center`: each frame's edge image at
    ``config``'s level, its last camera and its own centre. A frame's problem on that level
    (a few ms at 640 px: its distance maps, kept as float16, 1.4 MB, which the kernels read
    as they are: :func:`half_bits`) is made beside tracking, in the thread that fits them
    (or when first fitted), so that keeping a frame costs tracking almost nothing."""

    template: FieldTemplate
    config: RefineConfig = SAMPLE_CONFIG
    _entries: list = field(default_factory=list)  # ViewProblem; _Unmade or a Future of one
    #                                                until fitted
    cameras: list[np.ndarray] = field(default_factory=list)  # (4,) log f, pan, tilt, roll
    centers: list[np.ndarray] = field(default_factory=list)  # each frame's own centre (m)
    added: int = 0  # frames added in all (kept or dropped since)

    def __len__(self) -> int:
        return len(self._entries)

    @property
    def views(self) -> list[ViewProblem]:
        """The kept frames' problems, made now where they are not made yet (waiting for
        those being made by an executor)."""
        for i, entry in enumerate(self._entries):
            if isinstance(entry, _Unmade):
                self._entries[i] = self._made(entry)
            elif isinstance(entry, Future):
                self._entries[i] = entry.result()
        return list(self._entries)

    def _made(self, frame: _Unmade) -> ViewProblem:
        view = view_problem(observe(frame.edges, self.config), self.template, frame.camera,
                            self.config)
        problem = view.problem
        return replace(view, problem=(problem[0], half_bits(problem[1]), *problem[2:]))

    def add(self, levels: DistancePyramid, camera: PTZCamera,
            executor: Executor | None = None) -> None:
        """Keep a frame (its distance pyramid: the edge image, resized copies cached) and
        its camera (at most :data:`MAX_SAMPLES`, thinned evenly). With an ``executor`` its
        problem is made there (a tracker's fit thread: a fit submitted later to the same
        single worker finds it made), else when first fitted."""
        h, w = levels.edges.shape
        width = min(self.config.level_widths[-1], w)
        size = (width, max(1, round(h * width / w)))
        small = levels.resized(size)
        if small is levels.edges:  # the caller's own array: keep a copy
            small = small.copy()
        frame = _Unmade(small, camera.scaled(size))
        self._keep(frame if executor is None else executor.submit(self._made, frame),
                   np.array([np.log(camera.focal_length * width / w), camera.pan, camera.tilt,
                             camera.roll]),
                   np.asarray(camera.center, dtype=np.float64))
        self.added += 1

    def extend(self, other: "CenterSamples") -> None:
        """Keep ``other``'s frames too (frames of the same camera), thinned as by :meth:`add`."""
        for kept in zip(other._entries, other.cameras, other.centers):
            self._keep(*kept)
        self.added += other.added

    def _keep(self, entry: "ViewProblem | _Unmade | Future", camera: np.ndarray,
              center: np.ndarray) -> None:
        """Keep one frame; when full, drop every other kept one first."""
        if len(self._entries) >= MAX_SAMPLES:
            for kept in (self._entries, self.cameras, self.centers):
                del kept[::2]
        self._entries.append(entry)
        self.cameras.append(camera)
        self.centers.append(center)

    def median_center(self) -> np.ndarray:
        """Median (3,) of the frames' own centres (m)."""
        return np.median(np.array(self.centers), axis=0)

    def fit(self, center: np.ndarray) -> CenterFit:
        """:func:`fit_center` of the kept frames from ``center`` (m); the frames keep the
        fitted cameras as the next fit's start."""
        fit = fit_center(self.views, np.array(self.cameras), center)
        self.cameras = list(fit.cameras)
        return fit


def warm_up(template: FieldTemplate, camera: PTZCamera) -> None:
    """Fit the centre of two copies of one frame rendered from ``camera``: compiles the
    kernels on float16 maps that only centre fits run (7 s on a cold numba cache, which would
    hold the GIL in the fit thread beside tracking), or loads them from numba's cache."""
    from .engine import render_edges

    samples = CenterSamples(template)
    levels = observe(render_edges(camera.homography, template, camera.image_size,
                                  line_width_px=3.0), samples.config)
    for _ in range(2):
        samples.add(levels, camera)
    samples.fit(np.asarray(camera.center, dtype=np.float64))
