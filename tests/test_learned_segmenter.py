"""The learned segmenter (core/segments/learned.py): it learns objects from masks on synthetic polar frames
and is scored on frames it never saw; components are exact; the file is safetensors and a damaged one is
one line; on real watertank frames it becomes the session's segmenter for extraction, the live
classifier and the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sonardesk.core.errors import InputError
from sonardesk.core.segments.learned import LearnedSegmenter, SegmenterConfig, components, floor_ratio
from sonardesk.core.segments.recall import object_scores

from conftest import watertank_slice

TINY = SegmenterConfig(width=4, epochs=2, steps_per_epoch=2, batch=4, crop_bins=64, eval_every=1)


def _scene(rng, n_bins: int = 96, n_beams: int = 48):
    """Speckled floor with 2 objects: a bright blob and, beside it, a dim bar the rule would need low h for;
    the mask marks both. Bright speckle spots (not objects) are sprinkled as false seeds."""
    img = rng.gamma(2.0, 30 / 2.0, size=(n_bins, n_beams)).astype(np.float32)
    mask = np.zeros((n_bins, n_beams), np.int16)
    yy, xx = np.ogrid[:n_bins, :n_beams]
    b, m = int(rng.integers(15, n_bins - 15)), int(rng.integers(8, n_beams // 2 - 6))
    blob = (yy - b) ** 2 + (xx - m) ** 2 <= 20
    img[blob] *= 6
    mask[blob] = 1
    b2, m2 = int(rng.integers(15, n_bins - 15)), int(rng.integers(n_beams // 2 + 8, n_beams - 8))
    bar = (np.abs(yy - b2) <= 1) & (np.abs(xx - m2) <= 6)
    img[bar] *= 3
    mask[bar] = 2
    for _ in range(6):
        img[rng.integers(n_bins), rng.integers(n_beams)] *= 8
    return img, mask


def test_it_learns_objects_from_masks_and_finds_them_in_frames_it_never_saw(tmp_path):
    rng = np.random.default_rng(0)
    train = [_scene(rng) for _ in range(24)]
    test = [_scene(rng) for _ in range(8)]
    cfg = SegmenterConfig(width=8, epochs=25, steps_per_epoch=8, batch=8, crop_bins=64, eval_every=5, seed=1)
    seg = LearnedSegmenter.train([i for i, _ in train], [m for _, m in train], config=cfg)
    s = object_scores([(seg(i), m) for i, m in test])
    assert s["recall"] >= 0.85 and s["precision"] >= 0.7, s
    assert seg.trained_on["val_frames"] and seg.trained_on["train_frames"][1] < seg.trained_on["val_frames"][0]
    # the file: safetensors, the same probabilities after a round trip; a damaged one is one line naming it
    f = tmp_path / "seg.safetensors"
    seg.save(f)
    back = LearnedSegmenter.load(f)
    assert np.allclose(back.probability(test[0][0]), seg.probability(test[0][0]), atol=1e-6)
    assert (back.threshold, back.min_px) == (seg.threshold, seg.min_px)
    assert back.config.range_step == seg.config.range_step == 3 and back.probability(test[0][0]).shape == test[0][0].shape
    # a file from before range_step (its network saw every bin) reads as range_step 1
    from safetensors.torch import load, save
    from sonardesk.core.io.safetensors_meta import header_metadata
    meta = header_metadata(f.read_bytes())
    old = json.loads(meta["config"])
    old.pop("range_step")
    old_file = tmp_path / "old.safetensors"
    old_file.write_bytes(save(load(f.read_bytes()), metadata={**meta, "config": json.dumps(old)}))
    assert LearnedSegmenter.load(old_file).config.range_step == 1
    f.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json}" + b"\0" * 40)
    with pytest.raises(InputError, match=str(f)) as e:
        LearnedSegmenter.load(f)
    assert "\n" not in str(e.value)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.1, 0.9), st.integers(1, 30))
def test_components_are_the_connected_regions_above_threshold(seed, thr, min_px):
    rng = np.random.default_rng(seed)
    p = rng.random((40, 24)).astype(np.float32)
    segs = components(p, thr, min_px)
    seen = np.zeros(p.shape, int)
    for g in segs:
        assert g.n_px >= min_px and np.all(p[g.bins, g.beams] > thr)
        assert p[g.peak] == p[g.bins, g.beams].max()
        seen[g.bins, g.beams] += 1
    assert seen.max(initial=0) <= 1                       # no pixel in two segments
    from scipy import ndimage                             # another labelling: the same regions, each one's
    lab, n = ndimage.label(p > thr, np.ones((3, 3)))      # pixels in raster order
    want = [np.nonzero(lab == k) for k in range(1, n + 1)]
    want = [w for w in want if w[0].size >= min_px]
    assert len(segs) == len(want)
    for g, (b, m) in zip(sorted(segs, key=lambda g: (g.bins[0], g.beams[0])), want):
        assert np.array_equal(g.bins, b) and np.array_equal(g.beams, m) and g.bins.dtype == np.int32


def test_the_threshold_search_keeps_whole_objects_when_the_targets_allow_it():
    """Forty 225 px objects and one of 30 px: the deepest point inside the targets keeps the small one
    (20 px); the size rule takes the largest size still safely inside them (160 px, recall 40/41), and
    falls back to the deepest point when dropping small objects would cost too much recall."""
    from sonardesk.core.segments.learned import choose_threshold

    def frames(n_big):
        probs, masks = [], []
        for k in range(n_big + 1):
            p, m = np.zeros((60, 40), np.float32), np.zeros((60, 40), np.uint8)
            sl = (slice(20, 35), slice(10, 25)) if k < n_big else (slice(20, 25), slice(10, 16))
            p[sl], m[sl] = 0.99, 1
            probs.append(p), masks.append(m)
        return probs, masks

    probs, masks = frames(40)
    assert choose_threshold(probs, masks, 0.9, 0.7)[1] == 20                 # the default: the deepest point
    thr, mp, s = choose_threshold(probs, masks, 0.9, 0.7, rule="largest-size")
    assert mp == 160 and s["recall"] == round(40 / 41, 4) and s["precision"] == 1.0
    probs, masks = frames(12)                 # 12/13 = 0.923: less than half the margin of keeping it
    assert choose_threshold(probs, masks, 0.9, 0.7, rule="largest-size")[1] == 20
    with pytest.raises(InputError, match="size rule"):
        choose_threshold(probs, masks, 0.9, 0.7, rule="biggest")


def test_floor_ratio_cancels_gain():
    rng = np.random.default_rng(2)
    img, _ = _scene(rng)
    assert np.allclose(floor_ratio(img), floor_ratio(img * 7.5), atol=1e-5)


def test_bad_training_input_is_one_line():
    img = np.ones((64, 32), np.float32)
    with pytest.raises(InputError, match="at least 2 frames"):
        LearnedSegmenter.train([img], [np.zeros((64, 32))], config=TINY)
    with pytest.raises(InputError, match="does not match"):
        LearnedSegmenter.train([img, img], [np.zeros((64, 32)), np.zeros((60, 32))], config=TINY)


def test_real_watertank_session_uses_the_learned_segmenter_everywhere(tmp_path, capsys):
    from sonardesk.app.cli import main
    from sonardesk.core.io import import_folder
    from sonardesk.core.segments.learned import KIND
    from sonardesk.core.segments.live import LiveClassifier
    from sonardesk.core.segments.pipeline import extract, segment_frame
    from sonardesk.core.segments.segmenters import choose, chosen, segmenter_for_session
    from sonardesk.core.segments.segmenter import PeakSegmenter
    from sonardesk.core.session import Session
    src = watertank_slice(tmp_path, 12, start=200, step=20)
    path = tmp_path / "wt.sonardesk"
    import_folder(src, path)
    out = tmp_path / "seg.safetensors"
    assert main(["segments", "train-segmenter", str(path), "--epochs", "2", "--width", "4", "--range-step", "2",
                 "--out", str(out), "--use"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["in_use"] and out.stat().st_size > 1000
    assert LearnedSegmenter.load(out).config.range_step == 2
    assert info["trained_on"]["n_train"] + info["trained_on"]["n_val"] == 12
    with Session.open(path) as s:
        assert chosen(s) == {"kind": "learned", "model_id": info["model_id"]}
        seg = segmenter_for_session(s)
        assert isinstance(seg, LearnedSegmenter)
        segs, feats = segment_frame(s, 3)
        assert [g.threshold for g in segs] == [seg.threshold] * len(segs) and len(feats) == len(segs)
        assert isinstance(LiveClassifier(s, model=None).segmenter, LearnedSegmenter)
        assert extract(s, [0, 1])["segmenter"] == f"learned segmenter {info['model_id']}"
        choose(s, "peak")
        assert isinstance(segmenter_for_session(s), PeakSegmenter)
        with pytest.raises(InputError, match="no learned segmenter with id 999"):
            choose(s, "learned", 999)
        n_before = len(s.models(KIND))
    # a segmenter file from elsewhere: stored in the session and used
    assert main(["segments", "segmenter", str(path), "--file", str(out)]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["segmenter"].startswith("learned segmenter") and len(shown["stored"]) == n_before + 1
    assert main(["segments", "evaluate-segmenter", str(path), "--epochs", "2", "--width", "4", "--held-out", "0.34"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["train_frames"][1] < ev["test_frames"][0]
    for k in ("peak_rule", "learned"):
        assert 0 <= ev[k]["object_recall"] <= 1 and 0 <= ev[k]["segment_precision"] <= 1
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"junk")
    assert main(["segments", "segmenter", str(path), "--file", str(bad)]) != 0
    assert str(bad) in capsys.readouterr().err


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(1, 9), st.integers(1, 5), st.integers(0, 2**31 - 1))
def test_range_blocks_are_the_mean_of_their_bins_the_last_filled_out_with_the_last_bin(h, w, step, seed):
    from sonardesk.core.segments.learned import range_mean
    a = np.random.default_rng(seed).random((h, w)).astype(np.float32)
    out = range_mean(a, step)
    padded = np.concatenate([a, np.repeat(a[-1:], -h % step, 0)])
    assert out.shape == (-(-h // step), w)
    for k in range(out.shape[0]):
        assert np.allclose(out[k], padded[k * step:(k + 1) * step].mean(0), atol=1e-6)


def test_a_segmenter_learns_from_the_operator_s_segment_labels(tmp_path, capsys):
    """Without per-pixel masks, the operator's labelled segments are the training masks: a labelled
    segment's pixels are objects, an unlabelled or only suggested one's background. The CLI trains from
    them (--from labels) on the labelled frames, and says where its masks came from."""
    from sonardesk.app.cli import main
    from sonardesk.core.io import import_folder
    from sonardesk.core.segments.pipeline import ensure_frame_segments
    from sonardesk.core.segments.segmenters import label_mask, labelled_frames, train_segmenter
    from sonardesk.core.session import AddClass, LabelSegments, Session
    from sonardesk.core.session.provenance import LabelSource
    src = watertank_slice(tmp_path, 6, start=300, step=30)
    path = tmp_path / "wt.sonardesk"
    import_folder(src, path)
    with Session.open(path) as s:
        with pytest.raises(InputError, match="labelled segments"):
            train_segmenter(s, source="labels", config=TINY)
        s.commands.push(AddClass("debris", "#ff0000"))
        cid = s.class_by_name("debris").id
        for i in range(4):
            segs = ensure_frame_segments(s, i)
            s.commands.push(LabelSegments([segs[0].id], cid))
            if len(segs) > 1:
                s.commands.push(LabelSegments([segs[1].id], cid, LabelSource.SUGGESTED, 0.6))   # a machine's guess
        assert labelled_frames(s) == [0, 1, 2, 3]
        k = next(i for i in range(4) if len(ensure_frame_segments(s, i)) > 1)
        segs = ensure_frame_segments(s, k)
        m = label_mask(s, k)
        want = np.zeros_like(m)
        want[segs[0].pixels()] = 1
        assert np.array_equal(m, want) and m.sum() == segs[0].mask.sum() > 0
    assert main(["segments", "train-segmenter", str(path), "--from", "labels", "--epochs", "2", "--width", "4"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["trained_on"]["source"] == "labels"
    assert info["trained_on"]["n_train"] + info["trained_on"]["n_val"] == 4


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 40))
def test_a_segment_takes_the_class_most_of_its_object_pixels_show_when_half_of_it_is_on_objects(seed, n):
    """recall.mask_class, the rule the benchmarks label segments by as an operator would."""
    from sonardesk.core.segments.recall import mask_class
    rng = np.random.default_rng(seed)
    mask = rng.integers(0, 4, (20, 20)) * (rng.random((20, 20)) < rng.random())
    bins, beams = rng.integers(0, 20, n), rng.integers(0, 20, n)
    under = mask[bins, beams]
    k = mask_class(mask, bins, beams)
    if (under > 0).mean() >= 0.5:
        on = under[under > 0]
        assert k is not None and (on == k).sum() == np.bincount(on).max()
    else:
        assert k is None
    assert mask_class(mask, bins[:0], beams[:0]) is None
