"""2D elevation maps at a chosen North/East resolution (Sec. III-A): the depth of the points falling in
each cell (their mean), NaN where none fell. Rows are North (x), columns East (y), like NED."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class ElevationMap:
    x0: float               # north of the first row's edge, m
    y0: float               # east of the first column's edge, m
    res: float              # cell size, m
    depth: np.ndarray       # (nx, ny) float32, NaN = empty
    count: np.ndarray       # (nx, ny) int32 points per cell

    @classmethod
    def from_points(cls, xyz: np.ndarray, res: float, bounds: tuple[float, float, float, float] | None = None) -> "ElevationMap":
        """bounds (x_min, x_max, y_min, y_max); default the points' own, snapped to the grid."""
        xyz = np.asarray(xyz, float)
        if bounds is None:
            lo, hi = xyz[:, :2].min(0), xyz[:, :2].max(0)
            bounds = (np.floor(lo[0] / res) * res, np.ceil(hi[0] / res) * res + res,
                      np.floor(lo[1] / res) * res, np.ceil(hi[1] / res) * res + res)
        x0, x1, y0, y1 = bounds
        nx, ny = max(int(round((x1 - x0) / res)), 1), max(int(round((y1 - y0) / res)), 1)
        i = np.floor((xyz[:, 0] - x0) / res).astype(np.int64)
        j = np.floor((xyz[:, 1] - y0) / res).astype(np.int64)
        ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        flat = i[ok] * ny + j[ok]
        cnt = np.bincount(flat, minlength=nx * ny)
        s = np.bincount(flat, weights=xyz[ok, 2], minlength=nx * ny)
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.where(cnt > 0, s / np.maximum(cnt, 1), np.nan)
        return cls(float(x0), float(y0), float(res), d.reshape(nx, ny).astype(np.float32),
                   cnt.reshape(nx, ny).astype(np.int32))

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth.shape

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        nx, ny = self.shape
        return (self.x0, self.x0 + nx * self.res, self.y0, self.y0 + ny * self.res)

    @property
    def valid(self) -> np.ndarray:
        return np.isfinite(self.depth)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        nx, ny = self.shape
        return self.x0 + (np.arange(nx) + 0.5) * self.res, self.y0 + (np.arange(ny) + 0.5) * self.res

    def cell_of(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        return (np.floor((np.asarray(x) - self.x0) / self.res).astype(np.int64),
                np.floor((np.asarray(y) - self.y0) / self.res).astype(np.int64))

    def sample(self, x, y) -> np.ndarray:
        """Bilinear depth at (x, y) over the valid cells (NaN next to empty ones or outside)."""
        fx = (np.asarray(x, float) - self.x0) / self.res - 0.5
        fy = (np.asarray(y, float) - self.y0) / self.res - 0.5
        i, j = np.floor(fx).astype(np.int64), np.floor(fy).astype(np.int64)
        a, b = fx - i, fy - j
        nx, ny = self.shape
        out = np.zeros(np.shape(fx))
        ok = (i >= 0) & (j >= 0) & (i + 1 < nx) & (j + 1 < ny)
        ii, jj, aa, bb = i[ok], j[ok], a[ok], b[ok]
        d = self.depth
        out[ok] = ((1 - aa) * (1 - bb) * d[ii, jj] + aa * (1 - bb) * d[ii + 1, jj] + (1 - aa) * bb * d[ii, jj + 1]
                   + aa * bb * d[ii + 1, jj + 1])
        out[~ok] = np.nan
        return out

    def filled(self) -> np.ndarray:
        """Depth with the empty cells filled from their nearest valid neighbour (for display and smoothing)."""
        from scipy import ndimage
        v = self.valid
        if v.all() or not v.any():
            return self.depth.copy()
        idx = ndimage.distance_transform_edt(~v, return_distances=False, return_indices=True)
        return self.depth[tuple(idx)]
