"""Turning recorded intensities into display values, in the polar domain where it is cheap.

Integer frames stay integer (pyqtgraph maps uint8/uint16 through one lookup table, its fast path);
log display uses a precomputed table: value = 100 x 20 log10(I + 1), i.e. centi-dB, in uint16.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

CENTI_DB = 100.0


@lru_cache(maxsize=2)
def _log_table(n: int) -> np.ndarray:
    return np.rint(CENTI_DB * 20.0 * np.log10(np.arange(n, dtype=np.float64) + 1.0)).astype(np.uint16)


def display_values(intensity: np.ndarray, log: bool) -> np.ndarray:
    """Values the LUT maps: recorded counts (linear) or centi-dB (log)."""
    if not log:
        return intensity if intensity.dtype != np.float64 else intensity.astype(np.float32)
    if intensity.dtype == np.uint8:
        return _log_table(256)[intensity]
    if intensity.dtype == np.uint16:
        return _log_table(65536)[intensity]
    return (CENTI_DB * 20.0 * np.log10(np.maximum(intensity, 0).astype(np.float32) + 1.0)).astype(np.float32)


def to_display_unit(value: float, log: bool) -> float:
    return value / CENTI_DB if log else value


def auto_levels(values: np.ndarray, lo_pct: float = 1.0, hi_pct: float = 99.7) -> tuple[float, float]:
    sub = values[::4, ::4]
    lo, hi = np.percentile(sub, [lo_pct, hi_pct])
    return float(lo), float(max(hi, lo + 1.0))


def nice_step(span: float, target: int = 5) -> float:
    """1, 2 or 5 x 10^k so that span holds about `target` steps (range rings)."""
    raw = span / max(target, 1)
    k = np.floor(np.log10(raw))
    for m in (1, 2, 5, 10):
        if m * 10**k >= raw:
            return float(m * 10**k)
    return float(10 ** (k + 1))
