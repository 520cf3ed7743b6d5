"""Segmentation and classification on the real ARIS watertank frames (../shared/data/watertank-fls):
object-level recall and precision of the peak segmentation against the per-pixel masks, then the SVM
trained and evaluated on segments labelled from the masks, per class.

Matching rule: the mask's objects are the 8-connected components of each class (>= 20 px in the polar
frame). An object is found when a segment covers at least 30% of the segment's pixels on it; a segment
is correct when at least half of its pixels lie on labelled objects. A segment's class for training is
the majority class under it.

    .venv/bin/python benchmarks/bench_watertank.py [--frames 600] [--splits 5]
"""

import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import cv2  # noqa: E402
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402

from sonardesk.core.io import import_folder  # noqa: E402
from sonardesk.core.io.folder import WATERTANK_CLASSES  # noqa: E402
from sonardesk.core.segments.classifier import ClassifierConfig  # noqa: E402
from sonardesk.core.segments.evaluate import evaluate  # noqa: E402
from sonardesk.core.segments.pipeline import params_for_session, pattern_for, segment_frame  # noqa: E402
from sonardesk.core.session import Session  # noqa: E402
from sonardesk.core.session.ground_truth import GroundTruth  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=600)
ap.add_argument("--splits", type=int, default=5)
args = ap.parse_args()
here = os.path.dirname(os.path.abspath(__file__))
src = os.path.join(here, "..", "..", "shared", "data", "watertank-fls")

with tempfile.TemporaryDirectory() as d:
    out = os.path.join(d, "wt.sonardesk")
    rep = import_folder(src, out, limit=args.frames)
    with Session.open(out) as s:
        gt = GroundTruth(s)
        params = params_for_session(s)
        n_obj = n_found = n_seg = n_ok = 0
        per_class = {}
        feats, labels = [], []
        for i in range(len(s)):
            mask = gt.frame(i)["mask"]
            segs, desc = segment_frame(s, i, params, pattern_for(s, i))
            lab = np.zeros(mask.shape, np.int32)
            for k, g in enumerate(segs):
                lab[g.bins, g.beams] = k + 1
            for c in np.unique(mask):
                if c == 0:
                    continue
                n, comp = cv2.connectedComponents((mask == c).astype(np.uint8), connectivity=8)
                for j in range(1, n):
                    obj = comp == j
                    if obj.sum() < 20:
                        continue
                    hit = False
                    for k in np.unique(lab[obj]):
                        if k and np.mean(obj[lab == k]) >= 0.3:
                            hit = True
                    n_obj += 1
                    n_found += hit
                    pc = per_class.setdefault(WATERTANK_CLASSES[int(c)], [0, 0])
                    pc[0] += 1
                    pc[1] += hit
            for g, dsc in zip(segs, desc):
                under = mask[g.bins, g.beams]
                n_seg += 1
                if np.mean(under > 0) >= 0.5:
                    n_ok += 1
                    labels.append(WATERTANK_CLASSES[int(np.bincount(under[under > 0]).argmax())])
                    feats.append(dsc)
        names, counts = np.unique(labels, return_counts=True)
        keep = set(names[counts >= 8])
        sel = [k for k, l in enumerate(labels) if l in keep]
        cfg = ClassifierConfig.named("best", 5)
        F = {n: np.array([feats[k][n] for k in sel]) for n in cfg.features}
        y = np.array([labels[k] for k in sel])
        ev = evaluate(F, y, cfg, splits=args.splits)
emit("watertank", {"frames": rep["frames"], "fan_geometries": rep["geometries"], "params": params.to_dict(),
                   "objects": n_obj, "object_recall": round(n_found / max(n_obj, 1), 3),
                   "segments": n_seg, "segment_precision": round(n_ok / max(n_seg, 1), 3),
                   "recall_per_class": {k: round(v[1] / v[0], 3) for k, v in sorted(per_class.items())},
                   "objects_per_class": {k: v[0] for k, v in sorted(per_class.items())},
                   "svm": {"segments": int(len(y)), "classes": {n: int((y == n).sum()) for n in sorted(keep)},
                           "hit_rate": {k: [round(v["mean"] * 100, 1), round(v["std"] * 100, 1)] for k, v in ev["hit_rate"].items()},
                           "splits": ev["splits"]}})
