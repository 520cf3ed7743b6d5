"""Labels per minute on a simulated marina session with a scripted operator, with and without label
propagation and model suggestions.

The operator model (stated, not measured on people): selecting a segment and pressing a class key costs
1.6 s; confirming a correct propagated or suggested label is one key, 0.4 s; a wrong one costs the 0.4 s
look plus the 1.6 s correction. The truth is the simulator's object mask.

    .venv/bin/python benchmarks/bench_labelling.py [--frames 30]
"""

import argparse
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402

from sonardesk.core.segments.classifier import ClassifierConfig, SegmentClassifier  # noqa: E402
from sonardesk.core.segments.features import feature_matrix  # noqa: E402
from sonardesk.core.segments.pipeline import ensure_frame_segments  # noqa: E402
from sonardesk.core.segments.propagation import propagate  # noqa: E402
from sonardesk.core.session import LabelSegments, Session  # noqa: E402
from sonardesk.core.session.ground_truth import GroundTruth  # noqa: E402
from sonardesk.core.sim import simulate  # noqa: E402

T_MANUAL, T_CONFIRM = 1.6, 0.4
ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=30)
args = ap.parse_args()


def truth_class(s, gt_cache, idx, seg):
    g = gt_cache.setdefault(idx, GroundTruth(s).frame(idx))
    b, m = seg.pixels()
    ids = g["mask"][b, m]
    ids = ids[ids > 0]
    if ids.size == 0:
        return None
    obj = int(np.bincount(ids).argmax()) - 1
    cls = g["objects"][obj]["class"]
    return cls if s.class_by_name(cls) else None


def session_copy(src, d, name):
    p = os.path.join(d, name)
    shutil.copy(src, p)
    return Session.open(p)


def run(s, propagate_on, model):
    gt_cache, seconds, labels, wrong = {}, 0.0, 0, 0
    names = {c.id: c.name for c in s.classes()}
    for i in range(len(s)):
        segs = ensure_frame_segments(s, i)
        proposed = {}
        if propagate_on and i > 0:
            proposed = {sid: names[cid] for sid, cid, _ in propagate(s, i - 1, i)}
        if model is not None and segs:
            pred, conf = model.predict_with_confidence(feature_matrix([g.features for g in segs], list(model.config.features)))
            for g, p, c in zip(segs, pred, conf):
                if g.id not in proposed and c >= 0.6:
                    proposed[g.id] = str(p)
        for g in segs:
            truth = truth_class(s, gt_cache, i, g)
            if truth is None:
                continue
            if g.id in proposed:
                seconds += T_CONFIRM
                if proposed[g.id] != truth:
                    seconds += T_MANUAL
                    wrong += 1
            else:
                seconds += T_MANUAL
            s.commands.push(LabelSegments([g.id], s.class_by_name(truth).id))
            labels += 1
    return {"labels": labels, "operator_s": round(seconds, 1), "labels_per_min": round(60 * labels / max(seconds, 1e-9), 1),
            "wrong_suggestions": wrong}


with tempfile.TemporaryDirectory() as d:
    base = os.path.join(d, "marina.sonardesk")
    simulate("marina", base, seed=5, frames=args.frames, beams=256, bins=400).close()
    train_src = os.path.join(d, "train.sonardesk")
    simulate("marina", train_src, seed=6, frames=15, beams=256, bins=400).close()
    # a model trained on another dive labelled by the same operator
    with session_copy(train_src, d, "t.sonardesk") as t:
        run(t, False, None)
        from sonardesk.core.segments.pipeline import labelled_training_set
        cfg = ClassifierConfig.named("best", 3)
        X, y, _ = labelled_training_set(t, list(cfg.features))
        model = SegmentClassifier.train(X, y, cfg)
    out = {}
    for name, prop, mdl in (("manual", False, None), ("propagation", True, None), ("suggestions", False, model),
                            ("propagation+suggestions", True, model)):
        with session_copy(base, d, f"{name}.sonardesk") as s:
            out[name] = run(s, prop, mdl)
emit("labelling", {"frames": args.frames, "operator_model_s": {"manual": T_MANUAL, "confirm": T_CONFIRM}, **out})
