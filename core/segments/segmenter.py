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


def running_mean_excluding_peaks(I: np.ndarray, h_peak: float, win: int, max_iter: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """(I_mean, peak mask) along axis 0 (bins) for every beam; window = bins b-win+1..b (Eq. 1)."""
    I = np.ascontiguousarray(I, dtype=np.float32)
    nonpeak = np.ones(I.shape, np.float32)
    peak = np.zeros(I.shape, bool)
    k = dict(ddepth=-1, ksize=(1, win), anchor=(0, win - 1), normalize=False, borderType=cv2.BORDER_CONSTANT)
    mean = I
    for _ in range(max_iter):
        s = cv2.boxFilter(I * nonpeak, **k)
        c = cv2.boxFilter(nonpeak, **k)
        mean = np.where(c > 0.5, s / np.maximum(c, 1.0), I)
        new = I > mean + h_peak
        if np.array_equal(new, peak):
            break
        peak = new
        nonpeak = (~peak).astype(np.float32)
    return mean, peak


def peak_points(I: np.ndarray, peak: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The brightest bin of every run of peak bins along each beam: (bins, beams)."""
    P = peak.T                         # beams x bins, runs along the last axis
    V = I.T
    start = P & ~np.concatenate([np.zeros((P.shape[0], 1), bool), P[:, :-1]], axis=1)
    run = np.cumsum(start.ravel()).reshape(P.shape) * P
    idx = np.flatnonzero(P.ravel())
    if idx.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    r = run.ravel()[idx]
    v = V.ravel()[idx]
    order = np.lexsort((v, r))
    last = np.r_[r[order][1:] != r[order][:-1], True]
    best = idx[order][last]
    beam, bin_ = np.divmod(best, P.shape[1])
    return bin_, beam


class PeakSegmenter:
    def __init__(self, params: SegmentationParams | None = None):
        self.p = params or SegmentationParams()

    def __call__(self, intensity: np.ndarray) -> list[Segment]:
        p = self.p
        I = intensity.astype(np.float32, copy=False)
        mean, peak = running_mean_excluding_peaks(I, p.h_peak, p.win_sz)
        pb, pm = peak_points(I, peak)
        self.last_mean, self.last_peaks = mean, (pb, pm)
        if pb.size == 0:
            return []
        thr = mean[pb, pm] + p.grow_fraction * p.h_peak
        order = np.argsort(I[pb, pm], kind="stable")          # lowest peak first (section 3.2)
        r = max(p.d_seg // 2, 0)
        D = cv2.dilate(I, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))) if r else I
        h, w = I.shape
        mask = np.zeros((h + 2, w + 2), np.uint8)
        taken = np.zeros((h, w), bool)
        flags = 8 | cv2.FLOODFILL_FIXED_RANGE | cv2.FLOODFILL_MASK_ONLY | (1 << 8)
        segs: list[Segment] = []
        big = float(np.inf)
        for k in order:
            b, m = int(pb[k]), int(pm[k])
            if mask[b + 1, m + 1]:
                continue
            t = float(thr[k])
            seed_val = float(D[b, m])
            _, _, _, rect = cv2.floodFill(D, mask, (m, b), 0, loDiff=max(seed_val - t, 0.0), upDiff=big, flags=flags)
            x, y, ww, hh = rect
            sub = mask[y + 1:y + 1 + hh, x + 1:x + 1 + ww].astype(bool)
            region = sub & ~taken[y:y + hh, x:x + ww] & (I[y:y + hh, x:x + ww] > t)
            n = int(region.sum())
            if n > p.max_seg or (sub.sum() > 8 * p.max_seg):
                # too big: undo so brighter peaks inside can still make their own (smaller) segments
                keep = taken[y:y + hh, x:x + ww]
                mask[y + 1:y + 1 + hh, x + 1:x + 1 + ww] = keep.astype(np.uint8)
                mask[b + 1, m + 1] = 1   # this peak is done
                continue
            taken[y:y + hh, x:x + ww] |= region
            if n >= p.min_seg:
                bb, mm = np.nonzero(region)
                segs.append(Segment((bb + y).astype(np.int32), (mm + x).astype(np.int32), (b, m), t))
        return segs


def label_image(segments: list[Segment], shape: tuple[int, int]) -> np.ndarray:
    """int32 image: segment index + 1, 0 elsewhere (for overlays and evaluation)."""
    out = np.zeros(shape, np.int32)
    for i, s in enumerate(segments):
        out[s.bins, s.beams] = i + 1
    return out
