"""`sonardesk segments train-segmenter|segmenter|evaluate-segmenter`: the learned segmenter beside the peak rule."""

from __future__ import annotations

import sys

from sonardesk.core.session import Session

from .cli import print_json
from .progress import TextProgress


def register(ss) -> None:
    t = ss.add_parser("train-segmenter", help="train the learned segmenter (U-Net) on the session's object masks")
    t.add_argument("session")
    t.add_argument("--frames", metavar="A:B", help="masked (or labelled) frames to train on (default: all)")
    t.add_argument("--from", dest="source", choices=("masks", "labels"), default="masks",
                   help="masks: the session's per-pixel object masks; labels: masks made from the segments a person "
                        "labelled (every other pixel of those frames background)")
    _config_args(t)
    t.add_argument("--out", help="also write it to this file (safetensors; never code)")
    t.add_argument("--use", action="store_true", help="make it the session's segmenter")
    t.set_defaults(func=run_train_segmenter)
    c = ss.add_parser("segmenter", help="show or choose the session's segmenter (peak rule or learned)")
    c.add_argument("session")
    c.add_argument("kind", nargs="?", choices=["peak", "learned"])
    c.add_argument("--model-id", type=int, help="learned: which stored segmenter (default: the newest)")
    c.add_argument("--file", help="learned: store this segmenter file in the session and use it")
    c.set_defaults(func=run_segmenter)
    e = ss.add_parser("evaluate-segmenter", help="peak rule against a learned segmenter on later frames it never saw")
    e.add_argument("session")
    e.add_argument("--held-out", type=float, default=0.5, metavar="FRACTION", help="later fraction of the masked frames tested")
    _config_args(e)
    e.add_argument("--json", action="store_true", help="full JSON (default: a summary)")
    e.set_defaults(func=run_evaluate_segmenter)


def _config_args(p) -> None:
    p.add_argument("--epochs", type=int, default=80)
    p.add_argument("--width", type=int, default=8, help="channels at full resolution")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--range-step", type=int, default=None, metavar="BINS",
                   help="range bins the network averages into one row (default: SegmenterConfig's, 3)")


def _config(args):
    from dataclasses import replace

    from sonardesk.core.segments.learned import SegmenterConfig
    cfg = SegmenterConfig(width=args.width, epochs=args.epochs, seed=args.seed)
    return cfg if args.range_step is None else replace(cfg, range_step=args.range_step)


def run_train_segmenter(args) -> int:
    from sonardesk.core.io.export import parse_range
    from sonardesk.core.segments.segmenters import choose, labelled_frames, masked_frames, train_segmenter
    with Session.open(args.session) as s:
        frames = labelled_frames(s) if args.source == "labels" else masked_frames(s)
        if args.frames:
            keep = set(parse_range(args.frames, len(s)))
            frames = [i for i in frames if i in keep]
        seg, mid = train_segmenter(s, frames, _config(args), progress=TextProgress("train"), source=args.source)
        if args.out:
            seg.save(args.out)
        if args.use:
            choose(s, "learned", mid)
            _say_if_namer_stale(s, args.session)
        print_json({"model_id": mid, "file": args.out, "in_use": bool(args.use), "threshold": seg.threshold,
                    "min_px": seg.min_px, "trained_on": seg.trained_on, "validation": seg.history[-1] if seg.history else None})
    return 0


def run_segmenter(args) -> int:
    from sonardesk.core.segments.learned import KIND, LearnedSegmenter
    from sonardesk.core.segments.namer_origin import namer_mismatch
    from sonardesk.core.segments.segmenters import choose, describe_choice
    with Session.open(args.session) as s:
        mid = args.model_id
        if args.file:
            seg = LearnedSegmenter.load(args.file)
            mid = s.add_model(KIND, f"learned segmenter ({args.file})", {"threshold": seg.threshold, "min_px": seg.min_px,
                                                                          "trained_on": seg.trained_on}, seg.to_bytes())
        if args.kind or args.file:
            choose(s, args.kind or "learned", mid)
        stale = namer_mismatch(s)
        print_json({"segmenter": describe_choice(s),
                    "stored": [{"id": m.id, "name": m.name, "threshold": m.params.get("threshold")} for m in s.models(KIND)],
                    **({"namer": stale} if stale else {})})
        if args.kind or args.file:
            _say_if_namer_stale(s, args.session)
    return 0


def _say_if_namer_stale(s: Session, where: str) -> None:
    """After the segmenter changed: one line on stderr where the CNN namer learned from other segments."""
    from sonardesk.core.segments.namer_origin import namer_mismatch
    stale = namer_mismatch(s)
    if stale:
        print(f"{where}: {stale} (sonardesk segments train {where} --model cnn --store --out FILE)", file=sys.stderr)


def run_evaluate_segmenter(args) -> int:
    from sonardesk.core.segments.segmenter_eval import evaluate_segmenters
    with Session.open(args.session) as s:
        r = evaluate_segmenters(s, args.held_out, _config(args), progress=TextProgress("train"))
    r.pop("model")
    if not args.json:
        def brief(d):
            return {"object_recall": d["object_recall"], "segment_precision": d["segment_precision"],
                    "per_class_recall": {k: v["recall"] for k, v in d["per_class"].items()}}
        r = {k: r[k] for k in ("train_frames", "test_frames", "time_ms")} | {"peak_rule": brief(r["peak_rule"]),
                                                                           "learned": brief(r["learned"])}
    print_json(r)
    return 0
