"""Eq. 1-2 solved sparsely (core/segments/peaks.py) against the paper's literal per-bin loop, and the
outline of a segment grown across gaps."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sonardesk.core.segments.features import describe, describe_all
from sonardesk.core.segments.outline import outline
from sonardesk.core.segments.peaks import PeakField, intervals_to_index
from sonardesk.core.segments.segmenter import PeakSegmenter, Segment
from sonardesk.core.segments.params import SegmentationParams
from sonardesk.core.sonar import PolarFrame


def literal_eq_1_2(I: np.ndarray, h: float, win: int):
    """Per beam, bin by bin: mean of the previous win bins that are not peaks; a peak is above it by h."""
    n, w = I.shape
    mean = np.full(I.shape, np.nan)
    peak = np.zeros(I.shape, bool)
    for m in range(w):
        for b in range(n):
            prev = [I[j, m] for j in range(max(0, b - win), b) if not peak[j, m]]
            if prev:
                mean[b, m] = np.mean(prev)
                peak[b, m] = I[b, m] > mean[b, m] + h
    return mean, peak


@st.composite
def sonar_columns(draw):
    n = draw(st.integers(2, 120))
    w = draw(st.integers(1, 4))
    base = draw(arrays(np.uint16, (n, w), elements=st.integers(0, 300)))
    for _ in range(draw(st.integers(0, 5))):            # strong returns of a few bins
        b, m, ln = draw(st.integers(0, n - 1)), draw(st.integers(0, w - 1)), draw(st.integers(1, 15))
        base[b:b + ln, m] += np.uint16(draw(st.integers(200, 3000)))
    if draw(st.booleans()):                             # float frames (after the insonification gain), any sign
        base = base.astype(np.float32) * np.float32(draw(st.floats(0.5, 2.0))) - np.float32(draw(st.integers(0, 100)))
    return base, float(draw(st.integers(20, 500))), draw(st.integers(1, 40))


@settings(max_examples=150, deadline=None)
@given(sonar_columns())
def test_sparse_solution_equals_the_literal_recursion(case):
    I, h, win = case
    ref_mean, ref_peak = literal_eq_1_2(I.astype(np.float64), h, win)
    f = PeakField(np.ascontiguousarray(I.T), h, win)
    got_peak, got_mean = f.peak_mask().T, f.mean_image().T
    # window sums are float32 (relative error ~1e-7): a bin within a hair of I_mean + h may go either way,
    # and the recursion differs from there on; compare each beam up to its first such tie
    eps = 1e-5 * (float(np.abs(I).max()) + 1.0) * win
    tie = np.abs(I - (ref_mean + h)) < eps
    for m in range(I.shape[1]):
        end = int(np.argmax(tie[:, m])) if tie[:, m].any() else I.shape[0]
        assert np.array_equal(got_peak[:end, m], ref_peak[:end, m])
        assert np.array_equal(np.isnan(got_mean[:end, m]), np.isnan(ref_mean[:end, m]))
        ok = ~np.isnan(ref_mean[:end, m])
        np.testing.assert_allclose(got_mean[:end, m][ok], ref_mean[:end, m][ok], rtol=1e-5, atol=eps)


def test_a_chain_of_peaks_needs_several_rounds_and_gets_them():
    """Leaving one return out of the mean turns the next, weaker one into a peak, and so on."""
    I = np.full((300, 1), 100, np.uint16)
    I[50:70, 0] = 1000          # a long strong return raises the plain running mean behind it
    I[75:78, 0] = 250           # a peak only once the strong return is left out
    I[80, 0] = 210              # a peak only once the one before it is left out
    I[83, 0] = 206
    I[86, 0] = 204
    I[60, 0], I[76, 0] = 1100, 260   # the brightest bin of each run represents it
    ref_mean, ref_peak = literal_eq_1_2(I.astype(np.float64), 100.0, 50)
    f = PeakField(np.ascontiguousarray(I.T), 100.0, 50)
    assert np.array_equal(f.peak_mask().T, ref_peak) and ref_peak[86, 0] and f.rounds >= 4
    assert f.peak_points().tolist() == [60, 76, 80, 83, 86]


@given(st.lists(st.tuples(st.integers(0, 200), st.integers(0, 30)), max_size=30))
def test_intervals_to_index_is_the_union(pairs):
    pairs.sort()
    starts = np.array([a for a, _ in pairs], np.int64)
    ends = np.array([a + ln for a, ln in pairs], np.int64)
    want = sorted({i for a, ln in pairs for i in range(a, a + ln)})
    assert intervals_to_index(starts, ends).tolist() == want


def _frame(n=200, w=120):
    return PolarFrame(np.zeros((n, w), np.uint16), np.linspace(-0.6, 0.6, w), np.linspace(2, 2 + 0.02 * (n - 1), n), 0)


def test_outline_closes_the_gaps_the_segment_was_grown_across():
    mask = np.zeros((20, 30), bool)
    mask[5:15, 2:12] = True
    mask[5:15, 14:24] = True                  # a 2-px gap (D_seg = 4 bridges it)
    c = outline(mask, 2)
    assert c[:, 1].min() == 2 and c[:, 1].max() == 23          # one outline around both halves
    assert outline(mask, 0)[:, 1].max() - outline(mask, 0)[:, 1].min() == 9   # without bridging: one half
    f = _frame()
    f.intensity[50:60, 40:50] = 1000
    f.intensity[50:60, 52:62] = 1000
    segs = PeakSegmenter(SegmentationParams(h_peak=500, win_sz=30, d_seg=4, min_seg=20, max_seg=5000))(f.intensity)
    assert len(segs) == 1 and segs[0].n_px == 200 and segs[0].bridge == 2
    d = describe(f, segs[0])
    whole = Segment(*[a.ravel().astype(np.int32) for a in np.meshgrid(np.arange(50, 60), np.arange(40, 62), indexing="ij")],
                    (55, 45), 0.0)
    assert abs(d["hull_area"] - describe(f, whole)["hull_area"]) / d["hull_area"] < 0.05


def test_describe_all_matches_one_by_one():
    f = _frame()
    rng = np.random.default_rng(3)
    f.intensity[:] = rng.integers(0, 200, f.intensity.shape)
    for b, m in [(60, 20), (100, 60), (150, 100)]:
        f.intensity[b:b + 8, m:m + 6] = rng.integers(1500, 3000, (8, 6))
    segs = PeakSegmenter(SegmentationParams(h_peak=800, win_sz=30, d_seg=4, min_seg=10, max_seg=5000, grow_fraction=0.5))(f.intensity)
    assert len(segs) == 3
    batch = describe_all(f, segs)
    for s, d in zip(segs, batch):
        one = describe(f, s)
        assert one.keys() == d.keys() and all(np.isclose(one[k], d[k]) for k in d)
    assert describe_all(f, []) == []
