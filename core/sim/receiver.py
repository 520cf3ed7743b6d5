"""What the sonar's receiver does to the echoes before they are stored: the speckle's grain over the
resolution cell, and crosstalk between beams. Kept apart from the scene's image formation
(acoustics.py), which calls both."""

from __future__ import annotations

import numpy as np


def crosstalk_kernel(n_beams: int, level_db: float) -> np.ndarray:
    """Leakage of a beam's energy into the beams `d` away (d = 1 .. n-1): 10**(level_db/10) / d. A line
    array's sidelobes fall off as 1/d in amplitude squared only far out; the 1/d law is the envelope
    of a tapered array's far sidelobes (Urick, Principles of Underwater Sound, 1983, ch. 3) and of the
    channel coupling that makes the ARIS streaks; its level is fitted to real frames (realism_fit.fit_crosstalk)."""
    d = np.arange(1, n_beams, dtype=np.float64)
    return 10 ** (level_db / 10) / d


def add_crosstalk(E: np.ndarray, level_db: float) -> np.ndarray:
    """E (bins x beams) plus every beam's leakage into the others at the same range (a linear
    convolution along the beams with crosstalk_kernel, both sides, by FFT)."""
    nm = E.shape[1]
    k = crosstalk_kernel(nm, level_db)
    full = np.concatenate([k[::-1], [0.0], k]).astype(np.float32)       # offsets -(n-1) .. n-1
    n = int(2 ** np.ceil(np.log2(2 * nm + full.size)))
    F = np.fft.rfft(E, n, axis=1) * np.fft.rfft(full, n)[None, :]
    leak = np.fft.irfft(F, n, axis=1)[:, nm - 1:2 * nm - 1]
    return E + np.maximum(leak, 0).astype(E.dtype)


def coherent_speckle(rng: np.random.Generator, shape: tuple[int, int], looks: float, sigma_bins: float,
                     sigma_beams: float, level: np.ndarray | None = None, coherent_share: float = 0.0) -> np.ndarray:
    """Unit-mean speckle with the grain of the sonar's resolution cell. Each look is the intensity of a
    circular complex Gaussian field (many random scatterers per cell) smoothed by the amplitude point
    spread, so neighbouring bins share scatterers: still exponential per look (Rayleigh amplitude), but
    correlated over the pulse length and the beam width, as a real sonar's is (Goodman, Speckle
    Phenomena in Optics, 2007, ch. 3-5). Looks are rounded to whole looks and averaged.

    With coherent_share k > 0 and `level` (each cell's mean echo over the frame's median), a cell is a
    constant phasor plus the random sum (Goodman, sec. 2.9: Rician statistics), with coherent-to-diffuse
    power ratio K = k * level: a strong echo comes from few strong scatterers (a facet, an object's
    face) more than from many weak ones, so bright returns are smoother than fully developed speckle,
    as in the real ARIS frames (std/mean of floor patches falls from 0.25 to 0.16 with brightness).
    Unit mean at every K; k = 0 is the law above, draw for draw."""
    from scipy.ndimage import gaussian_filter
    acc = np.zeros(shape, np.float32)
    n = max(1, int(round(looks)))
    K = None
    if coherent_share > 0 and level is not None:
        K = (coherent_share * np.maximum(level, 0)).astype(np.float32)
        c, d = np.sqrt(K / (1 + K)), np.sqrt(1 / (1 + K))
    for _ in range(n):
        re = gaussian_filter(rng.standard_normal(shape, dtype=np.float32), (sigma_bins, sigma_beams), mode="wrap")
        im = gaussian_filter(rng.standard_normal(shape, dtype=np.float32), (sigma_bins, sigma_beams), mode="wrap")
        if K is None:
            acc += re * re + im * im
        else:
            s = np.sqrt(max(float(np.mean(re * re + im * im)), 1e-12))
            acc += (c + d * re / s) ** 2 + (d * im / s) ** 2
    if K is not None:
        return acc / n
    return acc / max(float(acc.mean()), 1e-12)
