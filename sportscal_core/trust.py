"""Every rule that decides whether a calibration is trusted (DESIGN.md, "(trust)").

A pose is published only when it is trusted; otherwise a frame carries one of the reasons
below. The rules, in the order they are applied:

1. **Structure** (:data:`AMBIGUOUS`): the aligned markings must pin a camera down, at least
   :data:`MIN_STRUCTURE` (1 per straight line, 2 per curve).
2. **Roll** (:data:`IMPLAUSIBLE_ROLL`): the picture must be level within the venue prior's roll
   range widened by :data:`ROLL_MARGIN_DEG`.
3. **Confidence** (:data:`LOW_CONFIDENCE`): :func:`confidence` of the alignment at least the
   threshold.
4. **Wrong lines** (:data:`WRONG_LINES`): not a long marking unobserved together with a long
   observed stretch no marking explains (``Alignment.contradicted``; the two lengths are
   measured by the refinement, ``RefineConfig.missing_line_px`` / ``unexplained_px``).
5. **The picture** (:data:`NOT_IN_IMAGE`, where the RGB frame is at hand): at least
   ``min_image_support`` of the template points in view on a thin bright ridge of the frame
   (:mod:`image_support`, independent of the detector).

In a stream, a tracked pose close to the last trusted one (:meth:`TrustRules.near`) may be
trusted despite rules 1 and 4 (:meth:`TrustRules.judge_tracked`): the shot's earlier frames
settle which lines these are, and small steps from a right pose do not jump a line. Such a
pose also needs less confidence (``tracked_confidence_ratio`` of the threshold) while the stream is
anchored: a pose trusted on full confidence a few frames before.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import PTZCamera
from .prior import VenuePrior
from .refine import Alignment

__all__ = ["AMBIGUOUS", "IMPLAUSIBLE_ROLL", "LOW_CONFIDENCE", "MIN_STRUCTURE",
           "NOT_IN_IMAGE", "ROLL_MARGIN_DEG", "TrustRules", "WRONG_LINES", "confidence"]

MIN_STRUCTURE = 3
"""Aligned markings needed to trust a pose (1 per straight line, 2 per curve): one line, or
two parallel ones, fit many cameras."""
ROLL_MARGIN_DEG = 1.5
"""A pose is trusted only if its picture is level within the venue prior's roll range widened
by this (:attr:`PTZCamera.horizon_roll`). A broadcast head keeps the horizon level: the 209
WorldCup ground truths fit cameras with |horizon roll| <= 1.2 deg, right answers on WorldCup
edges <= 1.3 deg, on ``bench synthetic`` <= 0.7 (tennis) and 1.1 deg (ice hockey); a picture
rotated by several degrees is the refinement folding template lines onto the few observed
ones (ice hockey, 300 frames within 5 m: all 5 trusted answers with IoU_part < 0.8 had 2.3-5.8
deg; WorldCup: the two answers above 2 deg score 0.04 and 0.78)."""
DEFAULT_ROLL_DEG = (-0.5, 0.5)
"""Roll range of a database whose prior states none, degrees."""

AMBIGUOUS = "too few markings in view (ambiguous)"
"""The markings in view do not determine a camera on their own."""
IMPLAUSIBLE_ROLL = "implausible camera roll"
LOW_CONFIDENCE = "low confidence"
WRONG_LINES = "markings matched to the wrong lines"
"""A long marking unobserved and a long observed stretch unexplained, at once."""
NOT_IN_IMAGE = "the picture does not show these markings (image check)"


def confidence(a: Alignment) -> float:
    """Map alignment quality to [0, 1]: 0.5 where the F2-score of precision and recall is 0.6.

    F2 weighs recall (observed edges the model explains) four times precision (template
    markings on an observed edge): markings go missing on right poses (players, wear, the
    detector), while an observed marking no pose line explains is evidence against the pose.
    A correct pose on clean edges scores precision ~1 and recall ~0.9 (F2 ~0.92 -> ~0.96);
    real detector edges ~0.6 and ~0.9 (~0.82); a wrong pose leaves about half the edges
    unexplained. Against the plain F-score it rejects 3 instead of 5 right answers of 200 on
    WorldCup corrupted edges and 1 instead of 7 of 478 on corrupted prior frames, and trusts
    no more wrong ones."""
    p, r = a.precision, a.recall
    f = 0.0 if p + r == 0 else 5 * p * r / (4 * p + r)
    return float(np.clip(0.5 + (f - 0.6) / 0.7, 0.0, 1.0))


@dataclass(frozen=True)
class TrustRules:
    """The thresholds of one calibrator (venue prior and configuration)."""

    confidence_threshold: float = 0.5
    max_roll: float = float(np.radians(max(abs(r) for r in DEFAULT_ROLL_DEG) + ROLL_MARGIN_DEG))
    """Largest |horizon roll| (rad) of a trusted pose."""
    min_image_support: float = 0.2
    """Share of template points on a ridge of the picture (0: no image check)."""
    near_pan_deg: float = 3.0
    near_tilt_deg: float = 2.0
    near_zoom: float = 0.15
    """|log(f / f_previous)| of a tracked pose near the last trusted one."""
    tracked_confidence_ratio: float = 0.6
    """Share of ``confidence_threshold`` (0.3 at the default 0.5) enough for a tracked pose
    near the last trusted one in an anchored stream, so a stricter threshold is stricter here
    too. Clutter and missing markings lower the confidence of right poses far more than they move
    a tracked one: on ``bench video --noise real`` (seed 5, 4 x 250 frames) 363 tracked poses
    were refused for low confidence; of those near the last trusted pose, 118 reached 0.3,
    114 of them right (IoU_part >= 0.95) and none below 0.94 (at 0.2: 147, lowest 0.82)."""

    @classmethod
    def for_prior(cls, prior: dict, **thresholds: float) -> "TrustRules":
        """Rules of a database's prior (its YAML form): the widest roll of its positions
        (:data:`DEFAULT_ROLL_DEG` where the prior states none)."""
        if "positions" not in prior and "roll_deg" not in prior:
            return cls(**thresholds)
        max_roll = VenuePrior.from_dict(prior, "database").max_roll
        return cls(max_roll=float(max_roll + np.radians(ROLL_MARGIN_DEG)), **thresholds)

    def judge(self, a: Alignment) -> tuple[bool, str, float]:
        """(ok, reason, confidence) of an alignment by rules 1-4."""
        conf = confidence(a)
        if a.structure < MIN_STRUCTURE:
            return False, AMBIGUOUS, conf
        if abs(a.camera.horizon_roll) > self.max_roll:
            return False, IMPLAUSIBLE_ROLL, conf
        if conf < self.confidence_threshold:
            return False, LOW_CONFIDENCE, conf
        if a.contradicted:
            return False, WRONG_LINES, conf
        return True, "", conf

    def near(self, previous: PTZCamera | None, camera: PTZCamera) -> bool:
        """Is ``camera`` within the near-pan/tilt/zoom limits of ``previous``?"""
        return (previous is not None
                and abs(np.degrees(camera.pan - previous.pan)) <= self.near_pan_deg
                and abs(np.degrees(camera.tilt - previous.tilt)) <= self.near_tilt_deg
                and abs(np.log(camera.focal_length / previous.focal_length)) <= self.near_zoom)

    def judge_tracked(self, a: Alignment, previous: PTZCamera | None, anchored: bool = False
                      ) -> tuple[bool, str, float]:
        """:meth:`judge` of a tracked alignment. One near the last trusted pose ``previous``
        whose roll passes is trusted despite the structure and wrong-lines rules when its
        confidence passes; and, in an ``anchored`` stream (a pose trusted on full confidence a
        few frames before), on :attr:`tracked_confidence_threshold` when no other rule
        refuses it."""
        ok, reason, conf = self.judge(a)
        if ok or not self.near(previous, a.camera) or abs(a.camera.horizon_roll) > self.max_roll:
            return ok, reason, conf
        if reason in (AMBIGUOUS, WRONG_LINES) and conf >= self.confidence_threshold:
            return True, "", conf
        if (reason == LOW_CONFIDENCE and anchored and not a.contradicted
                and conf >= self.tracked_confidence_threshold):
            return True, "", conf
        return ok, reason, conf

    @property
    def tracked_confidence_threshold(self) -> float:
        """Confidence enough for a tracked pose in an anchored stream (:meth:`judge_tracked`)."""
        return self.tracked_confidence_ratio * self.confidence_threshold

    def picture_shows(self, support: float) -> bool:
        """Rule 5 for a pose whose picture support is ``support``."""
        return self.min_image_support <= 0 or support >= self.min_image_support
