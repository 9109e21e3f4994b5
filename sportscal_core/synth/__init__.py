"""Synthetic broadcast-image generator: frames that look like sports broadcasts, with ground truth
(visible field markings, soft playing-surface mask, homography), for training and testing the
marking detectors (paper, Sec. IV-A) without hand labels.

``render_broadcast_frame(camera, template, rng, style=None)`` renders one frame;
``sample_frame(sport, prior, rng)`` draws the camera from a venue prior and the look
(``FrameStyle.sample``) as well.  Modules: ``broadcast`` (composition, camera effects, ground
truth), ``style`` (the look), ``surface`` (field-plane textures, line colours), ``actors``
(players, officials, goals and nets), ``stadium`` (boards, crowd, overlays), ``geometry``
(clipped plane projection and texture mapping).
"""
from .broadcast import (MARKING_ALPHA, VISIBLE_OPACITY, SyntheticFrame, render_broadcast_frame,
                        sample_frame, soft_surface_mask)
from .style import SPORTS, FrameStyle, Kit

__all__ = [
    "MARKING_ALPHA",
    "SPORTS",
    "VISIBLE_OPACITY",
    "FrameStyle",
    "Kit",
    "SyntheticFrame",
    "render_broadcast_frame",
    "sample_frame",
    "soft_surface_mask",
]
