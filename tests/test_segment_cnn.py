"""The learned segment classifier (core/segments/cnn.py), its patches and the recall diagnosis, on
synthetic polar frames and on real watertank frames labelled from their masks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sonardesk.core.errors import InputError
from sonardesk.core.segments.cnn import CNNConfig, SegmentCNN
from sonardesk.core.segments.held_out import SegmentData, held_out, split_by_frame
from sonardesk.core.segments.naming import dump, load, load_file, name_segments, save_file
from sonardesk.core.segments.params import SegmentationParams
from sonardesk.core.segments.patches import CONTEXT, PATCH, augment, cut_patches
from sonardesk.core.segments.recall import diagnose
from sonardesk.core.segments.segmenter import PeakSegmenter

from conftest import watertank_slice

PARAMS = SegmentationParams(h_peak=60.0, win_sz=30, d_seg=3, min_seg=10, max_seg=4000, bit_depth=8, grow_fraction=0.5)


def _frame(rng, shapes):
    """A speckled 8-bit-like polar frame (200 bins x 96 beams) with bright shapes: ('blob'|'bar', bin, beam)."""
    img = rng.gamma(4.0, 20 / 4.0, size=(200, 96)).astype(np.float32)
    for kind, b, m in shapes:
        if kind == "blob":
            yy, xx = np.ogrid[:200, :96]
            img[(yy - b) ** 2 + (xx - m) ** 2 <= 16] += 180
        else:
            img[b - 1:b + 2, m - 10:m + 10] += 180        # a bar across beams
    return np.clip(img, 0, 255)


def _dataset(n_frames: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    P, S, X, y, fr = [], [], [], [], []
    seg = PeakSegmenter(PARAMS)
    from sonardesk.core.segments.features import FEATURE_SETS
    names = list(FEATURE_SETS["10d"])
    for i in range(n_frames):
        shapes = [("blob", int(rng.integers(40, 160)), int(rng.integers(15, 35))),
                  ("bar", int(rng.integers(40, 160)), int(rng.integers(55, 80)))]
        img = _frame(rng, shapes)
        for g in seg(img):
            kind = "blob" if g.bbox[3] <= 48 else "bar"
            p, s = cut_patches(img, [(g.bbox, g.mask_patch())], native=CNNConfig().native)
            P.append(p)
            S.append(s)
            # features: deliberately uninformative, so the CNN must learn from the patch
            X.append(rng.normal(size=len(names)) + 5)
            y.append(kind)
            fr.append(i)
    return SegmentData(np.array(X), np.array(y), np.array(fr), names, np.concatenate(P), np.concatenate(S))


def test_patches_hold_the_segment_and_augmenting_never_flips_range():
    rng = np.random.default_rng(1)
    img = _frame(rng, [("blob", 100, 40)])
    (g,) = [g for g in PeakSegmenter(PARAMS)(img) if g.bbox[0] < 100 < g.bbox[1]]
    P, S = cut_patches(img, [(g.bbox, g.mask_patch())])
    assert P.shape == (1, 2, CONTEXT, CONTEXT)
    c = P[0, 1, CONTEXT // 2 - 2:CONTEXT // 2 + 2, CONTEXT // 2 - 2:CONTEXT // 2 + 2]
    assert c.min() > 0.5                                  # the mask is in the middle of the patch
    assert P[0, 0][P[0, 1] > 0.5].mean() > 3 * P[0, 0][P[0, 1] < 0.01].mean()   # brighter than its floor
    assert np.allclose(S[0], np.log1p([g.bbox[1] - g.bbox[0], g.bbox[3] - g.bbox[2]]))
    ramp = np.zeros((4, 2, CONTEXT, CONTEXT), np.float32)
    ramp[:, 0] = np.arange(CONTEXT, dtype=np.float32)[:, None] + 1     # intensity rises along range (rows)
    ramp[:, 1] = 1
    out = augment(ramp, np.random.default_rng(0))
    assert out.shape == (4, 2, PATCH, PATCH)
    prof = out[:, 0].mean(axis=2)
    assert np.all(np.diff(prof, axis=1).mean(axis=1) > 0)   # still rising along range: no range flip


def test_cnn_learns_shapes_from_patches_and_round_trips_as_safetensors(tmp_path):
    d = _dataset(36)
    r = held_out("cnn", d, 0.3, cnn_config=CNNConfig(epochs=30, width=8, batch=32))
    assert r["test_segments"] > 10 and r["hit_rate"]["all"] >= 0.9, r["hit_rate"]
    tr, te = split_by_frame(d.frames, 0.3)
    assert d.frames[tr].max() < d.frames[te].min()           # held out by frame index
    m = SegmentCNN.train(d.patches, d.scale, d.X, d.y, CNNConfig(epochs=20, width=8, members=2), frames=d.frames)
    assert m.history["held_back"] > 0 and m.history["members"] == len(m.nets) == 2 and 0.05 <= m.temperature <= 20
    p = tmp_path / "m.safetensors"
    save_file(m, p)
    blob = p.read_bytes()
    assert b"sonardesk-segment-cnn/1" in blob[:4096] and b"pickle" not in blob
    m2 = load_file(p)
    a, ca = m.predict_with_confidence(d.patches[:20], d.scale[:20], d.X[:20])
    b, cb = m2.predict_with_confidence(d.patches[:20], d.scale[:20], d.X[:20])
    assert list(a) == list(b) and np.allclose(ca, cb, atol=1e-6)
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(blob[:40])
    with pytest.raises(InputError, match="bad.safetensors"):
        load_file(bad)
    with pytest.raises(InputError, match="unknown segment model kind"):
        load("segment-forest", blob)


def test_the_native_view_keeps_the_frame_s_scale_where_the_box_view_throws_it_away():
    """Two squares, 8 and 24 bins a side: resized to their boxes they fill their patches nearly alike;
    in the native window (one scale for all) the large one covers 9 times the area."""
    img = np.ones((200, 96), np.float32)
    boxes = [(50, 58, 20, 28), (120, 144, 50, 74)]
    for b0, b1, m0, m1 in boxes:
        img[b0:b1, m0:m1] = 50.0
    segs = [(b, np.ones((b[1] - b[0], b[3] - b[2]), bool)) for b in boxes]
    P2, _ = cut_patches(img, segs)
    P, S = cut_patches(img, segs, native=64)
    assert P2.shape == (2, 2, CONTEXT, CONTEXT) and P.shape == (2, 4, CONTEXT, CONTEXT)
    assert np.array_equal(P[:, :2], P2)                         # the box view is unchanged
    box_fill, native_fill = P[:, 1].sum((1, 2)), P[:, 3].sum((1, 2))
    assert box_fill[1] / box_fill[0] < 2
    assert abs(native_fill[1] / native_fill[0] - 9) < 1.5
    # the native intensity is where its mask is: the square is bright, its surroundings the floor
    assert P[1, 2][P[1, 3] > 0.9].min() > 10 * P[1, 2][P[1, 3] < 0.01].max()
    # a segment longer than the window: its mask is cut to the window, not shifted into it
    long = (10, 190, 40, 44)
    Pl, _ = cut_patches(img, [(long, np.ones((180, 4), bool))], native=64)
    assert Pl[0, 3, :, CONTEXT // 2].min() > 0.9


def test_a_refit_cnn_trains_on_every_segment_and_keeps_the_measured_calibration(tmp_path):
    """refit: the held-back frames measure the temperature, then every segment trains the kept
    networks; a file from before the native view loads with none."""
    from safetensors.torch import load as load_tensors, save as save_tensors
    d = _dataset(30, seed=2)
    cfg = CNNConfig(epochs=12, width=8, batch=32, members=2, refit=True)
    steps = []
    m = SegmentCNN.train(d.patches, d.scale, d.X, d.y, cfg, frames=d.frames, progress=lambda a, b: steps.append((a, b)))
    assert m.history["held_back"] > 0 and m.history["refit_on"] == len(d.y) == m.history["train"] + m.history["held_back"]
    assert len(m.nets) == 2 and 0 < m.temperature <= 20 and m.temperature != 1.0   # measured (separable: small)
    assert steps[-1] == (2 * 2 * 12, 2 * 2 * 12) and all(b == steps[-1][1] for _, b in steps)
    pred = m.predict(d.patches, d.scale, d.X)
    assert np.mean(pred == d.y) >= 0.9
    # a model from before the native view (2 channels; no native or refit in its file) loads as it was
    m0 = SegmentCNN.train(d.patches[:, :2], d.scale, d.X, d.y, CNNConfig(epochs=2, width=8, native=0, refit=False),
                          frames=d.frames)
    blob = m0.to_bytes()
    from sonardesk.core.io.safetensors_meta import checked_metadata
    meta = checked_metadata(blob, "m", "segment CNN", "sonardesk-segment-cnn/1")
    old_cfg = json.loads(meta["config"])
    old_cfg.pop("native"), old_cfg.pop("refit")
    old = save_tensors(load_tensors(blob), metadata={**meta, "config": json.dumps(old_cfg)})
    m2 = SegmentCNN.from_bytes(old)
    assert m2.config.native == 0
    assert list(m2.predict(d.patches[:10, :2], d.scale[:10], d.X[:10])) == list(m0.predict(d.patches[:10, :2], d.scale[:10], d.X[:10]))
    with pytest.raises(InputError, match="patches of 4 channels, the model takes 2"):
        m2.predict(d.patches[:10], d.scale[:10], d.X[:10])


def test_recall_diagnosis_names_why_objects_are_missed():
    rng = np.random.default_rng(3)
    img = rng.gamma(4.0, 5.0, size=(200, 96)).astype(np.float32)
    mask = np.zeros(img.shape, np.int16)
    yy, xx = np.ogrid[:200, :96]
    bright = (yy - 60) ** 2 + (xx - 30) ** 2 <= 25
    dim = (yy - 120) ** 2 + (xx - 60) ** 2 <= 25
    img[bright] += 200
    img[dim] += 8                                           # far below h_peak above the floor
    mask[bright], mask[dim] = 1, 2
    r = diagnose(img, mask, PARAMS)
    got = {o["class"]: (o["found"], o["reason"]) for o in r["objects"]}
    assert got[1] == (True, None)
    assert got[2] == (False, "too dim")
    small = SegmentationParams(**{**PARAMS.to_dict(), "min_seg": 200})
    r = diagnose(img, mask, small)
    assert {o["class"]: o["reason"] for o in r["objects"]}[1] == "under MinSegSize"


def test_cnn_on_real_watertank_segments_in_a_session_and_the_cli(tmp_path, capsys):
    """Segments of real ARIS frames labelled from their masks; the CNN trained by the CLI, stored in the
    session, and used by the live classifier and the classify command."""
    from sonardesk.app.cli import main
    from sonardesk.core.io import import_folder
    from sonardesk.core.segments.live import LiveClassifier
    from sonardesk.core.segments.pipeline import ensure_frame_segments, latest_model
    from sonardesk.core.session import LabelSegments, Session
    from sonardesk.core.session.ground_truth import GroundTruth
    src = watertank_slice(tmp_path, 24, start=100, step=5)
    path = tmp_path / "wt.sonardesk"
    import_folder(src, path)
    with Session.open(path) as s:
        gt = GroundTruth(s)
        ids = {c.name: c.id for c in s.classes()}
        from sonardesk.core.io.folder import WATERTANK_CLASSES
        n = 0
        for i in range(len(s)):
            mask = gt.frame(i)["mask"]
            for g in ensure_frame_segments(s, i):
                b, m = g.pixels()
                under = mask[b, m]
                if np.mean(under > 0) >= 0.5:
                    s.commands.push(LabelSegments([g.id], ids[WATERTANK_CLASSES[int(np.bincount(under[under > 0]).argmax())]]))
                    n += 1
    assert n >= 20
    model = tmp_path / "wt.safetensors"
    assert main(["segments", "train", str(path), "--model", "cnn", "--epochs", "6", "--out", str(model), "--store"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["kind"] == "cnn" and info["segments"] == n
    assert main(["segments", "evaluate", str(path), "--model", "cnn", "--epochs", "4"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["test_frames"][0] > ev["train_frames"][1]      # later frames, never seen
    assert main(["segments", "classify", str(path), "--model", str(model)]) == 0
    cl = json.loads(capsys.readouterr().out)
    assert sum(cl["predicted"].values()) == cl["segments"] > 0
    with Session.open(path) as s:
        m = latest_model(s)
        assert isinstance(m, SegmentCNN)
        kind, blob = dump(m)
        assert load(kind, blob).classes == m.classes
        live = LiveClassifier(s, min_confidence=0.0)
        res = live.classify(3)
        assert res.segments and all(c in m.classes for c in res.classes)
        segs = ensure_frame_segments(s, 3)
        from sonardesk.core.segments.naming import enhanced
        pred, conf = name_segments(m, enhanced(s, 3), segs, [g.features for g in segs])
        assert len(pred) == len(segs) and np.all((conf > 0) & (conf <= 1))
    assert main(["segments", "train", str(path), "--model", "cnn", "--inputs", "features", "--epochs", "3",
                 "--out", str(tmp_path / "f.safetensors")]) == 0
    assert json.loads(capsys.readouterr().out)["inputs"] == "features"


@pytest.mark.parametrize("inputs,members,native", [("patch+features", 3, 0), ("patch", 2, 0), ("features", 3, 0),
                                                   ("patch+features", 3, 64)])
def test_the_merged_ensemble_gives_the_members_mean_logits(inputs, members, native):
    """The ensemble's one-pass inference network (grouped convolutions, block-diagonal heads) computes
    exactly what running the members one after another and averaging does, batch norm folded in."""
    import torch
    from sonardesk.core.segments.cnn import _net
    from sonardesk.core.segments.ensemble_merge import merged_ensemble
    from sonardesk.core.segments.torch_infer import inference_copy
    torch.manual_seed(1)
    cfg = CNNConfig(width=8, inputs=inputs, native=native)
    n_s = (0 if inputs == "features" else 2) + (0 if inputs == "patch" else len(cfg.features))
    nets = []
    for _ in range(members):
        n = _net(cfg, n_s, 5)
        for mod in n.modules():
            if isinstance(mod, torch.nn.BatchNorm2d):              # statistics a trained network would have
                mod.running_mean.uniform_(-1, 1), mod.running_var.uniform_(0.5, 2), mod.weight.data.uniform_(0.5, 2)
        nets.append(n.eval())
    x = torch.rand(7, 4 if native else 2, PATCH, PATCH) * 3
    s = torch.randn(7, n_s)
    with torch.inference_mode():
        want = torch.stack([n(x, s) for n in nets]).mean(0)
        merged = merged_ensemble(nets)
        assert torch.allclose(merged(x, s), want, atol=1e-5)
        fast = inference_copy(merged, (x[:2].contiguous(memory_format=torch.channels_last), s[:2]))
        assert torch.allclose(fast(x.contiguous(memory_format=torch.channels_last), s), want, atol=1e-5)
