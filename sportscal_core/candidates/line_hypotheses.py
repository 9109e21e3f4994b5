"""Camera hypotheses from straight lines: two image lines matched to two template lines,
with the camera centre at one of a few places the venue prior's main camera position allows
(a camera looking along +Y), fix the focal length
and the rotation.

An image line l back-projects to the plane through the camera centre C with camera-frame
normal K^T l; matched to a template line through P0 with direction d, that plane's world
normal is N = d x (P0 - C), so R N is parallel to K^T l. For two matches the angle between
the two camera normals must equal the angle between the two world normals: with u = 1/f^2
that is a quadratic in u (closed form), and the two normal pairs then give R (a triad,
both signs). Hypotheses are kept when the prior allows them (pan, tilt, focal, level
horizon, aim), when both image segments lie on their template segments, and they are
ranked by the unrefined alignment cost on the coarse level. Independent of the learned
feature: clutter only adds wrong pairs, which the ranking and the refinement discard."""
from __future__ import annotations

from itertools import combinations

import numpy as np

from ..camera import BASE_TILT_LEVEL, CameraBatch, homographies, ptz_angles
from ..fields import FieldTemplate
from ..prior import CameraPosition
from ..refine import DistancePyramid, RefineConfig, evaluate
from .lines import ImageLines, find_lines

MIN_TEMPLATE_LINE_M = 6.0
"""Template straight markings shorter than this are not matched: the 5.5 m goal-area sides
are seldom found as lines, and leaving them out takes 40 % of the pairs (same WorldCup
figures)."""
CENTER_STEPS = (-1.0, 0.0, 1.0)
"""Camera centres tried: the prior's mean moved by these multiples of its standard deviation
in distance (Y) and height (Z) together, farther back being higher (WorldCup: a camera 10 m
nearer than the mean with the mean centre gives lines that no pair of markings fits within
the prior's ranges)."""


class LineHypothesisSource:
    """Cameras from pairs of image lines matched to pairs of template straight markings.

    ``max_lines`` image lines are paired with every ordered pair of template lines;
    ``keep`` hypotheses, best aligned first, are proposed (at most ``max_scored`` are
    scored)."""

    name = "lines"

    def __init__(self, template: FieldTemplate, position: CameraPosition,
                 config: RefineConfig = RefineConfig(), max_lines: int = 10, keep: int = 8,
                 max_scored: int = 400, roll_margin_deg: float = 4.0,
                 range_margin: float = 0.1, overlap_margin: float = 0.25):
        """``range_margin``: share of each prior range (pan, tilt, log focal) added on both
        sides; ``overlap_margin``: share of a template segment its image segment may reach
        beyond either end; ``roll_margin_deg`` widens the prior's roll range for the
        picture's horizon."""
        self.template, self.position, self.config = template, position, config
        self.max_lines, self.keep, self.max_scored = max_lines, keep, max_scored
        self.overlap_margin = overlap_margin
        std = np.asarray(position.center_std, dtype=np.float64)
        centers = np.asarray(position.center_mean, dtype=np.float64) + \
            np.outer(CENTER_STEPS, [0.0, -std[1], std[2]])
        self.centers = centers[np.sort(np.unique(centers, axis=0, return_index=True)[1])]
        seg = np.array([p for p in template.polylines if len(p) == 2
                        and np.hypot(*(p[1] - p[0])) >= MIN_TEMPLATE_LINE_M])
        self.p0 = np.column_stack([seg[:, 0], np.zeros(len(seg))])
        self.d = np.column_stack([seg[:, 1] - seg[:, 0], np.zeros(len(seg))])
        self.template_pairs = np.array([(p, q) for p in range(len(seg))
                                        for q in range(len(seg)) if p != q])

        def widened(lo: float, hi: float) -> tuple[float, float]:
            return lo - range_margin * (hi - lo), hi + range_margin * (hi - lo)

        self.pan_range = widened(*position.pan_range)
        self.tilt_range = widened(*position.tilt_range)
        self.log_f_range = widened(*np.log(position.focal_range))
        self.max_roll = max(abs(r) for r in position.roll_range) + np.radians(roll_margin_deg)

    def propose(self, levels: DistancePyramid) -> CameraBatch:
        """Up to ``keep`` distinct hypotheses, lowest unrefined coarse-level cost first, for
        the frame of ``levels`` (any size; the prior's focal range scales with its width)."""
        h, w = levels.edges.shape
        lines = find_lines(levels, self.max_lines)
        cams = self.hypotheses(lines, (w, h))
        if len(cams) > self.max_scored:  # the pairs of the best supported lines first
            cams = cams[:self.max_scored]
        if not len(cams):
            return CameraBatch.from_array(np.zeros((0, 7)), (w, h))
        hs = homographies(cams[:, 0], cams[:, 1], cams[:, 2], cams[:, 3], cams[:, 4:7], (w, h))
        cost = evaluate(levels, self.template, hs, 0, self.config)
        return CameraBatch.from_array(cams[_distinct(cams, cost, self.keep)], (w, h))

    def hypotheses(self, lines: ImageLines, size: tuple[int, int]) -> np.ndarray:
        """Plausible cameras (n, 7: f px, pan, tilt, roll rad, centre m) of all line pairs
        and centres, ordered by the support of the pair's weaker line."""
        if len(lines) < 2:
            return np.zeros((0, 7))
        pairs = np.array(list(combinations(range(len(lines)), 2)))
        rank = np.argsort(-np.minimum(lines.support[pairs[:, 0]],
                                      lines.support[pairs[:, 1]]), kind="stable")
        pairs = pairs[rank]
        found = [self._at_center(lines, pairs, center, size) for center in self.centers]
        cams = np.concatenate([f[0] for f in found])
        order = np.argsort(np.concatenate([f[1] for f in found]), kind="stable")
        return cams[order]

    def _at_center(self, lines: ImageLines, pairs: np.ndarray, center: np.ndarray,
                   size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Plausible cameras at ``center`` of the line ``pairs`` (P, 2) and the index of
        the pair each came from."""
        normal = np.cross(self.d, self.p0 - center)
        normals = normal / np.linalg.norm(normal, axis=1, keepdims=True)
        tpairs = self.template_pairs
        cos_template = np.einsum("ij,ij->i", normals[tpairs[:, 0]], normals[tpairs[:, 1]])
        a, b, c = lines.lines.T
        c = a * size[0] / 2.0 + b * size[1] / 2.0 + c  # principal point at the origin
        i, j = pairs[:, 0][:, None], pairs[:, 1][:, None]        # (I, 1)
        k2 = cos_template[None, :] ** 2                      # (1, T)
        dot = a[i] * a[j] + b[i] * b[j]
        qa = (c[i] * c[j]) ** 2 * (1.0 - k2)
        qb = 2.0 * dot * c[i] * c[j] - k2 * (c[i] ** 2 + c[j] ** 2)
        qc = dot ** 2 - k2
        disc = qb ** 2 - 4.0 * qa * qc
        with np.errstate(invalid="ignore", divide="ignore"):
            root = np.sqrt(disc)
            u = np.stack([(-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)], axis=-1)
            log_f = -0.5 * np.log(u)                              # (I, T, 2)
        to_prior = self.position.image_size[0] / size[0]  # the prior's ranges are at its size
        ok = np.isfinite(log_f) & (log_f + np.log(to_prior) >= self.log_f_range[0]) & \
            (log_f + np.log(to_prior) <= self.log_f_range[1])
        ii, tt, rr = np.nonzero(ok)
        if not len(ii):
            return np.zeros((0, 7)), np.zeros(0, np.int64)
        g = np.exp(-log_f[ii, tt, rr])                            # 1 / f
        li, lj = pairs[ii, 0], pairs[ii, 1]
        ni = np.column_stack([a[li], b[li], g * c[li]])
        nj = np.column_stack([a[lj], b[lj], g * c[lj]])
        ni /= np.linalg.norm(ni, axis=1, keepdims=True)
        nj /= np.linalg.norm(nj, axis=1, keepdims=True)
        tp = tpairs[tt]
        wi, wj = normals[tp[:, 0]], normals[tp[:, 1]]
        flip = np.sign(np.einsum("ij,ij->i", ni, nj)) != np.sign(cos_template[tt])
        nj[flip] *= -1.0
        rot = np.concatenate([_triad(ni, nj) @ np.swapaxes(_triad(wi, wj), 1, 2),
                              _triad(-ni, -nj) @ np.swapaxes(_triad(wi, wj), 1, 2)])
        f = np.tile(1.0 / g, 2)
        pan, tilt, roll = ptz_angles(rot, BASE_TILT_LEVEL)
        cams = np.column_stack([f, pan, tilt, roll, np.broadcast_to(center, (len(f), 3))])
        keep = (pan >= self.pan_range[0]) & (pan <= self.pan_range[1]) & \
            (tilt >= self.tilt_range[0]) & (tilt <= self.tilt_range[1]) & \
            (np.abs(np.arctan2(-rot[:, 0, 2], -rot[:, 1, 2])) <= self.max_roll)
        segs = np.tile(np.stack([li, lj], 1), (2, 1))
        marks = np.tile(tp, (2, 1))
        keep[keep] &= self.position.keeps(cams[keep] * np.r_[to_prior, np.ones(6)])
        keep[keep] &= self._on_segments(cams[keep], rot[keep], lines, segs[keep],
                                        marks[keep], size)
        return cams[keep], np.tile(ii, 2)[keep]

    def _on_segments(self, cams: np.ndarray, rot: np.ndarray, lines: ImageLines,
                     segs: np.ndarray, marks: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """(n,) bool: both image segments (their ends) back-project in front of the camera
        onto their template segments (within ``overlap_margin`` of its length)."""
        if not len(cams):
            return np.zeros(0, bool)
        hs = homographies(cams[:, 0], cams[:, 1], cams[:, 2], cams[:, 3], cams[:, 4:7], size)
        inv = np.linalg.inv(hs)
        ok = np.ones(len(cams), bool)
        for side in range(2):
            ends = lines.ends[segs[:, side]]                       # (n, 2, 2)
            q = np.einsum("nij,nkj->nki", inv, np.concatenate(
                [ends, np.ones(ends.shape[:2] + (1,))], axis=2))  # (n, 2, 3)
            with np.errstate(divide="ignore", invalid="ignore"):
                xy = q[..., :2] / q[..., 2:]
            ground = np.concatenate([xy, np.zeros(xy.shape[:2] + (1,))], axis=2)
            depth = np.einsum("nj,nkj->nk", rot[:, 2], ground - cams[:, None, 4:7])
            p0, d = self.p0[marks[:, side]], self.d[marks[:, side]]
            t = np.einsum("nkj,nj->nk", ground - p0[:, None], d) / \
                np.einsum("nj,nj->n", d, d)[:, None]
            m = self.overlap_margin
            ok &= (depth > 0).all(1) & (t >= -m).all(1) & (t <= 1 + m).all(1)
        return ok


def _triad(v1: np.ndarray, v2: np.ndarray) -> np.ndarray:
    """Orthonormal frames (n, 3, 3) with columns v1, unit(v1 x v2), their cross product."""
    e2 = np.cross(v1, v2)
    e2 /= np.linalg.norm(e2, axis=1, keepdims=True)
    return np.stack([v1, e2, np.cross(v1, e2)], axis=2)


def _distinct(cams: np.ndarray, cost: np.ndarray, keep: int,
              min_step: tuple[float, float, float] = (0.03, 0.005, 0.003)) -> np.ndarray:
    """Indices of up to ``keep`` cameras, lowest cost first, each differing from those taken
    by more than ``min_step`` in log f, pan or tilt (rad)."""
    taken: list[int] = []
    for idx in np.argsort(cost):
        if len(taken) == keep:
            break
        p = np.array([np.log(cams[idx, 0]), cams[idx, 1], cams[idx, 2]])
        if all((np.abs(p - np.array([np.log(cams[t, 0]), cams[t, 1], cams[t, 2]]))
                > min_step).any() for t in taken):
            taken.append(int(idx))
    return np.array(taken, dtype=np.int64)
