"""Smoothing of pan, tilt and focal length for PTZ controllers.

A constant-velocity (alpha-beta) filter per channel on (pan rad, tilt rad, log focal length):
a constant-rate pan is followed with no steady-state lag, and the correction gain follows the
calibration confidence, so uncertain frames move the output less. A reset (cut, lost frames)
restarts from the next measurement. After a restart the gains start as a least-squares line
fit over the measurements so far (n-th: alpha 2(2n-1)/(n(n+1)), beta 6/(n(n+1))) and fall to
the steady gains within ~10 frames, so a pan in progress is picked up at once instead of
being smoothed towards standing still. Raw values stay available next to the smoothed ones.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SmootherConfig:
    """Gains of the alpha-beta filter at full confidence."""

    alpha: float = 0.3
    """Position gain (1: no smoothing). 0.6 left ~2x the jitter on ``bench video``."""
    beta: float = 0.053
    """Velocity gain: alpha^2 / (2 - alpha), the Benedict-Bordner choice."""
    max_gap_s: float = 0.5
    """A gap longer than this between measurements restarts the filter."""


@dataclass(frozen=True)
class SmoothedPtz:
    """Smoothed pan, tilt (rad), focal length (px) and their rates (per second)."""

    pan: float
    tilt: float
    focal_length: float
    rates: tuple[float, float, float]  # d pan/dt, d tilt/dt (rad/s), d log f/dt (1/s)


class PtzSmoother:
    """Alpha-beta filter over a stream of (time, pan, tilt, focal length, confidence)."""

    def __init__(self, config: SmootherConfig = SmootherConfig()):
        self.config = config
        self._x: np.ndarray | None = None  # pan, tilt, log f
        self._v = np.zeros(3)              # their rates (per s)
        self._t: float | None = None
        self._n = 0                        # measurements since the last restart

    def reset(self) -> None:
        """Forget the state (a cut, or a lost stretch)."""
        self._x, self._t, self._n = None, None, 0
        self._v = np.zeros(3)

    def update(self, t: float, pan: float, tilt: float, focal_length: float,
               confidence: float = 1.0) -> SmoothedPtz:
        """Feed one measurement at time ``t`` (s); returns the smoothed state at ``t``."""
        z = np.array([pan, tilt, math.log(focal_length)])
        dt = None if self._t is None else t - self._t
        if self._x is None or dt is None or dt <= 0 or dt > self.config.max_gap_s:
            self._x, self._v, self._n = z, np.zeros(3), 1
        else:
            self._n += 1
            n, c = self._n, float(np.clip(confidence, 0.0, 1.0))
            a = max(self.config.alpha, 2 * (2 * n - 1) / (n * (n + 1))) * c
            b = max(self.config.beta, 6 / (n * (n + 1))) * c
            predicted = self._x + self._v * dt
            r = z - predicted
            self._x = predicted + a * r
            self._v = self._v + b * r / dt
        self._t = t
        return SmoothedPtz(float(self._x[0]), float(self._x[1]), float(math.exp(self._x[2])),
                           tuple(float(v) for v in self._v))
