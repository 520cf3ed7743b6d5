"""The rotation-invariant descriptor of Sec. III-B1: histograms of elevation values on N complementary
circular regions (concentric annuli of equal width) of P bins each, compared region by region with the
Earth Mover's Distance. In 1D with equal bins the EMD is exact in closed form: the L1 distance between
the two cumulative histograms times the bin width (so it is in metres of elevation)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .catalogue import CadModel, model_heights


@dataclass(frozen=True)
class DescriptorParams:
    n_regions: int = 4          # N annuli
    n_bins: int = 16            # P bins (the paper found the count not determinant)
    margin: float = 0.25        # m of elevation below 0 and above the model's top the bins also cover
    min_valid: float = 0.5      # a patch region needs this share of cells with data, else it is not scored


def disk_offsets(radius: float, res: float, n_regions: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(di, dj, region) of the cells of a disk of `radius` around a centre cell; region k covers radii
    [k, k+1) * radius / n_regions."""
    n = int(np.ceil(radius / res))
    di, dj = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    rr = np.hypot(di, dj) * res
    inside = rr <= radius
    region = np.minimum((rr[inside] / radius * n_regions).astype(np.int64), n_regions - 1)
    return di[inside], dj[inside], region


def annulus_kernels(radius: float, res: float, n_regions: int) -> list[np.ndarray]:
    n = int(np.ceil(radius / res))
    di, dj = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    rr = np.hypot(di, dj) * res
    k = np.minimum((rr / radius * n_regions).astype(np.int64), n_regions - 1)
    return [((rr <= radius) & (k == i)).astype(np.float32) for i in range(n_regions)]


def bin_edges(model: CadModel, p: DescriptorParams) -> np.ndarray:
    return np.linspace(-p.margin, model.height + p.margin, p.n_bins + 1)


def cumulative(values: np.ndarray, region: np.ndarray, edges: np.ndarray, n_regions: int,
               min_count: np.ndarray | None = None) -> np.ndarray | None:
    """(N, P) cumulative histograms (each ending at 1) of `values` per region; None when a region holds
    fewer values than min_count[k]."""
    P = edges.size - 1
    b = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, P - 1)
    h = np.bincount(region * P + b, minlength=n_regions * P).reshape(n_regions, P).astype(np.float64)
    n = h.sum(1)
    if min_count is not None and np.any(n < min_count):
        return None
    return np.cumsum(h, 1) / np.maximum(n, 1)[:, None]


def emd_1d(cdf_a: np.ndarray, cdf_b: np.ndarray, bin_width: float) -> np.ndarray:
    """EMD between histograms given as cumulative sums (last axis): exact for 1D equal bins."""
    return np.abs(cdf_a - cdf_b).sum(-1) * bin_width


@dataclass
class ModelDescriptor:
    """What recognition compares patches against: the model's elevation map on the patch disk."""

    model: CadModel
    params: DescriptorParams
    res: float
    r_patch: float
    edges: np.ndarray
    offsets: tuple[np.ndarray, np.ndarray, np.ndarray]
    heights: np.ndarray          # model heights at the disk cells (seabed = 0)
    cdf: np.ndarray              # (N, P)
    median: float                # of the heights: the signed median the patch is aligned to
    flat_score: float            # the score of bare flat seabed: what "not like the model at all" scores

    @classmethod
    def build(cls, model: CadModel, res: float, delta_ne: float, params: DescriptorParams | None = None) -> "ModelDescriptor":
        p = params or DescriptorParams()
        r_patch = model.r_model + np.sqrt(2) / 2 * delta_ne          # Sec. III-B2
        off = disk_offsets(r_patch, res, p.n_regions)
        grid = model_heights(model, res, r_patch)
        c = grid.shape[0] // 2
        hv = grid[c + off[0], c + off[1]]
        edges = bin_edges(model, p)
        cdf = cumulative(hv, off[2], edges, p.n_regions)
        d = cls(model, p, res, r_patch, edges, off, hv, cdf, float(np.median(hv)), np.nan)
        d.flat_score = d.score_values(np.zeros_like(hv), np.ones(hv.shape, bool))   # aligned like any patch
        return d

    @property
    def bin_width(self) -> float:
        return float(self.edges[1] - self.edges[0])

    def region_counts(self) -> np.ndarray:
        return np.bincount(self.offsets[2], minlength=self.params.n_regions)

    def score_values(self, h: np.ndarray, valid: np.ndarray, bound: float = np.inf) -> float:
        """The paper's score of one patch (heights h at the disk cells, NaN where no data): aligned by
        signed medians, EMD per region, Euclidean norm. Early abort: regions are summed in order and the
        patch is dropped (inf) as soon as the partial sum passes `bound` (the best score so far)."""
        p = self.params
        region = self.offsets[2]
        need = p.min_valid * self.region_counts()
        if valid.sum() < need.sum():
            return np.inf
        hv, rv = h[valid], region[valid]
        hv = hv - np.median(hv) + self.median
        cdf = cumulative(hv, rv, self.edges, p.n_regions, need)
        if cdf is None:
            return np.inf
        b2, acc, w = bound * bound, 0.0, self.bin_width
        for k in range(p.n_regions):
            acc += float(emd_1d(cdf[k], self.cdf[k], w)) ** 2
            if acc > b2:
                return np.inf
        return float(np.sqrt(acc))
