"""Segments on the real ARIS watertank frames (../shared/data/watertank-fls), JSON:

1. Object recall and segment precision of the peak segmentation against the per-pixel masks, per
   class, with the reason for every miss (core/segments/recall.py): the preset as it was, then the
   preset chosen by a parameter search on the first half of the frames, both reported on the second.
2. Segment naming, SVM (the paper's, 'best' features) against the CNN (patch + mask + 10D), trained on
   the earlier frames and tested on the later ones (never a frame on both sides), and the within-set
   cross-validation the old figure used (random segment splits: optimistic).
3. ARACATI 2014's 510 segments (features only, no images): SVM against the same network's features-only
   head, held out by frame and by the paper's random splits.
4. Time per frame on one core: segmentation + naming, and the CNN naming of a frame's segments.

    .venv/bin/python benchmarks/bench_watertank.py [--frames 600] [--search-frames 100] [--epochs 40]
"""

import argparse
import itertools
import os
import sys
import tempfile
import time
from dataclasses import replace

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=600)
ap.add_argument("--search-frames", type=int, default=100, help="frames of the first half the search scores on")
ap.add_argument("--epochs", type=int, default=60)
ap.add_argument("--skip-search", action="store_true")
ap.add_argument("--native", type=int, default=None, help="the CNN's native-scale window in frame pixels (default: CNNConfig's; 0: none)")
ap.add_argument("--no-refit", action="store_true", help="the CNN keeps its best held-back epoch instead of training again on every segment")
args = ap.parse_args()

import cv2  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)
cv2.setNumThreads(1)
from sonardesk.core.io import import_folder  # noqa: E402
from sonardesk.core.io.aracati import read_aracati  # noqa: E402
from sonardesk.core.io.folder import WATERTANK_CLASSES  # noqa: E402
from sonardesk.core.segments.cnn import CNNConfig  # noqa: E402

NATIVE = CNNConfig().native if args.native is None else args.native
BASE_CNN = CNNConfig(native=NATIVE, refit=CNNConfig().refit and not args.no_refit)
from sonardesk.core.segments.evaluate import evaluate  # noqa: E402
from sonardesk.core.segments.classifier import ClassifierConfig  # noqa: E402
from sonardesk.core.segments.features import FEATURE_SETS, describe_all, feature_matrix  # noqa: E402
from sonardesk.core.segments.held_out import SegmentData, held_out, train_model  # noqa: E402
from sonardesk.core.segments.naming import name_segments  # noqa: E402
from sonardesk.core.segments.params import PRESETS  # noqa: E402
from sonardesk.core.segments.patches import cut_patches  # noqa: E402
from sonardesk.core.segments.pipeline import pattern_for  # noqa: E402
from sonardesk.core.segments.recall import diagnose, mask_class, summarise  # noqa: E402
from sonardesk.core.segments.segmenter import PeakSegmenter  # noqa: E402
from sonardesk.core.session import Session  # noqa: E402
from sonardesk.core.session.ground_truth import GroundTruth  # noqa: E402

here = os.path.dirname(os.path.abspath(__file__))
data = os.path.join(here, "..", "..", "shared", "data")
NAMES = {k: v for k, v in WATERTANK_CLASSES.items() if k}
out: dict = {}


def recall_on(frames, images, masks, params):
    return summarise([diagnose(images[i], masks[i], params) for i in frames], NAMES)


def score(s):          # the search's objective: recall, once precision holds 70 %
    return s["object_recall"] if s["segment_precision"] >= 0.7 else s["object_recall"] * s["segment_precision"] / 0.7 - 1


with tempfile.TemporaryDirectory() as d:
    path = os.path.join(d, "wt.sonardesk")
    rep = import_folder(os.path.join(data, "watertank-fls"), path, limit=args.frames)
    with Session.open(path) as s:
        gt = GroundTruth(s)
        n = len(s)
        masks = [gt.frame(i)["mask"] for i in range(n)]
        images = []
        for i in range(n):
            p = pattern_for(s, i)
            images.append(p.apply(s.frames[i].intensity) if p is not None else s.frames[i].intensity.astype(np.float32))
        polar = list(s.frames[0].intensity.shape)
        first, second = list(range(n // 2)), list(range(n // 2, n))
        # "before": the preset as it was (a sweep on frames 100-159); the search starts from it
        base = replace(PRESETS["ARIS Explorer 3000"], h_peak=110.0, grow_fraction=0.75)
        out["frames"] = {"all": n, "search_on": [0, n // 2 - 1], "reported_on": [n // 2, n - 1], "polar_bins_beams": polar,
                         "fan_geometries": rep["geometries"]}
        before = recall_on(second, images, masks, base)
        out["recall_before"] = {"params": base.to_dict(), **before}
        # 1b. the parameter search, on the first half only
        chosen = base
        if not args.skip_search:
            sub = first[:: max(1, len(first) // args.search_frames)]
            grid = itertools.product((70.0, 90.0, 110.0, 130.0), (0.5, 0.75, 1.0), (40, 80), (14, 20), (3,))
            t0, trials = time.perf_counter(), []
            for h, g, w, ms, dseg in grid:
                p = replace(base, h_peak=h, grow_fraction=g, win_sz=w, min_seg=ms, d_seg=dseg)
                r = recall_on(sub, images, masks, p)
                trials.append((score(r), p, r))
            trials.sort(key=lambda t: -t[0])
            chosen = trials[0][1]
            wide = max(trials, key=lambda t: (t[2]["object_recall"], t[2]["segment_precision"]))[1]
            out["search"] = {"trials": len(trials), "frames": len(sub), "seconds": round(time.perf_counter() - t0, 1),
                             "best": [{"params": {k: t[1].to_dict()[k] for k in ("h_peak", "grow_fraction", "win_sz", "min_seg", "d_seg")},
                                       "recall": t[2]["object_recall"], "precision": t[2]["segment_precision"]} for t in trials[:5]]}
        out["recall_after"] = {"params": chosen.to_dict(), **recall_on(second, images, masks, chosen)}
        out["preset_now"] = PRESETS["ARIS Explorer 3000"].to_dict()

        # 2. naming: segments labelled from the masks (majority class, >= half on objects)
        seg = PeakSegmenter(chosen)
        P, S, F, y, fr = [], [], [], [], []
        for i in range(n):
            segs = seg(images[i])
            desc = describe_all(s.frames[i], segs)
            keep = []
            for g, dsc in zip(segs, desc):
                k = mask_class(masks[i], g.bins, g.beams)
                if k is not None:
                    keep.append((g, dsc, NAMES[k]))
            if keep:
                p_, s_ = cut_patches(images[i], ((g.bbox, g.mask_patch()) for g, _, _ in keep), native=NATIVE)
                P.append(p_)
                S.append(s_)
                F += [dsc for _, dsc, _ in keep]
                y += [c for *_, c in keep]
                fr += [i] * len(keep)
        names = list(FEATURE_SETS["10d"])
        y = np.array(y)
        cls, cnt = np.unique(y, return_counts=True)
        ok = np.isin(y, cls[cnt >= 8])
        D = SegmentData(feature_matrix(F, names)[ok], y[ok], np.array(fr)[ok], names, np.concatenate(P)[ok], np.concatenate(S)[ok])
        cnn_cfg = replace(BASE_CNN, epochs=args.epochs)
        out["naming"] = {"segments": int(len(D.y)), "classes": {c: int((D.y == c).sum()) for c in sorted(set(D.y))}}
        t0 = time.perf_counter()
        out["naming"]["held_out_svm"] = held_out("svm", D, 0.33)
        out["naming"]["held_out_cnn"] = held_out("cnn", D, 0.33, cnn_config=cnn_cfg)
        out["naming"]["held_out_cnn_ensemble3"] = held_out("cnn", D, 0.33, cnn_config=replace(cnn_cfg, members=3))
        out["naming"]["seconds"] = round(time.perf_counter() - t0, 1)
        cfg = ClassifierConfig.named("best", 5)
        ev = evaluate({k: D.X[:, names.index(k)] for k in cfg.features}, D.y, cfg, splits=3)
        out["naming"]["within_set_cv_svm"] = {k: round(v["mean"], 3) for k, v in ev["hit_rate"].items()}

        # 2b. segments as object proposals: the rule set for recall, then the CNN trained (first half) with
        # the floor's segments as one more class; on the second half a segment the CNN calls floor is dropped
        if not args.skip_search:
            segw = PeakSegmenter(wide)
            Pw, Sw, Fw, yw, frw, per_frame = [], [], [], [], [], {}
            for i in range(n):
                segs = segw(images[i])
                if not segs:
                    continue
                desc = describe_all(s.frames[i], segs)
                p_, s_ = cut_patches(images[i], ((g.bbox, g.mask_patch()) for g in segs), native=NATIVE)
                Pw.append(p_)
                Sw.append(s_)
                Fw += desc
                for g in segs:
                    k = mask_class(masks[i], g.bins, g.beams)
                    yw.append(NAMES[k] if k is not None else "floor")
                frw += [i] * len(segs)
                per_frame[i] = segs
            W = SegmentData(feature_matrix(Fw, names), np.array(yw), np.array(frw), names, np.concatenate(Pw), np.concatenate(Sw))
            tr = np.flatnonzero(W.frames < n // 2)
            te = np.flatnonzero(W.frames >= n // 2)
            gate = train_model("cnn", W.take(tr), cnn_config=cnn_cfg)
            from sonardesk.core.segments.held_out import predict as predict_data
            pred, _ = predict_data(gate, W.take(te))
            kept: dict = {}
            for k, pcls in zip(te, pred):
                if pcls != "floor":
                    kept.setdefault(int(W.frames[k]), []).append(k)
            offsets = {i: int(np.flatnonzero(W.frames == i)[0]) for i in per_frame}
            frames_out = []
            for i in second:
                segs = per_frame.get(i, [])
                keep = [segs[k - offsets[i]] for k in kept.get(i, [])]
                frames_out.append(diagnose(images[i], masks[i], wide, segments=keep))
            yt = W.y[te]
            out["proposals_with_cnn_gate"] = {"params": wide.to_dict(), "rule_alone": recall_on(second, images, masks, wide),
                                              "after_gate": summarise(frames_out, NAMES),
                                              "floor_segments_test": int(np.sum(yt == "floor")),
                                              "floor_kept": int(np.sum((yt == "floor") & (pred != "floor"))),
                                              "object_segments_dropped": int(np.sum((yt != "floor") & (pred == "floor")))}

        # 4. time per frame, one core: segmentation + naming (SVM on features, CNN on patches)
        svm = train_model("svm", D)
        cnn = train_model("cnn", D, cnn_config=replace(cnn_cfg, epochs=2))
        cnn3 = train_model("cnn", D, cnn_config=replace(cnn_cfg, epochs=2, members=3))
        seg_ms, svm_ms, cnn_ms, cnn3_ms, n_segs = [], [], [], [], []
        for i in second[:100]:
            t = time.perf_counter()
            segs = seg(images[i])
            desc = describe_all(s.frames[i], segs)
            seg_ms.append((time.perf_counter() - t) * 1e3)
            t = time.perf_counter()
            name_segments(svm, images[i], segs, desc)
            svm_ms.append((time.perf_counter() - t) * 1e3)
            t = time.perf_counter()
            name_segments(cnn, images[i], segs, desc)
            cnn_ms.append((time.perf_counter() - t) * 1e3)
            t = time.perf_counter()
            name_segments(cnn3, images[i], segs, desc)
            cnn3_ms.append((time.perf_counter() - t) * 1e3)
            n_segs.append(len(segs))
        out["time_one_core_ms"] = {"polar_frame": polar, "segments_per_frame_median": float(np.median(n_segs)),
                                   "segment_and_describe": round(float(np.median(seg_ms)), 2),
                                   "svm_naming": round(float(np.median(svm_ms)), 2), "cnn_naming": round(float(np.median(cnn_ms)), 2),
                                   "cnn_ensemble3_naming": round(float(np.median(cnn3_ms)), 2),
                                   "segment_describe_cnn": round(float(np.median(np.add(seg_ms, cnn_ms))), 2)}

# 3. ARACATI 2014: features only
a = read_aracati(os.path.join(data, "aracati2014-segments")).labelled()
Fa = a.features()
names = list(FEATURE_SETS["10d"])
A = SegmentData(feature_matrix(Fa, names), np.asarray(a.class_names()), np.asarray(a.frame), names)
feat_cfg = CNNConfig(inputs="features", epochs=max(args.epochs, 60), batch=32)
out["aracati"] = {"segments": int(len(A.y)),
                  "held_out_svm": held_out("svm", A, 0.33),
                  "held_out_features_net": held_out("cnn", A, 0.33, cnn_config=feat_cfg)}
emit("watertank", out)
