"""Eq. 1-2 of the segmentation paper, exactly and fast: the running mean that leaves out peak bins.

Per beam, I_mean(b) is the mean of I over the previous win_sz bins [b - win_sz, b - 1] that are not
peaks, and bin b is a peak when I(b) > I_mean(b) + h_peak. The rule is causal (a bin depends only on
bins before it), so it has one solution; a per-bin loop in Python would take seconds per frame.

Peaks are rare (0.1-1 % of the bins of a sonar frame), so:
1. one box filter gives the plain running mean of the whole frame, and the peaks under it;
2. only the bins that have a peak among their previous win_sz bins ("affected") can differ, and of those
   only the ones brighter than the frame's minimum + h_peak can be peaks; they are evaluated from sums
   over the sparse peak set, with a difference array over them;
3. step 2 repeats only where the peak set changed in the last round (Jacobi iteration on a causal
   system ends at the exact solution after as many rounds as the longest chain of peaks that change
   each other's means; 3-6 on real and simulated frames).

Everything runs beam-major (beams x bins, one contiguous row per beam) so that each beam's bins are
consecutive flat indices ("keys" = beam * n_bins + bin).
"""

from __future__ import annotations

import cv2
import numpy as np

_BOX_DTYPES = (np.uint8, np.uint16, np.int16, np.float32, np.float64)


def intervals_to_index(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """The union of half-open intervals [start, end) (starts sorted ascending) as a sorted index array."""
    if starts.size == 0:
        return np.zeros(0, np.int64)
    run_end = np.maximum.accumulate(ends)
    new = np.r_[True, starts[1:] >= run_end[:-1]]
    s = starts[new]
    e = np.maximum.reduceat(ends, np.flatnonzero(new))
    lens = np.maximum(e - s, 0)
    offsets = np.repeat(s - np.r_[0, np.cumsum(lens)[:-1]], lens)
    return np.arange(int(lens.sum()), dtype=np.int64) + offsets


def _member(a: np.ndarray, sorted_b: np.ndarray) -> np.ndarray:
    """a in sorted_b, elementwise."""
    if sorted_b.size == 0:
        return np.zeros(a.size, bool)
    i = np.searchsorted(sorted_b, a)
    i[i == sorted_b.size] = 0
    return sorted_b[i] == a


class PeakField:
    """Peak bins and I_mean of one beam-major frame A (beams x bins)."""

    def __init__(self, A: np.ndarray, h_peak: float, win: int, max_rounds: int = 200):
        if A.dtype.type not in _BOX_DTYPES:
            A = A.astype(np.float32)
        self.A = np.ascontiguousarray(A)
        self.h = float(h_peak)
        self.win = max(int(win), 1)
        self.n_beams, self.n = self.A.shape
        self._flatA = self.A.ravel()
        self._floor = 0.0 if self.A.dtype.kind == "u" else float(self.A.min())
        M = cv2.boxFilter(self.A, cv2.CV_32F, (self.win, 1), anchor=(self.win - 1, 0), normalize=True,
                          borderType=cv2.BORDER_CONSTANT)
        k = min(self.win - 1, self.n)
        if k:
            M[:, :k] *= (self.win / np.arange(1, k + 1, dtype=np.float32))[None, :]
        self.plain_mean = M             # mean over [b - win + 1, b] with nothing left out
        self._flatM = M.ravel()
        peak = np.zeros(self.A.shape, bool)
        np.greater(self.A[:, 1:], M[:, :-1] + np.float32(self.h), out=peak[:, 1:])
        keys = np.flatnonzero(peak).astype(np.int64)
        prev = np.zeros(0, np.int64)
        self.rounds = 0
        while self.rounds < max_rounds:
            changed = np.setxor1d(keys, prev, assume_unique=True)
            if changed.size == 0:
                break
            E = self.affected(changed)
            # any mean is >= the frame's minimum, so a bin below floor + h is no peak whatever is left out
            cand = E[self._flatA[E] > self._floor + self.h]
            is_peak = self._flatA[cand] > self.mean_at(cand, keys) + self.h    # nan (empty window) -> False
            prev, keys = keys, np.sort(np.concatenate([keys[~_member(keys, E)], cand[is_peak]]))
            self.rounds += 1
        self.keys = keys

    def affected(self, keys: np.ndarray) -> np.ndarray:
        """Bins with one of `keys` among their previous win bins: (k, k + win] within k's beam."""
        beam_end = (keys // self.n + 1) * self.n
        return intervals_to_index(keys + 1, np.minimum(keys + self.win + 1, beam_end))

    def mean_at(self, Q: np.ndarray, keys: np.ndarray | None = None) -> np.ndarray:
        """I_mean at the sorted flat indices Q given the peak set `keys` (default: the solution); nan at bin 0."""
        keys = self.keys if keys is None else keys
        b = Q % self.n
        vals = self._flatA[keys].astype(np.float64)
        ps = np.searchsorted(Q, keys + 1)
        pt = np.searchsorted(Q, np.minimum(keys + self.win + 1, (keys // self.n + 1) * self.n))
        L = Q.size + 1
        s_peak = np.cumsum(np.bincount(ps, vals, L) - np.bincount(pt, vals, L))[:-1]
        c_peak = np.cumsum(np.bincount(ps, None, L) - np.bincount(pt, None, L))[:-1]
        cnt = np.minimum(self.win, b)
        s = self._flatM[np.maximum(Q - 1, 0)].astype(np.float64) * cnt        # sum over [b - win, b - 1]
        c = cnt - c_peak
        out = np.full(Q.size, np.nan)
        ok = c > 0.5
        out[ok] = (s[ok] - s_peak[ok]) / c[ok]
        return out

    def peak_mask(self) -> np.ndarray:
        m = np.zeros(self.A.shape, bool)
        m.ravel()[self.keys] = True
        return m

    def mean_image(self) -> np.ndarray:
        """I_mean for every bin (beam-major, float64; nan at bin 0 where the window is empty)."""
        out = np.empty(self.A.shape, np.float64)
        out[:, 1:] = self.plain_mean[:, :-1]
        out[:, 0] = np.nan
        E = self.affected(self.keys)
        out.ravel()[E] = self.mean_at(E)
        return out

    def peak_points(self) -> np.ndarray:
        """Flat indices of the brightest bin of every run of consecutive peak bins along a beam."""
        k = self.keys
        if k.size == 0:
            return k
        brk = np.r_[True, (np.diff(k) != 1) | (k[1:] % self.n == 0)]
        run = np.cumsum(brk)
        order = np.lexsort((self._flatA[k], run))
        last = np.r_[run[order][1:] != run[order][:-1], True]
        return np.sort(k[order][last])
