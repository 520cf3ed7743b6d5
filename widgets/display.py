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


class DisplayMapper:
    """Recorded intensity -> uint8 colour index in one table lookup (log/linear and levels folded in).

    Done in the polar domain (fewer samples than the fan), so the fan remap and the upload run on
    8-bit data: pyqtgraph's indexed fast path, no per-pixel float work on the GUI thread.
    """

    def __init__(self):
        self.log = True
        self.levels = (0.0, 1.0)      # in display values (counts or centi-dB)
        self._tables: dict[int, np.ndarray] = {}

    def set(self, log: bool | None = None, levels: tuple[float, float] | None = None) -> None:
        if log is not None:
            self.log = log
        if levels is not None:
            self.levels = (float(levels[0]), float(levels[1]))
        self._tables.clear()

    def _table(self, n: int) -> np.ndarray:
        t = self._tables.get(n)
        if t is None:
            vals = display_values(np.arange(n, dtype=np.uint16 if n > 256 else np.uint8), self.log).astype(np.float64)
            t = self._scale(vals)
            self._tables[n] = t
        return t

    def _scale(self, vals: np.ndarray) -> np.ndarray:
        lo, hi = self.levels
        return np.clip((vals - lo) * (255.0 / max(hi - lo, 1e-9)), 0, 255).astype(np.uint8)

    def __call__(self, intensity: np.ndarray) -> np.ndarray:
        if intensity.dtype == np.uint8:
            return self._table(256)[intensity]
        if intensity.dtype == np.uint16:
            return self._table(65536)[intensity]
        return self._scale(display_values(intensity, self.log).astype(np.float64))
