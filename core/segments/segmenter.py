"""Intensity-peak segmentation (section 3.2 of the segmentation paper), vectorised.

Per beam, I_mean(b) is the mean of the previous win_sz bins that are not inside a peak (Eq. 1) and
I_peak = I_mean + h_peak (Eq. 2); a run of bins above I_peak is a peak, represented by its brightest
bin. peaks.py solves that recursion exactly (sparse, a few ms per frame).

Segments grow from the peaks, lowest peak first: 8-connected pixels brighter than I_mean at the peak,
bridging dim gaps narrower than D_seg (the distance criterion). The fill runs in OpenCV (floodFill on
the image dilated by D_seg/2, so pixels within D_seg of the segment are visited; only the bright ones
join the segment); pixels taken by one segment are not taken again.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

from .outline import bridge_kernel
from .params import SegmentationParams
from .peaks import PeakField


@dataclass
class Segment:
    bins: np.ndarray          # (N,) int32 rows of the polar frame
    beams: np.ndarray         # (N,) int32 columns
    peak: tuple[int, int]     # (bin, beam) of the seed peak
    threshold: float          # I_mean at the peak
    bridge: int = 0           # D_seg // 2: the gaps it was grown across (outline.py closes them)

    @property
    def n_px(self) -> int:
        return int(self.bins.size)

    @cached_property
    def bbox(self) -> tuple[int, int, int, int]:
        """(bin0, bin1, beam0, beam1), end-exclusive. Kept once computed: description, naming and
        drawing each ask for it, and a segment's pixels do not change after it is grown."""
        return int(self.bins.min()), int(self.bins.max()) + 1, int(self.beams.min()), int(self.beams.max()) + 1

    def mask_patch(self) -> np.ndarray:
        b0, b1, m0, m1 = self.bbox
        m = np.zeros((b1 - b0, m1 - m0), bool)
        m[self.bins - b0, self.beams - m0] = True
        return m

    def contains(self, bin_: int, beam: int) -> bool:
        return bool(np.any((self.bins == bin_) & (self.beams == beam)))


def running_mean_excluding_peaks(I: np.ndarray, h_peak: float, win: int) -> tuple[np.ndarray, np.ndarray]:
    """(I_mean, peak mask), bins x beams, for every beam (Eq. 1-2; window = bins b-win..b-1; nan at bin 0)."""
    field = PeakField(cv2.transpose(np.ascontiguousarray(I)), h_peak, win)
    return field.mean_image().T, field.peak_mask().T


class PeakSegmenter:
    """Section 3.2 on one polar frame (bins x beams). Works beam-major internally (see peaks.py)."""

    def __init__(self, params: SegmentationParams | None = None, start_window: int = 16):
        self.p = params or SegmentationParams()
        self.start_window = start_window

    def __call__(self, intensity: np.ndarray) -> list[Segment]:
        p = self.p
        field = PeakField(cv2.transpose(np.ascontiguousarray(intensity)), p.h_peak, p.win_sz)
        A = field.A                                           # beams x bins
        pts = field.peak_points()
        self.last_field = field
        if pts.size == 0:
            return []
        thr = field.mean_at(pts) + p.grow_fraction * p.h_peak
        pm, pb = np.divmod(pts, field.n)
        order = np.argsort(A.ravel()[pts], kind="stable")     # lowest peak first (section 3.2)
        order = order[~np.isnan(thr[order])]                  # no mean at bin 0: not a seed
        seeds = pts[order]
        r = max(p.d_seg // 2, 0)
        kernel = bridge_kernel(r)
        taken = np.zeros(A.shape, bool)
        flat_taken = taken.ravel()
        segs: list[Segment] = []
        i = 0
        while i < seeds.size:
            # the next seed not inside an earlier segment; a leaked seed (region None) is simply passed
            free = np.flatnonzero(~flat_taken[seeds[i:]])
            if free.size == 0:
                break
            i += int(free[0])
            k = order[i]
            i += 1
            m, b, t = int(pm[k]), int(pb[k]), float(thr[k])
            region, (y, x) = self._grow(A, taken, m, b, t, kernel)
            if region is None:                 # leaked past MaxSegSize: discard, brighter peaks may still seed
                continue
            hh, ww = region.shape
            taken[y:y + hh, x:x + ww] |= region
            mm, bb = np.nonzero(region)
            if mm.size >= p.min_seg:
                segs.append(Segment((bb + x).astype(np.int32), (mm + y).astype(np.int32), (b, m), t, r))
        return segs

    def _grow(self, A, taken, m, b, t, kernel):
        """8-connected pixels above t reachable from (m, b) across gaps narrower than D_seg, in a window
        that widens on each side the fill touches. (None, _) if larger than MaxSegSize."""
        h, w = A.shape
        s = self.start_window
        y0, y1, x0, x1 = max(m - s, 0), min(m + s + 1, h), max(b - s, 0), min(b + s + 1, w)
        while True:
            free = ~taken[y0:y1, x0:x1]
            bright = (A[y0:y1, x0:x1] > t) & free
            reach = bright.view(np.uint8)
            if kernel is not None:
                reach = cv2.dilate(reach, kernel)
                reach &= free.view(np.uint8)
            mask = np.zeros((y1 - y0 + 2, x1 - x0 + 2), np.uint8)
            cv2.floodFill(reach, mask, (b - x0, m - y0), 2, 0, 0, 8 | cv2.FLOODFILL_MASK_ONLY | (1 << 8))
            filled = mask[1:-1, 1:-1].view(bool)
            region = filled & bright
            if np.count_nonzero(region) > self.p.max_seg:
                return None, (y0, x0)
            grow_y, grow_x = max(y1 - y0, 2 * s), max(x1 - x0, 2 * s)
            n0 = max(y0 - grow_y, 0) if y0 > 0 and filled[0].any() else y0
            n1 = min(y1 + grow_y, h) if y1 < h and filled[-1].any() else y1
            n2 = max(x0 - grow_x, 0) if x0 > 0 and filled[:, 0].any() else x0
            n3 = min(x1 + grow_x, w) if x1 < w and filled[:, -1].any() else x1
            if (n0, n1, n2, n3) == (y0, y1, x0, x1):
                return region, (y0, x0)
            y0, y1, x0, x1 = n0, n1, n2, n3


def label_image(segments: list[Segment], shape: tuple[int, int]) -> np.ndarray:
    """int32 image: segment index + 1, 0 elsewhere (for overlays and evaluation)."""
    out = np.zeros(shape, np.int32)
    for i, s in enumerate(segments):
        out[s.bins, s.beams] = i + 1
    return out
