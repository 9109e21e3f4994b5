"""The joint centre of one camera from many of its frames (sportscal_core.center_fit)."""
import dataclasses

import numba as nb
import numpy as np
import pytest

from sportscal_core.alignment_kernel import _value
from sportscal_core.camera import PTZCamera
from sportscal_core.camera_fit import fit_camera
from sportscal_core.center_fit import MAX_SAMPLES, CenterSamples, fit_center
from sportscal_core.engine import render_edges
from sportscal_core.fields import load_template
from sportscal_core.refine import observe

SIZE = (1280, 720)
TEMPLATE = load_template("soccer")
CENTER = np.array([52.5, -42.0, 18.5])
OFF = np.array([0.6, -2.5, 1.2])  # a free centre's typical error: along the view, up


def frames(n: int) -> list[PTZCamera]:
    """One camera panning across the pitch while zooming and tilting."""
    t = np.linspace(0.0, 1.0, n)
    return [PTZCamera(2000 + 1500 * ti, np.radians(-25 + 50 * ti),
                      np.radians(-12 + 3 * np.sin(5 * ti)), CENTER, SIZE) for ti in t]


def samples_from(cams: list[PTZCamera], center: np.ndarray) -> CenterSamples:
    """Each frame's edges kept with the camera at ``center`` nearest to its true view (what a
    frame refined at the wrong centre looks like: the image fits, the physics does not)."""
    s = CenterSamples(TEMPLATE)
    for cam in cams:
        edges = render_edges(cam.homography, TEMPLATE, SIZE, line_width_px=3.0)
        s.add(observe(edges), fit_camera(cam.homography, SIZE, center, cam))
    return s


def test_joint_centre_converges_to_the_true_centre():
    cams = frames(12)
    s = samples_from(cams, CENTER + OFF)
    fit = s.fit(CENTER + OFF)
    assert np.linalg.norm(fit.center - CENTER) < 0.25, fit.center - CENTER
    assert fit.cost < fit.start_cost
    # the frames' own cameras follow: pan, tilt and focal length near the truth
    pan = np.degrees(fit.cameras[:, 1] - [c.pan for c in cams])
    tilt = np.degrees(fit.cameras[:, 2] - [c.tilt for c in cams])
    size = s.views[0].camera[:2] * 2  # the samples' (w, h): the level's
    focal = np.exp(fit.cameras[:, 0]) / [c.scaled(tuple(size)).focal_length for c in cams] - 1
    assert np.abs(pan).max() < 0.05 and np.abs(tilt).max() < 0.05
    assert np.abs(focal).max() < 0.01
    # and the fit holds there when started at the truth
    again = samples_from(cams, CENTER).fit(CENTER)
    assert np.linalg.norm(again.center - CENTER) < 0.25


def test_one_frame_is_not_enough():
    with pytest.raises(ValueError, match="at least two frames"):
        fit_center(samples_from(frames(1), CENTER).views, np.zeros((1, 4)), CENTER)


def test_samples_are_thinned_evenly_and_merged():
    cams = frames(4)
    s = samples_from(cams, CENTER)
    edges = observe(render_edges(cams[0].homography, TEMPLATE, SIZE, line_width_px=3.0))
    for _ in range(MAX_SAMPLES):
        s.add(edges, cams[0])
    assert s.added == 4 + MAX_SAMPLES and MAX_SAMPLES // 2 < len(s) <= MAX_SAMPLES
    assert s.views[0].problem[1].dtype == np.uint16  # maps kept small: float16 bits
    other = samples_from(cams, CENTER)
    s.extend(other)
    assert s.added == 8 + MAX_SAMPLES and len(s) <= MAX_SAMPLES
    np.testing.assert_allclose(s.median_center(), CENTER)


def test_half_precision_maps_are_read_exactly():
    """The kernels read a kept float16 map (as its bits) exactly as its float32 copy: every
    half value decodes to itself, and a fit gives the same centre and cameras to the bit."""
    bits = np.arange(1 << 16, dtype=np.uint16)
    decoded = _decode_all(bits)
    want = bits.view(np.float16).astype(np.float64)
    assert np.array_equal(decoded, want, equal_nan=True)
    cams = frames(6)
    s = samples_from(cams, CENTER + OFF)
    views32 = [dataclasses.replace(v, problem=(v.problem[0],
                                               v.problem[1].view(np.float16).astype(np.float32),
                                               *v.problem[2:])) for v in s.views]
    start = np.array(s.cameras)
    half, single = fit_center(s.views, start, CENTER + OFF), fit_center(views32, start,
                                                                          CENTER + OFF)
    assert np.array_equal(half.center, single.center) and half.cost == single.cost
    assert np.array_equal(half.cameras, single.cameras)


@nb.njit
def _decode_all(bits):
    out = np.empty(len(bits))
    for i in range(len(bits)):
        out[i] = _value(bits.reshape(-1, 1, 1), i, 0, 0)
    return out


def test_half_bits_are_numpys_float16_bits():
    """The kept maps' float16 bits (OpenCV's conversion for float32 maps) equal numpy's cast
    (round to nearest even), for 1- and 3-channel maps, with values past float16's range."""
    from sportscal_core.alignment_kernel import half_bits
    rng = np.random.default_rng(0)
    for shape in ((37, 53), (36, 64, 3)):
        m = (rng.standard_normal(shape) * 10.0 ** rng.uniform(-6, 6, shape)).astype(np.float32)
        with np.errstate(over="ignore"):  # past 65504: inf, as OpenCV's
            expected = m.astype(np.float16).view(np.uint16)
        np.testing.assert_array_equal(half_bits(m), expected)
    strided = np.zeros((8, 8, 3), np.float32)[:, ::2]
    assert half_bits(strided).shape == (8, 4, 3)


def test_frames_made_beside_tracking_are_the_frames_made_at_the_fit():
    """A kept frame's problem made by an executor (a tracker's fit thread) is the one made
    when the frames are first fitted, and fits to the same centre."""
    from concurrent.futures import ThreadPoolExecutor

    class Counting(ThreadPoolExecutor):
        made = 0

        def submit(self, fn, *args, **kwargs):
            Counting.made += 1
            return super().submit(fn, *args, **kwargs)

    cams = frames(6)
    pyramids = [observe(render_edges(c.homography, TEMPLATE, SIZE, line_width_px=4))
                for c in cams]
    later, beside = CenterSamples(TEMPLATE), CenterSamples(TEMPLATE)
    with Counting(1) as pool:
        for levels, cam in zip(pyramids, cams):
            later.add(levels, cam)
            beside.add(levels, cam, pool)
        assert Counting.made == len(cams)  # each kept frame is made by the executor
        for a, b in zip(later.views, beside.views):
            np.testing.assert_array_equal(a.problem[1], b.problem[1])
            np.testing.assert_array_equal(a.camera, b.camera)
        np.testing.assert_array_equal(later.fit(CENTER + OFF).center,
                                      beside.fit(CENTER + OFF).center)
