"""`sonardesk segments extract|train|evaluate|classify|live` (and the learned segmenter: cli_segmenter.py)."""

from __future__ import annotations

import sys

from sonardesk.core.errors import InputError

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
        t.add_argument("--model", choices=["svm", "cnn"], default="svm",
                       help="the paper's RBF SVM on features, or the CNN on each segment's patch (+ features)")
        t.add_argument("--inputs", choices=["patch+features", "patch", "features"],
                       help="cnn: what it sees (default patch+features; features with --aracati)")
        t.add_argument("--epochs", type=int, default=60, help="cnn: training epochs")
        t.add_argument("--members", type=int, default=None,
                       help="cnn: an ensemble of this many networks (mean logits; default 3, see core/segments/cnn.py)")
        t.set_defaults(func=fn)
        if name == "train":
            t.add_argument("--out", required=True, help="model file (svm: JSON data; cnn: safetensors; never code)")
            t.add_argument("--store", action="store_true", help="also store it in the session as its latest model")
        else:
            t.add_argument("--held-out", type=float, metavar="FRACTION",
                           help="train on the earlier frames, test on this fraction of later ones (cnn: always; default 0.33)")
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
    from . import cli_drawn, cli_segmenter
    cli_segmenter.register(ss)
    cli_drawn.register(ss)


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


def _cnn_config(args):
    from sonardesk.core.segments.cnn import PRODUCT_MEMBERS, CNNConfig
    return CNNConfig(inputs=args.inputs or ("features" if args.aracati else "patch+features"), epochs=args.epochs,
                     members=getattr(args, "members", None) or PRODUCT_MEMBERS)


def _segment_data(args):
    """Everything either model learns from: patches too, where the segments have frames."""
    from sonardesk.core.segments.features import FEATURE_SETS
    from sonardesk.core.segments.held_out import SegmentData
    names = list(FEATURE_SETS["10d"])
    if args.aracati or (args.inputs == "features"):
        return _segment_data_features(args, names)
    if not args.session:
        raise InputError("give SESSIONS or --aracati DIR")
    from sonardesk.core.batch.training import SESSION_STRIDE
    from sonardesk.core.segments.naming import cnn_training_set
    parts = []
    for k, path in enumerate(args.session):
        with Session.open(path, check=False) as s:
            P, S, X, y, fr, args.learned_from = cnn_training_set(s, names, native=_cnn_config(args).native)
        parts.append((P, S, X, y, fr + k * SESSION_STRIDE))
    n = sum(len(p[3]) for p in parts)
    if n < 4:
        raise InputError(f"{', '.join(args.session)}: only {n} labelled segments; label some first")
    P, S, X, y, fr = (np.concatenate([p[i] for p in parts]) for i in range(5))
    return SegmentData(X, y.astype(str), fr, names, P, S)


def run_train(args) -> int:
    from sonardesk.core.segments.classifier import ClassifierConfig, SegmentClassifier
    if args.model == "cnn":
        from sonardesk.core.segments.held_out import train_model
        from sonardesk.core.segments.naming import save_file
        d = _segment_data(args)
        m = train_model("cnn", d, cnn_config=_cnn_config(args), progress=TextProgress("train"))
        save_file(m, args.out)
        _store(args, m)
        o = getattr(args, "learned_from", None)
        print_json({"model": args.out, "kind": "cnn", "inputs": m.config.inputs, "classes": m.classes,
                    "segments": int(len(d.y)), **({"learned_from": o.describe()} if o is not None and len(args.session) == 1 else {}), "temperature": round(m.temperature, 3), **{k: v for k, v in m.history.items() if k != "epochs"}})
        return 0
    cfg = ClassifierConfig.named(args.features, args.k)
    _, X, y, _ = _dataset(args, list(cfg.features))
    m = SegmentClassifier.train(X, y, cfg, progress=TextProgress("train"))
    m.save(args.out)
    _store(args, m)
    print_json({"model": args.out, "features": list(cfg.features), "gamma": m.gamma, "C": m.C, "cv_score": m.cv_score,
                "classes": m.classes, "segments": int(len(y))})
    return 0


def _store(args, model) -> None:
    if not args.store:
        return
    if len(args.session) != 1:
        raise InputError("--store needs exactly one session")
    from sonardesk.core.segments.pipeline import save_model
    with Session.open(args.session[0]) as s:
        save_model(s, model, f"{args.model}-cli", learned_from=getattr(args, "learned_from", None))


def run_evaluate(args) -> int:
    from sonardesk.core.segments.classifier import ClassifierConfig
    from sonardesk.core.segments.evaluate import evaluate
    cfg = ClassifierConfig.named(args.features, args.k)
    if args.model == "cnn" or args.held_out is not None:
        from sonardesk.core.segments.held_out import held_out
        d = _segment_data(args) if args.model == "cnn" else _segment_data_features(args, list(cfg.features))
        r = held_out(args.model, d, args.held_out or 0.33, svm_config=cfg, cnn_config=_cnn_config(args),
                     progress=TextProgress("train"))
        if not args.json:
            r = {k: r[k] for k in ("model", "train_segments", "test_segments", "train_frames", "test_frames",
                                   "unseen_classes", "hit_rate", "mean_class_hit_rate", "calibration")}
        print_json(r)
        return 0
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


def _segment_data_features(args, names):
    from sonardesk.core.segments.held_out import SegmentData
    _, X, y, frames = _dataset(args, names)
    return SegmentData(X, np.asarray(y), np.asarray(frames), names)


def run_classify(args) -> int:
    from sonardesk.core.segments.naming import load_file, name_session_segments
    m = load_file(args.model)
    with Session.open(args.session) as s:
        rows = s.all_segment_features()
        if not rows:
            raise InputError(f"{args.session}: no segments; run `sonardesk segments extract` first")
        pred, conf = name_session_segments(s, m, rows)
    counts = {c: int(np.sum(pred == c)) for c in m.classes}
    print_json({"segments": len(rows), "predicted": counts, "mean_confidence": float(np.mean(conf))})
    return 0


def run_live(args) -> int:
    from sonardesk.core.io.export import parse_range
    from sonardesk.core.segments.live import LATEST, LiveClassifier
    from sonardesk.core.segments.namer_origin import namer_mismatch
    from sonardesk.core.segments.naming import load_file
    with Session.open(args.session) as s:
        model = load_file(args.model) if args.model else LATEST
        live = LiveClassifier(s, model=model, min_confidence=args.min_confidence)
        if live.model is None:
            raise InputError(f"{args.session}: no segment model in the session; train one or give --model")
        stale = None if args.model else namer_mismatch(s)      # the stored namer names segments of another shape
        if stale:
            print(f"{args.session}: {stale} (sonardesk segments train {args.session} --model cnn --store --out FILE)",
                  file=sys.stderr)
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
           "ms_per_frame_p99": round(float(np.percentile(ms, 99)), 2) if ms else None, **({"namer": stale} if stale else {})}
    if args.json:
        out["per_frame"] = frames
    print_json(out)
    return 0
