"""Intensity-peak segmentation (section 3.2 of the segmentation paper), vectorised.

Per beam, I_mean(b) is the mean of the previous win_sz bins that are not inside a peak (Eq. 1) and
I_peak = I_mean + h_peak (Eq. 2); a run of bins above I_peak is a peak, represented by its brightest
bin. The 'excluding peak bins' rule makes Eq. 1 recursive; we compute it as the fixed point of
(mean -> peaks -> mean without those peaks), iterated until the peak set stops changing (2-4 passes
over the whole frame instead of a Python loop over bins).

Segments grow from the peaks, lowest peak first: 8-connected pixels brighter than I_mean at the peak,
bridging dim gaps narrower than D_seg (the distance criterion). The fill runs in OpenCV (floodFill on
the image dilated by D_seg/2, so pixels within D_seg of the segment are visited; only the bright ones
join the segment); pixels taken by one segment are not taken again.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .params import SegmentationParams


@dataclass
class Segment:
    bins: np.ndarray          # (N,) int32 rows of the polar frame
    beams: np.ndarray         # (N,) int32 columns
    peak: tuple[int, int]     # (bin, beam) of the seed peak
    threshold: float          # I_mean at the peak

    @property
    def n_px(self) -> int:
        return int(self.bins.size)

    @property
    def bbox(self) -> tuple[int, int, int, int]:
        """(bin0, bin1, beam0, beam1), end-exclusive."""
        return int(self.bins.min()), int(self.bins.max()) + 1, int(self.beams.min()), int(self.beams.max()) + 1

    def mask_patch(self) -> np.ndarray:
        b0, b1, m0, m1 = self.bbox
        m = np.zeros((b1 - b0, m1 - m0), bool)
        m[self.bins - b0, self.beams - m0] = True
        return m

    def contains(self, bin_: int, beam: int) -> bool:
        return bool(np.any((self.bins == bin_) & (self.beams == beam)))


def _mean_excluding_peaks_beam_major(A: np.ndarray, h_peak: float, win: int, max_iter: int = 6):
    """A: beams x bins (contiguous). Only beams that hold peaks are iterated after the first pass."""
    n = A.shape[1]
    k = dict(ddepth=-1, ksize=(win, 1), anchor=(win - 1, 0), normalize=False, borderType=cv2.BORDER_CONSTANT)
    count = np.minimum(np.arange(1, n + 1), win).astype(np.float32)
    mean = cv2.boxFilter(A, **k) / count
    peak = A > mean + h_peak
    rows = np.flatnonzero(peak.any(1))
    for _ in range(max_iter - 1):
        if rows.size == 0:
            break
        sub = A[rows]
        keep = (~peak[rows]).astype(np.float32)
        s = cv2.boxFilter(sub * keep, **k)
        c = cv2.boxFilter(keep, **k)
        m = np.where(c > 0.5, s / np.maximum(c, 1.0), sub)
        new = sub > m + h_peak
        changed = (new != peak[rows]).any(1)
        mean[rows] = m
        peak[rows] = new
        rows = rows[changed]
    return mean, peak


def running_mean_excluding_peaks(I: np.ndarray, h_peak: float, win: int, max_iter: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """(I_mean, peak mask) along axis 0 (bins) for every beam; window = bins b-win+1..b (Eq. 1)."""
    A = np.ascontiguousarray(np.asarray(I, np.float32).T)
    mean, peak = _mean_excluding_peaks_beam_major(A, h_peak, win, max_iter)
    return mean.T, peak.T


def peak_points(I: np.ndarray, peak: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The brightest bin of every run of peak bins along each beam: (bins, beams)."""
    return _peak_points_beam_major(np.ascontiguousarray(I.T), np.ascontiguousarray(peak.T))


def _peak_points_beam_major(V: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    idx = np.flatnonzero(P.ravel())             # peak pixels only (few): runs are consecutive indices
    if idx.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    n = P.shape[1]
    brk = np.r_[True, (np.diff(idx) != 1) | (idx[1:] % n == 0)]
    r = np.cumsum(brk)
    v = V.ravel()[idx]
    order = np.lexsort((v, r))
    last = np.r_[r[order][1:] != r[order][:-1], True]
    best = idx[order][last]
    row, bin_ = np.divmod(best, n)
    return bin_, row


class PeakSegmenter:
    def __init__(self, params: SegmentationParams | None = None):
        self.p = params or SegmentationParams()

    def __call__(self, intensity: np.ndarray) -> list[Segment]:
        p = self.p
        I = intensity.astype(np.float32, copy=False)
        A = np.ascontiguousarray(I.T)                          # beams x bins: runs along the last axis
        meanT, peakT = _mean_excluding_peaks_beam_major(A, p.h_peak, p.win_sz)
        pb, pm = _peak_points_beam_major(A, peakT)
        self.last_mean, self.last_peaks = meanT.T, (pb, pm)
        if pb.size == 0:
            return []
        thr = meanT[pm, pb] + p.grow_fraction * p.h_peak
        order = np.argsort(I[pb, pm], kind="stable")          # lowest peak first (section 3.2)
        r = max(p.d_seg // 2, 0)
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)) if r else None
        h, w = I.shape
        taken = np.zeros((h, w), bool)
        done = np.zeros((h, w), bool)      # peaks inside a segment (or a discarded leak) are not seeds again
        segs: list[Segment] = []
        for k in order:
            b, m = int(pb[k]), int(pm[k])
            if taken[b, m] or done[b, m]:
                continue
            region, (y, x) = self._grow(I, taken, b, m, float(thr[k]), kernel)
            if region is None:                 # leaked past MaxSegSize: discard, brighter peaks may still seed
                done[b, m] = True
                continue
            n = int(region.sum())
            hh, ww = region.shape
            taken[y:y + hh, x:x + ww] |= region
            if n >= p.min_seg:
                bb, mm = np.nonzero(region)
                segs.append(Segment((bb + y).astype(np.int32), (mm + x).astype(np.int32), (b, m), float(thr[k])))
        return segs

    def _grow(self, I, taken, b, m, t, kernel, start: int = 48):
        """8-connected pixels above t reachable from (b, m) across gaps narrower than D_seg, in a window
        that doubles until the segment does not touch its border. (None, _) if larger than MaxSegSize."""
        h, w = I.shape
        half = start
        while True:
            y0, y1 = max(b - half, 0), min(b + half + 1, h)
            x0, x1 = max(m - half, 0), min(m + half + 1, w)
            bright = (I[y0:y1, x0:x1] > t) & ~taken[y0:y1, x0:x1]
            reach = cv2.dilate(bright.astype(np.uint8), kernel) if kernel is not None else bright.astype(np.uint8)
            reach[taken[y0:y1, x0:x1]] = 0
            mask = np.zeros((y1 - y0 + 2, x1 - x0 + 2), np.uint8)
            cv2.floodFill(reach, mask, (m - x0, b - y0), 2, 0, 0, 8 | cv2.FLOODFILL_MASK_ONLY | (1 << 8))
            filled = mask[1:-1, 1:-1].astype(bool)
            region = filled & bright
            if region.sum() > self.p.max_seg:
                return None, (y0, x0)
            edge = filled[0].any() and y0 > 0 or filled[-1].any() and y1 < h or filled[:, 0].any() and x0 > 0 \
                or filled[:, -1].any() and x1 < w
            if not edge:
                return region, (y0, x0)
            half *= 2


def label_image(segments: list[Segment], shape: tuple[int, int]) -> np.ndarray:
    """int32 image: segment index + 1, 0 elsewhere (for overlays and evaluation)."""
    out = np.zeros(shape, np.int32)
    for i, s in enumerate(segments):
        out[s.bins, s.beams] = i + 1
    return out
