"""PTZ smoothing: no lag on constant-rate motion, less jitter, confidence-weighted, resets."""
import math

import numpy as np

from sportscal_core.smooth import PtzSmoother


def test_constant_rate_pan_has_no_steady_state_lag():
    s = PtzSmoother()
    rate = math.radians(10)  # 10 deg/s
    for i in range(100):
        t = i / 25
        out = s.update(t, rate * t, -0.2, 3000.0)
    assert abs(out.pan - rate * t) < 1e-6
    assert abs(out.rates[0] - rate) < 1e-6


def test_jitter_is_reduced_and_lag_is_under_one_frame():
    rng = np.random.default_rng(0)
    s = PtzSmoother()
    rate, noise = math.radians(5), math.radians(0.05)
    raw_err, smooth_err = [], []
    for i in range(400):
        t = i / 25
        truth = rate * t + 0.2 * math.sin(0.5 * t)
        z = truth + rng.normal(0, noise)
        out = s.update(t, z, -0.2, 3000.0)
        if i > 50:
            raw_err.append(z - truth)
            smooth_err.append(out.pan - truth)
    assert np.std(np.diff(smooth_err)) < 0.8 * np.std(np.diff(raw_err))
    # bias (lag) on the moving target stays below one frame of motion
    assert abs(np.mean(smooth_err)) < rate / 25


def test_low_confidence_moves_less_and_gap_resets():
    s = PtzSmoother()
    s.update(0.0, 0.0, 0.0, 3000.0)
    s.update(0.04, 0.0, 0.0, 3000.0)
    low = s.update(0.08, 0.1, 0.0, 3000.0, confidence=0.1).pan
    s2 = PtzSmoother()
    s2.update(0.0, 0.0, 0.0, 3000.0)
    s2.update(0.04, 0.0, 0.0, 3000.0)
    high = s2.update(0.08, 0.1, 0.0, 3000.0, confidence=1.0).pan
    assert 0 < low < high
    after_gap = s.update(5.0, 1.0, 0.1, 2000.0)
    assert (after_gap.pan, after_gap.tilt) == (1.0, 0.1)
    assert abs(after_gap.focal_length - 2000.0) < 1e-9
