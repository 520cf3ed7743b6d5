"""Swath registration (Sec. III-A of the semantic-landmarks paper): navigation drifts most through turns,
so each new swath's elevation map is registered to the swaths before it where they overlap, in North,
East and Depth only (the compass is trusted). For each candidate North/East shift the depth offset is the
signed median of the depth differences over the overlap (sonar miscalibration, pressure sensor offsets),
and the cost the unsigned median distance after it, normalised over the overlapping cells (on band-passed maps, see
_band). Coarse to
fine: every other cell over the search window, then every cell around the best, then a parabola for the
sub-cell optimum."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .elevation import ElevationMap


@dataclass(frozen=True)
class SwathRegistrationParams:
    resolution: float = 0.05        # m, the maps' North/East cell
    search: float = 0.6             # m, +- North/East shifts tried (the paper saw up to 38 cm)
    min_overlap: int = 200          # cells; fewer and the swath keeps its navigation
    smooth: float = 0.1             # m: Gaussian pre-filter of both maps (bottom-detection noise), 0 = none
    detrend: float = 0.0            # m: take the large-scale shape off before matching (0 = not); see _band
    block_length: float = 12.0      # m along track: each block of a swath refined on its own, the shift
                                    # interpolated between block centres (0 = one shift a swath, the paper's)
    block_search: float = 0.25      # m, +- around the swath's shift searched for a block


@dataclass
class SwathShift:
    index: int
    north: float
    east: float
    depth: float
    overlap: int                   # cells
    cost_before: float             # m, unsigned median depth distance at zero shift (after depth alignment)
    cost_after: float
    axis: tuple = ((0.0, 0.0), (1.0, 0.0))       # (centre, unit direction) of the swath in North/East
    blocks: list = field(default_factory=list)   # (along-track position m, north, east, depth) per block

    def to_dict(self) -> dict:
        return {"swath": self.index, "north_m": self.north, "east_m": self.east, "depth_m": self.depth,
                "overlap_cells": self.overlap, "median_distance_before_m": self.cost_before,
                "median_distance_after_m": self.cost_after, "axis": [list(self.axis[0]), list(self.axis[1])],
                "blocks": [list(b) for b in self.blocks]}

    def correction(self, xyz: np.ndarray) -> np.ndarray:
        """(n, 3) shift of each point: the swath's, or interpolated along track between its blocks'."""
        if len(self.blocks) < 2:
            return np.tile([self.north, self.east, self.depth], (len(xyz), 1))
        c, u = np.asarray(self.axis[0]), np.asarray(self.axis[1])
        t = (xyz[:, :2] - c) @ u
        b = np.asarray(self.blocks, float)
        return np.stack([np.interp(t, b[:, 0], b[:, k]) for k in (1, 2, 3)], 1)


def _cost(ref: np.ndarray, mov: np.ndarray, di: int, dj: int, min_overlap: int) -> tuple[float, float, int]:
    """(cost, depth offset, overlap) of mov shifted by (di, dj) cells against ref (same grid)."""
    nx, ny = ref.shape
    a = ref[max(di, 0):nx + min(di, 0), max(dj, 0):ny + min(dj, 0)]
    b = mov[max(-di, 0):nx + min(-di, 0), max(-dj, 0):ny + min(-dj, 0)]
    d = (b - a).ravel()
    d = d[np.isfinite(d)]
    if d.size < min_overlap:
        return np.inf, 0.0, int(d.size)
    off = float(np.median(d))
    return float(np.median(np.abs(d - off))), off, int(d.size)


def smoothed(depth: np.ndarray, sigma_cells: float) -> np.ndarray:
    """NaN-aware Gaussian filter (normalised by the filtered mask); empty cells stay empty."""
    if sigma_cells <= 0:
        return depth.astype(np.float64)
    from scipy.ndimage import gaussian_filter
    v = np.isfinite(depth)
    num = gaussian_filter(np.where(v, depth, 0.0).astype(np.float64), sigma_cells)
    den = gaussian_filter(v.astype(np.float64), sigma_cells)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = num / den
    out[~v] = np.nan
    return out


def _band(depth: np.ndarray, p: SwathRegistrationParams) -> np.ndarray:
    """Band-pass of a map: noise smoothed away, and the large-scale shape of the bed too. A slow depth
    drift of the pressure sensor along a leg, on a sloping bed, looks like a North/East shift; what
    registers swaths without that confusion is the small-scale relief (and the structures)."""
    fine = smoothed(depth, p.smooth / p.resolution)
    if p.detrend <= 0:
        return fine
    return fine - smoothed(depth, p.detrend / p.resolution)


def register_pair(ref: ElevationMap, mov: ElevationMap, p: SwathRegistrationParams) -> tuple[float, float, float, int, float, float]:
    """Shift (north, east, depth) that brings `mov` onto `ref` (both on the same grid), overlap, costs."""
    A, B = _band(ref.depth, p), _band(mov.depth, p)
    both = np.isfinite(A) & np.isfinite(B)
    s = int(np.ceil(p.search / p.resolution))
    if both.sum() < p.min_overlap:
        return 0.0, 0.0, 0.0, int(both.sum()), np.nan, np.nan
    ii, jj = np.nonzero(both)                      # crop to where the overlap can be, for speed
    i0, i1 = max(ii.min() - s, 0), min(ii.max() + s + 1, A.shape[0])
    j0, j1 = max(jj.min() - s, 0), min(jj.max() + s + 1, A.shape[1])
    A, B = A[i0:i1, j0:j1], B[i0:i1, j0:j1]
    c0, off0, n0 = _cost(A, B, 0, 0, p.min_overlap)
    costs: dict[tuple[int, int], tuple[float, float, int]] = {}

    def cost(di, dj):
        if (di, dj) not in costs:
            costs[(di, dj)] = _cost(A, B, di, dj, p.min_overlap)
        return costs[(di, dj)][0]

    coarse = [(di, dj) for di in range(-s, s + 1, 2) for dj in range(-s, s + 1, 2)]
    bi, bj = min(coarse, key=lambda c: cost(*c))
    for _ in range(3):
        fine = [(bi + a, bj + b) for a in (-1, 0, 1) for b in (-1, 0, 1) if abs(bi + a) <= s and abs(bj + b) <= s]
        nb = min(fine, key=lambda c: cost(*c))
        if nb == (bi, bj):
            break
        bi, bj = nb
    best, off, n = costs[(bi, bj)]
    if not np.isfinite(best):
        return 0.0, 0.0, 0.0, n0, c0, c0
    if p.detrend > 0:             # the depth offset from the maps as they are (the band-pass took it off)
        Ar = ref.depth.astype(np.float64)[i0:i1, j0:j1]
        Br = mov.depth.astype(np.float64)[i0:i1, j0:j1]
        off = _cost(Ar, Br, bi, bj, 1)[1]
    fi = bi + _parabola(cost(bi - 1, bj), best, cost(bi + 1, bj))
    fj = bj + _parabola(cost(bi, bj - 1), best, cost(bi, bj + 1))
    # mov's cell (i - di) lands on ref's cell i: mov moves by +di cells; its depth by -off
    return fi * p.resolution, fj * p.resolution, -off, n, c0, best


def _parabola(a: float, b: float, c: float) -> float:
    if not (np.isfinite(a) and np.isfinite(c)):
        return 0.0
    den = a - 2 * b + c
    return float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) if den > 1e-12 else 0.0


def _axis(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = pts[:, :2].mean(0)
    w, V = np.linalg.eigh(np.cov((pts[:, :2] - c).T))
    return c, V[:, -1]


def _refine_blocks(mosaic: ElevationMap, pts: np.ndarray, sh: SwathShift, p: SwathRegistrationParams,
                   bounds) -> list:
    """Blocks of block_length along the swath, each registered (around the swath's shift) to the mosaic."""
    c, u = _axis(pts)
    sh.axis = (tuple(map(float, c)), tuple(map(float, u)))
    t = (pts[:, :2] - c) @ u
    edges = np.arange(t.min(), t.max() + p.block_length, p.block_length)
    if edges.size < 3:
        return []
    base = np.array([sh.north, sh.east, sh.depth])
    sub = SwathRegistrationParams(p.resolution, p.block_search, p.min_overlap, p.smooth, p.detrend, 0.0, 0.0)
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (t >= a) & (t < b)
        if sel.sum() < 100:
            continue
        mov = ElevationMap.from_points(pts[sel] + base, p.resolution, bounds)
        dn, de, dd, n, _, c1 = register_pair(mosaic, mov, sub)
        if n < p.min_overlap or not np.isfinite(c1):
            dn = de = dd = 0.0
        out.append((float((a + b) / 2), sh.north + dn, sh.east + de, sh.depth + dd))
    return out


def register_swaths(points: list[np.ndarray], p: SwathRegistrationParams | None = None,
                    progress=None) -> list[SwathShift]:
    """Each swath's points (world NED) in survey order -> its shift; swath 0 anchors the map. Each swath
    is registered to the mosaic of the swaths registered before it: as a whole (the paper), then block by
    block along track (navigation drifts within a leg too), the blocks' shifts interpolated."""
    p = p or SwathRegistrationParams()
    allp = np.vstack(points)
    lo, hi = allp[:, :2].min(0) - p.search, allp[:, :2].max(0) + p.search
    r = p.resolution
    bounds = (np.floor(lo[0] / r) * r, np.ceil(hi[0] / r) * r, np.floor(lo[1] / r) * r, np.ceil(hi[1] / r) * r)
    shifts = [SwathShift(0, 0.0, 0.0, 0.0, 0, np.nan, np.nan)]
    mosaic_sum = None
    mosaic_n = None
    for k, pts in enumerate(points):
        if k > 0:
            mosaic = ElevationMap(bounds[0], bounds[2], r, (mosaic_sum / np.maximum(mosaic_n, 1)).astype(np.float32), mosaic_n)
            mosaic.depth[mosaic_n == 0] = np.nan
            mov = ElevationMap.from_points(pts, r, bounds)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                dn, de, dd, n, c0, c1 = register_pair(mosaic, mov, p)
                sh = SwathShift(k, dn, de, dd, n, c0, c1)
                if p.block_length > 0 and n >= p.min_overlap:
                    sh.blocks = _refine_blocks(mosaic, pts, sh, p, bounds)
            shifts.append(sh)
            pts = pts + sh.correction(pts)
        m = ElevationMap.from_points(pts, r, bounds)
        s = np.nan_to_num(m.depth.astype(np.float64)) * m.count
        mosaic_sum = s if mosaic_sum is None else mosaic_sum + s
        mosaic_n = m.count.astype(np.int64) if mosaic_n is None else mosaic_n + m.count
        if progress is not None and progress(k + 1, len(points)) is False:
            from ..errors import Cancelled
            raise Cancelled(f"swath registration cancelled after {k + 1} of {len(points)} swaths")
    return shifts
