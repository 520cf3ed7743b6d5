"""How much a navigation track jitters from sample to sample: the white part of its error.

A DVL/INS (or USBL-aided) track's error has two parts. The drift is a slow random walk: its covariance
grows along the track, and between two frames close in time it has hardly grown. The white part is new
at every sample, so two frames 50 ms apart still differ by it twice over. A track's covariance (when it
has one) is absolute; the growth between two samples says nothing of the white part, and a between-pose
factor built from the growth alone trusts the relative motion of nearby frames far too much: the clicks
must then absorb the jitter, and the association's predictions are overconfident.

The white part is measured from the track itself, as a navigation engineer would: the vehicle's true
motion is smooth at the sample rate, so the second difference of the positions (and attitudes) is the
white noise, e_{k+1} - 2 e_k + e_{k-1}, of variance 6 sigma^2 when the samples are evenly spaced. A
robust spread (the median absolute deviation) keeps manoeuvres and the odd outlier out of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_SAMPLES = 8
MAX_SAMPLES = 20000            # a long track: evenly spaced runs of samples are enough for the spread


@dataclass(frozen=True)
class NavJitter:
    """Per-axis sigma of the track's white error: position (m, x y z) and attitude (rad, roll pitch yaw)."""

    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]


def _robust_sigma(d2: np.ndarray) -> np.ndarray:
    """sigma of white noise from its second differences, per column."""
    med = np.median(d2, axis=0)
    mad = np.median(np.abs(d2 - med), axis=0)
    return 1.4826 * mad / np.sqrt(6.0)


def track_jitter(t_ns: np.ndarray, xyz: np.ndarray, rpy: np.ndarray) -> NavJitter | None:
    """The track's white error, or None when it is too short to tell (or not evenly sampled enough)."""
    t = np.asarray(t_ns, np.int64)
    if len(t) < MIN_SAMPLES:
        return None
    step = max(1, len(t) // MAX_SAMPLES)
    t, xyz, rpy = t[::step], np.asarray(xyz, float)[::step], np.unwrap(np.asarray(rpy, float)[::step], axis=0)
    dt = np.diff(t).astype(np.float64)
    # only triples of evenly spaced samples (within 10 %): an uneven triple's second difference holds motion
    even = (dt[:-1] > 0) & (np.abs(dt[1:] - dt[:-1]) <= 0.1 * dt[:-1])
    if even.sum() < MIN_SAMPLES - 2:
        return None
    d2x = (xyz[2:] - 2 * xyz[1:-1] + xyz[:-2])[even]
    d2a = (rpy[2:] - 2 * rpy[1:-1] + rpy[:-2])[even]
    sx, sa = _robust_sigma(d2x), _robust_sigma(d2a)
    return NavJitter(tuple(float(v) for v in sx), tuple(float(v) for v in sa))
