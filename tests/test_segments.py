"""Segmentation paper: ARACATI reader vs published counts and Table 3, evaluation vs Tables 6-7, the
segmenter on simulated frames with known objects, model files, and labelling in the window."""

import json

import numpy as np
import pytest

from conftest import DATA
from sonardesk.core.io.aracati import read_aracati
from sonardesk.core.segments.classifier import ClassifierConfig, SegmentClassifier
from sonardesk.core.segments.evaluate import evaluate
from sonardesk.core.segments.features import FEATURE_SETS, describe, feature_matrix
from sonardesk.core.segments.params import SegmentationParams
from sonardesk.core.segments.segmenter import PeakSegmenter, Segment, running_mean_excluding_peaks

ARACATI = DATA / "aracati2014-segments"
needs_aracati = pytest.mark.skipif(not ARACATI.exists(), reason="shared ARACATI data not present")


@pytest.fixture(scope="module")
def aracati():
    return read_aracati(ARACATI)


@needs_aracati
def test_reader_matches_the_published_counts(aracati):
    lab = aracati.labelled()
    assert len(aracati.frame) == 19742 and len(lab.frame) == 510
    names, counts = np.unique(lab.class_names(), return_counts=True)
    assert dict(zip(names, counts)) == {"pole": 187, "boat hull": 128, "stone": 91, "fish": 90, "swimmer": 14}
    assert aracati.image_paths[3].endswith("img_00003.png")


@needs_aracati
def test_feature_ranges_match_table_3(aracati):
    F = aracati.labelled().features()
    table3 = {"width": (1.84, 170.09), "height": (5.86, 817.85), "inertia_ratio": (0.07, 0.91),
              "std_intensity": (44.92, 1293.59), "mean_intensity": (164.76, 403.15), "area": (0, 35205.5),
              "hull_area": (13, 107622), "convexity": (0, 0.83), "perimeter": (0, 6482.33), "pixel_count": (20, 9000)}
    for name, (lo, hi) in table3.items():
        assert F[name].min() == pytest.approx(lo, abs=0.011 * max(1, abs(lo))), name
        assert F[name].max() == pytest.approx(hi, rel=0.011), name


@needs_aracati
@pytest.mark.parametrize("features,paper", [("2d", 0.866), ("10d", 0.861)])
def test_evaluation_reproduces_tables_6_and_7(aracati, features, paper):
    lab = aracati.labelled()
    r = evaluate(lab.features(), lab.class_names(), ClassifierConfig.named(features, 5), splits=2, seed=1)
    # reproduce the paper within a few points, or beat it (our search refines around the best cell)
    assert paper - 0.04 <= r["hit_rate"]["all"]["mean"] <= 0.97
    assert r["splits"] == 2 and len(r["per_split"]) == 2
    assert r["overfitting_test"]["all"] >= 0.88


@needs_aracati
def test_model_file_is_data_and_round_trips(aracati, tmp_path):
    lab = aracati.labelled()
    cfg = ClassifierConfig.named("best", 3)
    X = feature_matrix(lab.features(), list(cfg.features))
    m = SegmentClassifier.train(X, lab.class_names(), cfg, search=False, gamma=5.0, C=50.0)
    p = tmp_path / "m.json"
    m.save(p)
    d = json.loads(p.read_text())
    assert d["format"] == "sonardesk-segment-svm/1" and "train_X" in d
    m2 = SegmentClassifier.load(p)
    assert np.array_equal(m.predict(X), m2.predict(X))
    d["train_y"][0] = "fish" if d["train_y"][0] != "fish" else "pole"
    p.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="does not match its hash"):
        SegmentClassifier.load(p)
    p.write_bytes(b"\x80\x04pickle")
    with pytest.raises(ValueError, match="not a SonarDesk model"):
        SegmentClassifier.load(p)


def test_running_mean_excludes_peak_bins():
    I = np.full((300, 2), 100.0, np.float32)
    I[150:160, 0] = 5000.0     # a strong return
    mean, peak = running_mean_excluding_peaks(I, h_peak=500.0, win=50)
    assert peak[150:160, 0].all() and not peak[:150].any() and not peak[160:].any()
    assert mean[158, 0] == pytest.approx(100.0)          # the peak does not raise its own mean
    assert mean[170, 0] == pytest.approx(100.0)          # nor the mean after it


def test_segmenter_finds_blobs_and_respects_bounds():
    rng = np.random.default_rng(0)
    I = rng.normal(200, 20, (400, 200)).astype(np.float32)
    I[100:110, 50:60] = 3000          # 100 px
    I[200:203, 120:123] = 3000        # 9 px: below MinSegSize
    I[300:305, 20:30] = 3000          # two halves split by a 2-px gap: one segment (D_seg = 4)
    I[300:305, 32:42] = 3000
    # speckle sits around its mean, so segments grow above mean + 0.3 h_peak here (grow_fraction)
    segs = PeakSegmenter(SegmentationParams(h_peak=1000, win_sz=50, d_seg=4, min_seg=20, max_seg=5000, grow_fraction=0.3))(I)
    sizes = sorted(s.n_px for s in segs)
    assert sizes == [100, 100]
    joined = [s for s in segs if s.bins.min() >= 300][0]
    assert joined.beams.min() == 20 and joined.beams.max() == 41
    no_bridge = PeakSegmenter(SegmentationParams(h_peak=1000, win_sz=50, d_seg=0, min_seg=20, max_seg=5000,
                                                 grow_fraction=0.3))(I)
    assert sorted(s.n_px for s in no_bridge) == [50, 50, 100]
    # the paper's rule (grow above I_mean at the peak) on a clean background, and MaxSegSize
    clean = np.full((400, 200), 200.0, np.float32)
    clean[100:110, 50:60] = 3000
    clean[100:110, 60:62] = 250       # a dim rim above the mean joins the segment
    paper = PeakSegmenter(SegmentationParams(h_peak=1000, win_sz=50, d_seg=4, min_seg=20, max_seg=5000))(clean)
    assert [s.n_px for s in paper] == [120]
    tiny_max = PeakSegmenter(SegmentationParams(h_peak=1000, win_sz=50, d_seg=4, min_seg=20, max_seg=50))(clean)
    assert tiny_max == []


def test_features_of_a_known_shape():
    from sonardesk.core.sonar import PolarFrame
    n = 400
    f = PolarFrame(np.zeros((n, 200), np.uint16), np.linspace(-0.5, 0.5, 200), np.linspace(1, 1 + 0.01 * (n - 1), n), 0)
    bins, beams = np.meshgrid(np.arange(200, 230), np.arange(98, 102), indexing="ij")
    f.intensity[bins, beams] = 1000
    seg = Segment(bins.ravel().astype(np.int32), beams.ravel().astype(np.int32), (215, 100), 0.0)
    d = describe(f, seg)
    assert d["pixel_count"] == 120 and d["mean_intensity"] == 1000 and d["std_intensity"] == 0
    assert d["height"] > d["width"] and 0 < d["inertia_ratio"] < 1     # long along range
    assert 0 < d["convexity"] <= 1.0 and d["area"] <= d["hull_area"] + 1e-6 and d["perimeter"] > 0
    assert set(FEATURE_SETS["10d"]) <= set(d)


def test_segmentation_finds_simulated_objects(tmp_path):
    """On a simulated marina ping, most objects in the ground-truth mask are hit by a segment."""
    from dataclasses import replace
    from sonardesk.core.segments.pipeline import params_for_session, pattern_for, segment_frame
    from sonardesk.core.session.ground_truth import GroundTruth
    from sonardesk.core.sim import simulate
    with simulate("marina", tmp_path / "m.sonardesk", seed=2, frames=12, beams=192, bins=300) as s:
        hits = found = 0
        gt = GroundTruth(s)
        params = replace(params_for_session(s), min_seg=5)   # a quarter of the P900's beams: smaller segments
        for i in (4, 8, 11):
            segs, feats = segment_frame(s, i, params, pattern=pattern_for(s, i))
            mask = gt.frame(i)["mask"]
            img = s.frames[i].intensity
            # objects an operator would see: 15+ px in the truth mask, echo 20x above the frame's median
            objs = [o for o in np.unique(mask) if o > 0 and (mask == o).sum() >= 15
                    and img[mask == o].max() > 20 * np.median(img)]
            lab = np.zeros(mask.shape, bool)
            for g in segs:
                lab[g.bins, g.beams] = True
            hits += sum(1 for o in objs if lab[mask == o].any())
            found += len(objs)
            on_objects = np.mean([mask[g.bins, g.beams].any() for g in segs]) if segs else 0
            assert on_objects >= 0.5        # segments mostly lie on objects, not on seabed speckle
        assert found > 5 and hits / found >= 0.6


def test_an_8bit_simulated_gemini_dive_is_segmented_in_its_own_scale(tmp_path):
    """Simulated Gemini pings are 8-bit compressed samples: they take the 8-bit simulated preset, not the
    16-bit linear one rescaled (whose h_peak, 23 levels, falls inside the floor's speckle and grows segments
    over the floor); a 16-bit dive keeps the 16-bit preset."""
    from sonardesk.core.segments.params import params_for
    from sonardesk.core.segments.pipeline import params_for_session, pattern_for, segment_frame
    from sonardesk.core.sim import simulate
    with simulate("pool-multi", tmp_path / "n.sonardesk", seed=22, frames=9, beams=128, bins=200) as s:
        p = params_for_session(s)
        assert p.bit_depth == 8 and p.h_peak == 45.0
        rescaled = params_for("Gemini 720i", 8)
        assert rescaled.h_peak < 25

        def covered(params):
            out = []
            for i in (0, 4, 8):
                segs, _ = segment_frame(s, i, params, pattern=pattern_for(s, i))
                out.append(sum(g.n_px for g in segs) / s.frames[i].intensity.size)
            return out
        own, other = covered(p), covered(rescaled)
        assert max(own) < 0.75 * min(other), (own, other)
    with simulate("pool-multi", tmp_path / "l.sonardesk", seed=22, frames=2, beams=32, bins=64, recording="linear16") as s:
        assert params_for_session(s).bit_depth == 16 and params_for_session(s).h_peak == 6000.0
