"""Structure recognition (Sec. III-B2 and III-E of the semantic-landmarks paper): the field's elevation
map is cut into circular patches every Delta_NE of radius r_patch = r_model + sqrt(2)/2 Delta_NE, each
described by the annuli histograms and scored against the model by the Euclidean norm of the per-region
EMDs. Structures are taken in decreasing size; each one found has its area removed before the next.

The paper scores every patch with early abort (partial sums against the best so far); `exhaustive` does
exactly that. For a whole field the product first ranks every patch at once with the same descriptor on
heights above a seabed reference (cumulative histograms by FFT convolution of the annuli with per-bin
indicator maps), then scores the best candidates exactly as the paper does. A model counts as found only
when its best patch scores under `accept` times what bare flat seabed scores, so a model that is not on
the field is reported as not found instead of being placed at its least-bad patch."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy import fft as sfft
from scipy import ndimage

from ..errors import Cancelled
from .catalogue import CadModel
from .descriptor import DescriptorParams, ModelDescriptor, annulus_kernels
from .elevation import ElevationMap

Progress = Callable[[int, int], bool | None]


@dataclass(frozen=True)
class RecognitionParams:
    delta_ne: float = 0.08          # patch sampling period (and the recognition map's cell), m (paper: 8 cm)
    accept: float = 0.35            # found when best score < accept x the flat-seabed score
    candidates: int = 12            # patches the exact score looks at (around the prescreen's minima)
    neighbourhood: int = 2          # cells around each candidate scored exactly
    seabed_window: float = 8.0      # m: wider than the largest structure (the seabed reference's opening)
    descriptor: DescriptorParams = field(default_factory=DescriptorParams)


@dataclass
class Detection:
    model: str
    found: bool
    score: float
    flat_score: float
    xy: tuple[float, float]          # patch centre, world NED m
    cell: tuple[int, int]
    r_patch: float
    seconds: float
    patches: int
    aborted: int = 0

    def to_dict(self) -> dict:
        return {"model": self.model, "found": self.found, "score": self.score, "flat_score": self.flat_score,
                "ratio": self.score / self.flat_score if self.flat_score else None, "xy": list(self.xy),
                "cell": list(self.cell), "r_patch": self.r_patch, "seconds": self.seconds, "patches": self.patches,
                "aborted": self.aborted}


def seabed_reference(heights: np.ndarray, res: float, window: float, coarse: float = 0.5) -> np.ndarray:
    """A smooth surface under the structures: block medians at `coarse` m, a grey opening wider than any
    structure (structures stick up; the opening takes them off), smoothed and brought back to the grid."""
    nx, ny = heights.shape
    k = max(int(round(coarse / res)), 1)
    px, py = (-nx) % k, (-ny) % k
    h = np.pad(heights, ((0, px), (0, py)), constant_values=np.nan)
    blocks = h.reshape(h.shape[0] // k, k, h.shape[1] // k, k).transpose(0, 2, 1, 3).reshape(h.shape[0] // k, h.shape[1] // k, -1)
    with np.errstate(all="ignore"):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            med = np.nanmedian(blocks, axis=2)
    v = np.isfinite(med)
    if not v.any():
        return np.full_like(heights, np.nan)
    idx = ndimage.distance_transform_edt(~v, return_distances=False, return_indices=True)
    med = med[tuple(idx)]
    w = max(int(round(window / coarse)), 1)
    ref = ndimage.grey_opening(med, size=(w, w))
    ref = ndimage.uniform_filter(ref, size=max(w // 2, 1))
    gi = (np.arange(nx) + 0.5) / k - 0.5
    gj = (np.arange(ny) + 0.5) / k - 0.5
    I, J = np.meshgrid(gi, gj, indexing="ij")
    return ndimage.map_coordinates(ref, [I, J], order=1, mode="nearest").astype(np.float32)


def seabed_map(m: ElevationMap, window: float) -> ElevationMap:
    """The seabed reference of an elevation map, as a depth map on the same grid (for sampling at points)."""
    ref = seabed_reference(-m.depth.astype(np.float64), m.res, window)
    return ElevationMap(m.x0, m.y0, m.res, (-ref).astype(np.float32), m.count)


def prescreen(rel: np.ndarray, desc: ModelDescriptor) -> np.ndarray:
    """Score of every patch centre at once on heights above the seabed reference (NaN = no data); cells
    whose patch has too little data score inf."""
    p = desc.params
    valid = np.isfinite(rel)
    kernels = annulus_kernels(desc.r_patch, desc.res, p.n_regions)
    m = kernels[0].shape[0]
    shape = (rel.shape[0] + m - 1, rel.shape[1] + m - 1)
    fshape = [sfft.next_fast_len(s, real=True) for s in shape]
    K = [sfft.rfft2(k[::-1, ::-1], fshape) for k in kernels]

    Fv = sfft.rfft2(valid.astype(np.float32), fshape)
    counts = [sfft.irfft2(Fv * kk, fshape)[m // 2:m // 2 + rel.shape[0], m // 2:m // 2 + rel.shape[1]] for kk in K]
    need = p.min_valid * np.array([k.sum() for k in kernels])
    r = np.where(valid, rel, np.inf)
    acc = np.zeros((p.n_regions,) + rel.shape)
    w = desc.bin_width
    for e_idx, e in enumerate(desc.edges[1:-1]):                        # the last CDF value is 1 on both sides
        Fi = sfft.rfft2((r <= e).astype(np.float32), fshape)
        for k, kk in enumerate(K):
            c = sfft.irfft2(Fi * kk, fshape)[m // 2:m // 2 + rel.shape[0], m // 2:m // 2 + rel.shape[1]]
            cdf = c / np.maximum(counts[k], 1e-6)
            acc[k] += np.abs(cdf - desc.cdf[k, e_idx]) * w
    score = np.sqrt((acc**2).sum(0))
    enough = np.all([counts[k] >= need[k] - 0.5 for k in range(p.n_regions)], axis=0)
    return np.where(enough, score, np.inf)


def _patch_values(H: np.ndarray, desc: ModelDescriptor, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
    di, dj, _ = desc.offsets
    ii, jj = i + di, j + dj
    inside = (ii >= 0) & (jj >= 0) & (ii < H.shape[0]) & (jj < H.shape[1])
    h = np.full(di.shape, np.nan)
    h[inside] = H[ii[inside], jj[inside]]
    return h, np.isfinite(h)


def exhaustive(H: np.ndarray, desc: ModelDescriptor, early_abort: bool = True,
               centres: list[tuple[int, int]] | None = None) -> tuple[tuple[int, int], float, int]:
    """The paper's search: every patch centre (or the given ones) scored exactly, with early abort against
    the best so far. Returns (best cell, best score, patches aborted)."""
    if centres is None:
        centres = [(i, j) for i in range(H.shape[0]) for j in range(H.shape[1])]
    best, best_ij, aborted = np.inf, (-1, -1), 0
    for i, j in centres:
        h, v = _patch_values(H, desc, i, j)
        s = desc.score_values(h, v, best if early_abort else np.inf)
        if not np.isfinite(s):
            aborted += int(early_abort and np.isfinite(best) and v.any())
            continue
        if s < best:
            best, best_ij = s, (i, j)
    return best_ij, best, aborted


def recognise(field_map: ElevationMap, models: list[CadModel], params: RecognitionParams | None = None,
              progress: Progress | None = None) -> list[Detection]:
    """Each model in decreasing size: its best patch, its score and whether it counts as found; the area of
    every structure found is removed before the next model. Patch centres are every Delta_NE; the patches
    themselves are described on `field_map` at its own (finer) resolution, as the paper does (1 cm maps,
    8 cm sampling); the prescreen runs on the map re-gridded to Delta_NE cells."""
    p = params or RecognitionParams()
    res = p.delta_ne
    Hf = -field_map.depth.astype(np.float64)
    same = abs(field_map.res - res) <= 1e-9
    Hc = Hf.copy() if same else _regrid(field_map, res)
    ref = seabed_reference(Hc, res, p.seabed_window)
    out: list[Detection] = []
    order = sorted(models, key=lambda m: -m.r_model)

    def fine_cell(c):        # a Delta_NE grid centre -> the fine map's cell holding it
        x, y = (c[0] + 0.5) * res, (c[1] + 0.5) * res
        return int(np.floor(x / field_map.res)), int(np.floor(y / field_map.res))

    for n, model in enumerate(order):
        t0 = time.perf_counter()
        coarse = ModelDescriptor.build(model, res, res, p.descriptor)
        desc = coarse if same else ModelDescriptor.build(model, field_map.res, res, p.descriptor)
        score_map = prescreen(Hc - ref, coarse)
        cands = _minima(score_map, max(int(model.r_model / res / 2), 1), p.candidates)
        around = sorted({(i + a, j + b) for i, j in cands for a in range(-p.neighbourhood, p.neighbourhood + 1)
                         for b in range(-p.neighbourhood, p.neighbourhood + 1)
                         if 0 <= i + a < Hc.shape[0] and 0 <= j + b < Hc.shape[1]},
                        key=lambda c: score_map[c])
        fine = [fine_cell(c) for c in around]
        (bi, bj), best, aborted = exhaustive(Hf, desc, True, fine) if fine else ((-1, -1), np.inf, 0)
        found = bool(np.isfinite(best) and best < p.accept * desc.flat_score)
        x, y = field_map.x0 + (bi + 0.5) * field_map.res, field_map.y0 + (bj + 0.5) * field_map.res
        det = Detection(model.name, found, float(best), desc.flat_score, (float(x), float(y)), (int(bi), int(bj)),
                        float(desc.r_patch), time.perf_counter() - t0, int(np.isfinite(score_map).sum()), aborted)
        out.append(det)
        if found:                                    # Sec. III-E: the structure's area leaves the field
            Hf, Hc = _remove(Hf, desc, bi, bj), _remove(Hc, coarse, int((x - field_map.x0) // res),
                                                        int((y - field_map.y0) // res))
        if progress is not None and progress(n + 1, len(order)) is False:
            raise Cancelled(f"recognition cancelled after {n + 1} of {len(order)} models")
    return out


def _remove(H: np.ndarray, desc: ModelDescriptor, i: int, j: int) -> np.ndarray:
    di, dj, _ = desc.offsets
    ii, jj = i + di, j + dj
    ok = (ii >= 0) & (jj >= 0) & (ii < H.shape[0]) & (jj < H.shape[1])
    H = H.copy()
    H[ii[ok], jj[ok]] = np.nan
    return H


def _regrid(m: ElevationMap, res: float) -> np.ndarray:
    """Heights on a grid of `res` cells over the same bounds (block means of the finer map's cells)."""
    x0, x1, y0, y1 = m.bounds
    xs, ys = m.centres()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    v = m.valid
    pts = np.stack([X[v], Y[v], m.depth[v]], 1)
    return -ElevationMap.from_points(pts, res, (x0, x0 + np.ceil((x1 - x0) / res) * res,
                                               y0, y0 + np.ceil((y1 - y0) / res) * res)).depth.astype(np.float64)


def _minima(score: np.ndarray, radius: int, k: int) -> list[tuple[int, int]]:
    finite = np.isfinite(score)
    if not finite.any():
        return []
    s = np.where(finite, score, np.inf)
    is_min = (s == ndimage.minimum_filter(s, size=2 * radius + 1, mode="nearest")) & finite
    ii, jj = np.nonzero(is_min)
    order = np.argsort(s[ii, jj])[:k]
    return [(int(ii[t]), int(jj[t])) for t in order]
