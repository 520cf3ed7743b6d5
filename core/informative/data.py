"""Frames -> network inputs: the polar frame (range x beam) on a log scale (log_intensity), standardised
per frame and resized to INPUT_SIZE x INPUT_SIZE with area averaging.

Why the polar frame at 96 x 96: the polar image keeps every beam's geometry without the empty corners of
the fan (a third of a fan image is background); 96 px keeps the 3-6 defining features of a target
(~1.25 deg per column over 120 deg, a few range bins per pixel) and lets one frame score in about a
millisecond on two CPU threads.
"""

from __future__ import annotations

import cv2
import numpy as np

from .networks import INPUT_SIZE


def log_intensity(intensity: np.ndarray) -> np.ndarray:
    """The frame on a compressed scale. 8-bit samples are compressed already by the sonar's software (ARIS
    and Gemini store them so, as do most 8-bit fan pictures; recording.py): taking their log again would
    squeeze the bright targets against the floor. Wider samples are linear counts, log-compressed here."""
    if intensity.dtype == np.uint8:
        return intensity.astype(np.float32)
    return np.log1p(intensity.astype(np.float32))


def prepare(intensity: np.ndarray, size: int = INPUT_SIZE) -> np.ndarray:
    a = log_intensity(intensity)
    a = cv2.resize(a, (size, size), interpolation=cv2.INTER_AREA)
    return ((a - a.mean()) / (a.std() + 1e-6)).astype(np.float32)


def prepare_many(frames) -> np.ndarray:
    return np.stack([prepare(f.intensity if hasattr(f, "intensity") else f) for f in frames])[:, None]


def augment(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Sonar-sensible augmentation of prepared inputs (N, 1, H, W): gain changes (an offset and a scale in
    the log domain), speckle (log of Gamma noise), small shifts in range and bearing. No flips: a flip in
    range breaks the geometry; one in bearing is allowed only with symmetric sonars, so not by default."""
    x = x.copy()
    n = len(x)
    x *= rng.uniform(0.9, 1.1, (n, 1, 1, 1)).astype(np.float32)
    x += rng.normal(0, 0.1, (n, 1, 1, 1)).astype(np.float32)
    # mild extra speckle: strong noise here drowned the few-pixel features and stalled training
    x += 0.03 * np.log(rng.gamma(4.0, 0.25, x.shape)).astype(np.float32)
    for i in range(n):
        x[i] = np.roll(x[i], (int(rng.integers(-2, 3)), int(rng.integers(-2, 3))), axis=(1, 2))
    return x
