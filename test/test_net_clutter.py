"""The net is no marking, but every tennis and volleyball picture shows it as a long line:
with a marking hidden (behind the players, the net itself), the wrong-lines check must not
take the net for a line the pose failed to explain."""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from sportscal_core.camera import PTZCamera
from sportscal_core.engine import render_edges
from sportscal_core.fields import load_template
from sportscal_core.metrics import iou_part
from sportscal_core.refine import observe, refine

SIZE = (1280, 720)


def test_the_net_line_does_not_refuse_a_right_tennis_pose():
    t = load_template("tennis")
    cam = PTZCamera(2300.0, np.radians(90.0), np.radians(-24.0), np.array([-18.0, 5.485, 12.0]),
                    SIZE)
    edges = render_edges(cam.homography, t, SIZE, line_width_px=4)
    far = dataclasses.replace(t, polylines=(t.polylines[5],), line_widths=t.line_widths[5:6])
    assert np.allclose(far.polylines[0][:, 0], t.length)          # the far baseline
    edges[render_edges(cam.homography, far, SIZE, line_width_px=14) > 0] = 0
    top = cam.project(t.net_corners()[2:])                          # the net cord, 1.07 m up
    cv2.line(edges, tuple(int(v) for v in top[0]), tuple(int(v) for v in top[1]), 255, 4)
    a = refine(observe(edges), t, [cam])
    assert iou_part(a.homography, cam.homography, SIZE, (0.0, 0.0, t.length, t.width)) > 0.99
    assert a.missing_line_px >= 150 and not a.contradicted
    without = refine(observe(edges), dataclasses.replace(t, net=None), [cam])
    assert without.contradicted  # the same edges, had the template no net
