"""Per-frame uncertainty of pan, tilt and focal length from the refinement's normal
equations: finite, in the documented units, and larger when fewer markings are in view."""
from dataclasses import replace

import numpy as np
import pytest

from sportscal_core.camera import PTZCamera
from sportscal_core.engine import render_edges
from sportscal_core.fields import load_template
from sportscal_core.pipeline import CameraEstimate, estimate_covariance
from sportscal_core.refine import RefineConfig, observe, refine

SIZE = (1280, 720)
TEMPLATE = load_template("soccer")
CENTER = np.array([52.0, -45.0, 17.0])
# tracking's refinement: the finest level, centre held or free
CONFIG = RefineConfig(schedule=((1, 2, 1, True),), polish_iterations=1)
CAMERAS = [PTZCamera(2400.0, np.radians(p), np.radians(-12.0), CENTER, SIZE)
           for p in (-20.0, 0.0, 18.0)]


def half_template():
    """The template with every other marking gone (what the edge image shows)."""
    keep = slice(None, None, 2)
    return replace(TEMPLATE, polylines=TEMPLATE.polylines[keep],
                   line_widths=TEMPLATE.line_widths[keep])


def estimate(cam: PTZCamera, drawn, free_center: bool) -> CameraEstimate:
    """The estimate refined from the true camera on an edge image of ``drawn``'s markings."""
    edges = render_edges(cam.homography, drawn, SIZE, line_width_px=3.0)
    a = refine(observe(edges, CONFIG), TEMPLATE, [cam], replace(CONFIG, free_center=free_center))
    return CameraEstimate(True, "", 1.0, a.homography, a.camera,
                          covariance=estimate_covariance(a.covariance))


@pytest.mark.parametrize("free_center", [False, True])
def test_sigma_grows_when_half_the_markings_are_gone(free_center):
    half = half_template()
    for cam in CAMERAS:
        full, fewer = estimate(cam, TEMPLATE, free_center), estimate(cam, half, free_center)
        s_full, s_half = np.array(full.ptz_sigma), np.array(fewer.ptz_sigma)
        assert np.all(np.isfinite(s_full)) and np.all(s_full > 0)
        assert np.all(s_half > 1.2 * s_full), (s_full, s_half)


def test_covariance_layout_and_units():
    """(7, 7) over pan, tilt, roll (rad), ln f, centre (m): the centre block is zero when it
    was held, not when free; with the centre held, a clean wide view pins pan and tilt to
    hundredths of a degree and the focal length to a fraction of a percent."""
    held = estimate(CAMERAS[1], TEMPLATE, False)
    free = estimate(CAMERAS[1], TEMPLATE, True)
    for est in (held, free):
        c = est.covariance
        assert c.shape == (7, 7) and np.allclose(c, c.T)
        assert np.all(np.linalg.eigvalsh(c) > -1e-12)
        np.testing.assert_allclose(est.ptz_covariance, c[np.ix_([0, 1, 3], [0, 1, 3])])
    pan, tilt, focal = held.ptz_sigma
    assert 0 < pan < np.radians(0.05) and 0 < tilt < np.radians(0.05) and 0 < focal < 0.005
    assert np.all(held.covariance[4:] == 0) and np.all(held.covariance[:, 4:] == 0)
    assert np.all(np.diag(free.covariance)[4:] > 0)
    # the centre trades off against pan and zoom: freeing it widens them
    assert np.all(np.array(free.ptz_sigma) > np.array(held.ptz_sigma))
