"""`sonardesk segments extract|train|evaluate|classify|live`."""

from __future__ import annotations

from sonardesk.core.errors import InputError

import json

import numpy as np

from sonardesk.core.session import Session

from .cli import print_json
from .progress import TextProgress


def register(sub) -> None:
    p = sub.add_parser("segments", help="segment extraction, SVM training and evaluation (segmentation paper)")
    ss = p.add_subparsers(dest="segments_cmd", metavar="SUBCOMMAND", required=True)
    e = ss.add_parser("extract", help="segment and describe every frame of a session")
    e.add_argument("session")
    e.add_argument("--frames", metavar="A:B")
    e.add_argument("--h-peak", type=float)
    e.add_argument("--win-sz", type=int)
    e.add_argument("--d-seg", type=int)
    e.set_defaults(func=run_extract)
    for name, fn, hlp in (("train", run_train, "train the RBF SVM"), ("evaluate", run_evaluate, "hit rates over random splits")):
        t = ss.add_parser(name, help=hlp)
        t.add_argument("session", nargs="*", help="sessions with labelled segments (several: a campaign, DIR/*.sonardesk)")
        t.add_argument("--aracati", metavar="DIR", help="the ARACATI 2014 segment CSVs instead of a session")
        t.add_argument("--features", choices=["2d", "10d", "best"], default="best")
        t.add_argument("--k", type=int, default=10, help="folds of the parameter search")
        t.set_defaults(func=fn)
        if name == "train":
            t.add_argument("--out", required=True, help="model file (JSON, no code)")
        else:
            t.add_argument("--splits", type=int, default=10)
            t.add_argument("--block", type=int, default=20, metavar="FRAMES",
                           help="evaluate: split by blocks of this many frames, each wholly train or test "
                                "(0: random segments as the paper did, optimistic on neighbouring frames)")
            t.add_argument("--json", action="store_true", help="full JSON (default: a summary)")
    c = ss.add_parser("classify", help="classify the segments of a session with a model file")
    c.add_argument("session")
    c.add_argument("--model", required=True)
    c.set_defaults(func=run_classify)
    v = ss.add_parser("live", help="what the live overlay names, frame by frame (headless; nothing is stored)")
    v.add_argument("session")
    v.add_argument("--model", help="model file (default: the session's latest model)")
    v.add_argument("--frames", metavar="A:B")
    v.add_argument("--min-confidence", type=float, default=0.5, help="name a segment only if at least this sure")
    v.add_argument("--json", action="store_true", help="every frame (default: a summary)")
    v.set_defaults(func=run_live)


def _dataset(args, names):
    if bool(args.session) == bool(args.aracati):
        raise InputError("give SESSIONS or --aracati DIR")
    if args.aracati:
        from sonardesk.core.io.aracati import read_aracati
        from sonardesk.core.segments.features import feature_matrix
        a = read_aracati(args.aracati).labelled()
        F = a.features()
        return F, feature_matrix(F, names), a.class_names(), a.frame
    if len(args.session) > 1:
        from sonardesk.core.batch.training import campaign_training_set
        X, y, frames, _ = campaign_training_set(args.session, names)
        return {n: X[:, i] for i, n in enumerate(names)}, X, y, frames
    from sonardesk.core.segments.pipeline import labelled_training_set, training_frames
    (path,) = args.session
    with Session.open(path) as s:
        X, y, _ = labelled_training_set(s, names)
        frames = training_frames(s)
    if len(y) < 4:
        raise InputError(f"{path}: only {len(y)} labelled segments; label some first")
    return {n: X[:, i] for i, n in enumerate(names)}, X, y, frames


def run_extract(args) -> int:
    from dataclasses import replace
    from sonardesk.core.io.export import parse_range
    from sonardesk.core.segments.pipeline import extract, params_for_session
    with Session.open(args.session) as s:
        p = params_for_session(s)
        kw = {k: v for k, v in (("h_peak", args.h_peak), ("win_sz", args.win_sz), ("d_seg", args.d_seg)) if v is not None}
        p = replace(p, **kw) if kw else p
        print_json(extract(s, parse_range(args.frames, len(s)), p, progress=TextProgress("segments")))
    return 0


def run_train(args) -> int:
    from sonardesk.core.segments.classifier import ClassifierConfig, SegmentClassifier
    cfg = ClassifierConfig.named(args.features, args.k)
    _, X, y, _ = _dataset(args, list(cfg.features))
    m = SegmentClassifier.train(X, y, cfg, progress=TextProgress("train"))
    m.save(args.out)
    print_json({"model": args.out, "features": list(cfg.features), "gamma": m.gamma, "C": m.C, "cv_score": m.cv_score,
                "classes": m.classes, "segments": int(len(y))})
    return 0


def run_evaluate(args) -> int:
    from sonardesk.core.segments.classifier import ClassifierConfig
    from sonardesk.core.segments.evaluate import evaluate
    cfg = ClassifierConfig.named(args.features, args.k)
    from sonardesk.core.segments.evaluate import time_blocks
    F, _, y, frames = _dataset(args, list(cfg.features))
    groups = None if args.block == 0 else time_blocks(frames, args.block)
    r = evaluate(F, y, cfg, splits=args.splits, progress=TextProgress("evaluate"), groups=groups)
    if not args.json:
        r = {"features": args.features, "splits": r["splits"], "split_by": r["split_by"],
             "excluded_classes": r["excluded_why"], "hit_rate": r["hit_rate"],
             "overfitting_test": r["overfitting_test"]}
    print_json(r)
    return 0


def run_classify(args) -> int:
    from sonardesk.core.segments.classifier import SegmentClassifier
    from sonardesk.core.segments.features import feature_matrix
    m = SegmentClassifier.load(args.model)
    with Session.open(args.session) as s:
        rows = s.all_segment_features()
        if not rows:
            raise InputError(f"{args.session}: no segments; run `sonardesk segments extract` first")
        X = feature_matrix([json.loads(r[2]) for r in rows], list(m.config.features))
        pred, conf = m.predict_with_confidence(X)
    counts = {c: int(np.sum(pred == c)) for c in m.classes}
    print_json({"segments": len(rows), "predicted": counts, "mean_confidence": float(np.mean(conf))})
    return 0


def run_live(args) -> int:
    from sonardesk.core.io.export import parse_range
    from sonardesk.core.segments.classifier import SegmentClassifier
    from sonardesk.core.segments.live import LATEST, LiveClassifier
    with Session.open(args.session) as s:
        model = SegmentClassifier.load(args.model) if args.model else LATEST
        live = LiveClassifier(s, model=model, min_confidence=args.min_confidence)
        if live.model is None:
            raise InputError(f"{args.session}: no segment model in the session; train one or give --model")
        frames, ms, counts = [], [], {}
        for i in parse_range(args.frames, len(s)):
            r = live.classify(int(i))
            ms.append(r.compute_ms)
            named = [c for c in r.classes if c is not None]
            for c in named:
                counts[c] = counts.get(c, 0) + 1
            frames.append({"frame": int(i), "segments": len(r.segments),
                           "objects": [{"class": c, "confidence": round(float(p), 3), "range_m": round(g.features["range"], 2),
                                        "bearing_deg": round(float(np.degrees(g.features["bearing"])), 2)}
                                       for g, c, p in zip(r.segments, r.classes, r.confidence) if c is not None]})
    out = {"frames": len(frames), "named": counts, "ms_per_frame_median": round(float(np.median(ms)), 2) if ms else None,
           "ms_per_frame_p99": round(float(np.percentile(ms, 99)), 2) if ms else None}
    if args.json:
        out["per_frame"] = frames
    print_json(out)
    return 0
