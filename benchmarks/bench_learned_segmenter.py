"""The learned segmenter against the peak rule on the real ARIS watertank frames (JSON):

1. Object recall and segment precision per class on frames the network never saw: trained on the first
   half of the 600 frames (its last 15 % pick the epoch and threshold), both segmenters scored on the
   second half (core/segments/segmenter_eval.py, the same definitions as bench_watertank.py).
2. Naming on top of each segmenter: segments labelled from the masks (majority class, >= half on
   objects), the SVM, the CNN and a CNN ensemble trained on the earlier frames and tested on the later
   ones (the last third by default, as bench_watertank.py; the segmenter never saw them either).
3. Time per frame on one core: learned segmentation, + description, + CNN naming.

    .venv/bin/python benchmarks/bench_learned_segmenter.py [--frames 600] [--epochs 80] [--width 8] [--seeds 1] [--members 3]
        [--save-segmenter SEG.safetensors] [--size-rule margin|largest-size] [--compare-size-rules] [--namer-threshold-delta D]
    .venv/bin/python benchmarks/bench_learned_segmenter.py --segmenter SEG.safetensors --skip-naming --time-frames 200
        (time only, of a stored segmenter, on a quiet machine)
    .venv/bin/python benchmarks/bench_learned_segmenter.py --segmenter SEG.safetensors --ablation-seeds 5 --ablation-only
        (one naming network per seed, box view alone or with the native view, best epoch or refit)
    .venv/bin/python benchmarks/bench_learned_segmenter.py --from-labels --draw-missed [--label-share 0.8] [--split-loose [--traced-cuts]]
        --seeds 1 --skip-naming --no-peak-rule (taught by a stand-in operator; --name-from-labels: the namers too)
"""

import argparse
from dataclasses import replace
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=600)
ap.add_argument("--epochs", type=int, default=80)
ap.add_argument("--width", type=int, default=8)
ap.add_argument("--seeds", type=int, default=1, help="train this many segmenters (seeds F..F+N-1); figures per seed")
ap.add_argument("--first-seed", type=int, default=0, help="F: the first segmenter seed (named, timed and saved)")
ap.add_argument("--naming-epochs", type=int, default=60)
ap.add_argument("--naming-test-fraction", type=float, default=0.33, help="later fraction of the frames the namers are tested on")
ap.add_argument("--members", type=int, default=3, help="also a CNN ensemble of this many (0: none)")
ap.add_argument("--skip-naming", action="store_true", help="segmentation and time only")
ap.add_argument("--no-peak-rule", action="store_true", help="name the learned segments only (not the peak rule's too)")
ap.add_argument("--threads", type=int, default=2, help="torch threads for training (timing is always one)")
ap.add_argument("--range-step", type=int, default=None, help="the network's range averaging (default: SegmenterConfig's)")
ap.add_argument("--save-segmenter", help="write the first seed's segmenter here")
ap.add_argument("--size-rule", default="margin", choices=("margin", "largest-size"), help="the threshold search's rule")
ap.add_argument("--compare-size-rules", action="store_true",
                help="the first seed's network also with the threshold and size the margin rule picks on the same validation frames")
ap.add_argument("--segmenter", help="time this stored segmenter instead of training one (no segmentation figures)")
ap.add_argument("--time-frames", type=int, default=100, help="frames timed (from the middle of the set)")
ap.add_argument("--temporal-vote", action="store_true",
                help="also name each held-out segment by its mean log-probability with the segments near it in the frames before")
ap.add_argument("--ablation-seeds", type=int, default=0,
                help="also one naming network per seed with and without the native view and the refit (0: none)")
ap.add_argument("--ablation-only", action="store_true", help="with --ablation-seeds: skip the SVM, CNN and ensemble figures")
ap.add_argument("--vote-radius", type=float, default=12.0, help="polar pixels between centroids for --temporal-vote")
ap.add_argument("--native", type=int, default=None, help="the CNN's native-scale window in frame pixels (default: CNNConfig's; 0: none)")
ap.add_argument("--from-labels", action="store_true",
                help="teach the segmenter from labelled segments, not masks: the peak rule's segments of the training "
                     "frames labelled from the masks (majority class, at least half on objects), as an operator would")
ap.add_argument("--draw-missed", action="store_true",
                help="with --from-labels: also draw an outline round each training-frame object no labelled segment "
                     "found (core/segments/drawn.py), labelled with its class, as an operator would with Edit > Draw")
ap.add_argument("--label-share", type=float, default=0.5,
                help="with --from-labels: label a peak-rule segment only when at least this share of its pixels lies "
                     "on its object (0.5: the majority rule; higher: a careful operator who leaves loose segments "
                     "unlabelled and, with --draw-missed, outlines their objects instead)")
ap.add_argument("--label-cover", type=float, default=0.0,
                help="with --draw-missed: also outline an object whose pixels the labelled segments cover less "
                     "than this share of (0: only the objects no labelled segment found)")
ap.add_argument("--split-loose", action="store_true", help="with --from-labels: the operator also splits (K) loose "
                "unlabelled segments, labels the tight part and deletes the rest (benchmarks/_operator_cuts.py)")
ap.add_argument("--traced-cuts", action="store_true", help="with --split-loose: the operator drags each cut along "
                "the object's edge (K and a drag) instead of clicking a straight line, straight only where no edge traces")
ap.add_argument("--namer-threshold-delta", type=float, default=0.0, help="the namers also learn from the learned segmenter's "
                "segments at its threshold +-D on their training frames (benchmarks/_namer_variants.py; 0: none)")
ap.add_argument("--name-from-labels", action="store_true",
                help="with --from-labels: train the namers on what the stand-in operator labelled and outlined (the "
                     "session's labelled segments, first half) instead of the protocol's mask-labelled segments, and "
                     "test them on the learned segmenter's segments of the last third; beside namers trained on the "
                     "learned segmenter's segments of the same frames")
ap.add_argument("--compare-engines", action="store_true",
                help="time the networks in OpenCV's DNN engine and in TorchScript, frame by frame in turn")
ap.add_argument("--no-refit", action="store_true", help="the CNN keeps its best held-back epoch instead of training again on every segment")
args = ap.parse_args()

import cv2  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(args.threads)
from sonardesk.core.io import import_folder  # noqa: E402
from sonardesk.core.segments.cnn import CNNConfig  # noqa: E402

NATIVE = CNNConfig().native if args.native is None else args.native
BASE_CNN = CNNConfig(native=NATIVE, refit=CNNConfig().refit and not args.no_refit)
from sonardesk.core.segments.features import FEATURE_SETS, describe_all, feature_matrix  # noqa: E402
from sonardesk.core.segments.evaluate import hit_rates  # noqa: E402
from sonardesk.core.segments.held_out import SegmentData, _images, held_out, split_by_frame, train_model  # noqa: E402
from sonardesk.core.segments.learned import SegmenterConfig  # noqa: E402
from sonardesk.core.segments.naming import name_segments  # noqa: E402
from sonardesk.core.segments.patches import cut_patches  # noqa: E402
from sonardesk.core.segments.recall import mask_class  # noqa: E402
from sonardesk.core.segments.segmenter import PeakSegmenter  # noqa: E402
from sonardesk.core.segments.segmenter_eval import class_names, evaluate_segmenters  # noqa: E402
from sonardesk.core.segments.segmenters import masked_frames, training_data  # noqa: E402
from sonardesk.core.segments.pipeline import params_for_session  # noqa: E402
from sonardesk.core.session import Session  # noqa: E402

here = os.path.dirname(os.path.abspath(__file__))
data = os.path.join(here, "..", "..", "shared", "data")
out: dict = {"config": vars(args)}


def brief(d):
    return {"object_recall": d["object_recall"], "segment_precision": d["segment_precision"], "objects": d["objects"],
            "segments": d["segments"], "per_class": {k: {"recall": v["recall"], "objects": v["objects"], "missed": v["missed"]}
                                                     for k, v in d["per_class"].items()}}


def naming_data(s, frames, images, masks, seg, names_map):
    """Segments of each frame labelled from its mask, as SegmentData (patches + 10D)."""
    P, S, F, y, fr, C = [], [], [], [], [], []
    for i, im, m in zip(frames, images, masks):
        keep = []
        for g in seg(im):
            k = mask_class(m, g.bins, g.beams)
            if k is not None:
                keep.append((g, names_map[k]))
        if keep:
            desc = describe_all(s.frames[i], [g for g, _ in keep])
            p_, s_ = cut_patches(im, ((g.bbox, g.mask_patch()) for g, _ in keep), native=NATIVE)
            P.append(p_)
            S.append(s_)
            F += desc
            y += [c for _, c in keep]
            fr += [i] * len(keep)
            C += [(float(np.mean(g.bins)), float(np.mean(g.beams))) for g, _ in keep]
    names = list(FEATURE_SETS["10d"])
    y = np.array(y)
    cls, cnt = np.unique(y, return_counts=True)
    ok = np.isin(y, cls[cnt >= 8])
    return (SegmentData(feature_matrix(F, names)[ok], y[ok], np.array(fr)[ok], names, np.concatenate(P)[ok], np.concatenate(S)[ok]),
            np.array(C)[ok])


def operator_naming(s, frames, images, masks, seg, names_map, cnn_cfg, test_fraction):
    """Namers taught by the operator's work alone (labelled segments and outlines of the first half),
    tested on the learned segmenter's segments of the last frames, named from the masks."""
    from sonardesk.core.segments.held_out import predict
    from sonardesk.core.segments.pipeline import frame_segments
    cname = {c.id: c.name for c in s.classes()}
    P, S, F, y, fr = [], [], [], [], []
    for i, im in zip(frames, images):
        labels = s.segment_labels(i)
        segs = [g for g in frame_segments(s, i) if g.id in labels]
        if segs:
            p_, s_ = cut_patches(im, ((g.bbox, g.mask) for g in segs), native=NATIVE)
            P.append(p_)
            S.append(s_)
            F += [g.features for g in segs]
            y += [cname[labels[g.id][0]] for g in segs]
            fr += [i] * len(segs)
    names = list(FEATURE_SETS["10d"])
    taught = SegmentData(feature_matrix(F, names), np.array(y), np.array(fr), names, np.concatenate(P), np.concatenate(S))
    # the operator's classes carried to the learned segmenter's own segments of the same frames: each takes
    # the class of the labelled pixels it lies on at least half (the masks are not looked at)
    by_name = {v: k for k, v in names_map.items()}
    lab_masks = []
    for i, m in zip(frames, masks):
        lm = np.zeros(m.shape, np.int64)
        labels = s.segment_labels(i)
        for g in frame_segments(s, i):
            if g.id in labels and i <= max(fr):
                lm[g.pixels()] = by_name.get(cname[labels[g.id][0]], 0)
        lab_masks.append(lm)
    k_op = [k for k, i in enumerate(frames) if i <= max(fr)]
    carried, _ = naming_data(s, [frames[k] for k in k_op], [images[k] for k in k_op], [lab_masks[k] for k in k_op],
                             seg, names_map)
    # what the app's Train classifier learns from, with this segmenter chosen (core/segments/carried_labels.py)
    from sonardesk.core.segments.learned import KIND
    from sonardesk.core.segments.naming import cnn_training_set
    from sonardesk.core.segments.segmenters import choose
    choose(s, "learned", s.add_model(KIND, "learned segmenter", {"threshold": seg.threshold, "min_px": seg.min_px},
                                     seg.to_bytes()))
    P_, S_, X_, y_, f_, _ = cnn_training_set(s, names, native=NATIVE)
    app = SegmentData(X_, y_.astype(str), f_, names, P_, S_)
    D, _ = naming_data(s, frames, images, masks, seg, names_map)
    tr, te = split_by_frame(D.frames, test_fraction)
    test = D.take(te)
    same = D.take(tr[D.frames[tr] <= max(fr)])
    res = {"test_segments": int(len(te)), "test_frames": [int(test.frames.min()), int(test.frames.max())]}
    for label, d in (("operator_labels_and_outlines", taught), ("operator_classes_carried_to_learned_segments", carried),
                     ("the_apps_cnn_training_set", app), ("learned_segments_same_frames", same)):
        res[label] = {"train_segments": int(len(d.y)), "train_frames": [int(d.frames.min()), int(d.frames.max())]}
        for kind, cfg in (("svm", None), ("cnn", cnn_cfg), ("cnn_ensemble", replace(cnn_cfg, members=args.members))):
            m = train_model("svm" if cfg is None else "cnn", d, cnn_config=cfg)
            pred, _ = predict(m, test)
            classes = sorted(set(test.y.tolist()))
            hr = hit_rates(test.y, pred, classes)
            res[label][kind] = {"mean_per_class": round(float(np.nanmean([hr[c] for c in classes])), 3),
                                "all": round(float(np.mean(pred == test.y)), 3), "per_class": hr}
    return res


def ablation(D, cfg, test_fraction, seeds):
    """One naming network per seed, held out as above: the box view alone or with the native view, each
    keeping its best held-back epoch or refit on every training segment (mean per class over seeds)."""
    out = {}
    for name, native, refit in (("box_best_epoch", 0, False), ("box_refit", 0, True),
                                ("box_native_best_epoch", NATIVE, False), ("box_native_refit", NATIVE, True)):
        if native == 0 and name.startswith("box_native"):
            continue                                  # --native 0: the patches were cut without the native view
        d = D if native else SegmentData(D.X, D.y, D.frames, D.names, D.patches[:, :2], D.scale)
        r = [held_out("cnn", d, test_fraction, cnn_config=replace(cfg, native=native, refit=refit, seed=k)) for k in range(seeds)]
        mc = [x["mean_class_hit_rate"] for x in r]
        al = [x["hit_rate"]["all"] for x in r]
        out[name] = {"mean_per_class": [round(v, 3) for v in mc], "median": round(float(np.median(mc)), 3),
                     "all_segments": [round(v, 3) for v in al]}
    return out


def temporal_vote(D, C, test_fraction, cfg, looks=(0, 2, 5, 10), radius_px=12.0):
    """Held-out naming where each segment takes the mean log-probability of itself and of the nearest
    segment (centroid within radius_px, polar pixels) in each of the `k` frames before it: causal, so
    a live dive could do the same. The model is trained once on the earlier frames."""
    tr, te = split_by_frame(D.frames, test_fraction)
    m = train_model("cnn", D.take(tr), cnn_config=cfg)
    Dt, Ct = D.take(te), C[te]
    cols = [Dt.names.index(n) for n in m.config.features]
    L = np.log(np.clip(m.predict_proba(*_images(Dt), Dt.X[:, cols]), 1e-9, 1))
    classes = np.asarray(m.classes)
    yt = Dt.y
    present = sorted(set(yt.tolist()))
    by_frame = {}
    for j, f in enumerate(Dt.frames):
        by_frame.setdefault(int(f), []).append(j)
    out = {}
    for k in looks:
        pred = []
        for j, f in enumerate(Dt.frames):
            acc, n = L[j].copy(), 1
            for g in range(int(f) - k, int(f)):
                cand = by_frame.get(g, [])
                if cand:
                    d = np.linalg.norm(Ct[cand] - Ct[j], axis=1)
                    q = int(np.argmin(d))
                    if d[q] <= radius_px:
                        acc += L[cand[q]]
                        n += 1
            pred.append(classes[int(np.argmax(acc / n))])
        hr = hit_rates(yt, np.array(pred), present)
        out[f"frames_before_{k}"] = {"mean_per_class": round(float(np.nanmean([hr[c] for c in present])), 3),
                                     "all": round(float(np.mean(np.array(pred) == yt)), 3),
                                     "per_class": {c: round(float(v), 3) for c, v in hr.items()}}
    return out


with tempfile.TemporaryDirectory() as d:
    path = os.path.join(d, "wt.sonardesk")
    import_folder(os.path.join(data, "watertank-fls"), path, limit=args.frames)
    with Session.open(path) as s:
        runs = []
        from dataclasses import replace as _replace
        if args.from_labels:
            from sonardesk.core.segments.pipeline import ensure_frame_segments
            from sonardesk.core.session import AddClass, LabelSegments, LabelSource
            mf = masked_frames(s)
            names = class_names(s)
            _, mks = training_data(s, mf[: len(mf) // 2])
            by_class: dict = {}
            for i, m in zip(mf[: len(mf) // 2], mks):
                for g in ensure_frame_segments(s, i):
                    k = mask_class(m, *g.pixels())
                    if k is not None and (args.label_share <= 0.5 or np.mean(m[g.pixels()] == k) >= args.label_share):
                        by_class.setdefault(names.get(k, "object"), []).append(g.id)
            for name, ids in by_class.items():
                if s.class_by_name(name) is None:
                    s.commands.push(AddClass(name, "#ffffff"))
                s.commands.push(LabelSegments(ids, s.class_by_name(name).id, LabelSource.IMPORTED))
            out["labels_taught"] = {k: len(v) for k, v in by_class.items()}
            if args.split_loose:
                from _operator_cuts import split_loose_segments
                out["split_loose"] = split_loose_segments(s, mf[: len(mf) // 2], mks, names, max(args.label_share, 0.5),
                                                          traced=args.traced_cuts)
            if args.draw_missed:
                from sonardesk.core.segments.drawn import draw_segment, outline_round
                from sonardesk.core.segments.pipeline import frame_segments
                from sonardesk.core.segments.recall import _hits, mask_objects
                drawn, failed, t_draw = {}, 0, []
                for i, m in zip(mf[: len(mf) // 2], mks):
                    labelled = s.segment_labels(i)
                    segs = [g for g in frame_segments(s, i) if g.id in labelled]
                    lab = np.zeros(m.shape, np.int32)
                    for k, g in enumerate(segs, 1):
                        lab[g.pixels()] = k
                    for c, obj in mask_objects(m):
                        if _hits(lab, obj, 0.3)[0] and np.mean(lab[obj] > 0) >= args.label_cover:
                            continue
                        name = names.get(c, "object")
                        if s.class_by_name(name) is None:
                            s.commands.push(AddClass(name, "#ffffff"))
                        t1 = time.perf_counter()
                        try:
                            sid = draw_segment(s, i, outline_round(s.frames[i], obj))
                        except Exception:
                            failed += 1
                            continue
                        t_draw.append((time.perf_counter() - t1) * 1e3)
                        s.commands.push(LabelSegments([sid], s.class_by_name(name).id))
                        drawn[name] = drawn.get(name, 0) + 1
                out["outlines_drawn"] = {"per_class": drawn, "total": sum(drawn.values()), "failed": failed,
                                         "store_ms_median": round(float(np.median(t_draw)), 2) if t_draw else None}
        from sonardesk.core.segments.learned import LearnedSegmenter
        for seed in range(args.first_seed, args.first_seed + (0 if args.segmenter else args.seeds)):
            t0 = time.perf_counter()
            cfg = SegmenterConfig(width=args.width, epochs=args.epochs, seed=seed, size_rule=args.size_rule)
            if args.range_step is not None:
                cfg = _replace(cfg, range_step=args.range_step)
            r = evaluate_segmenters(s, 0.5, cfg, source="labels" if args.from_labels else "masks")
            model = r.pop("model")
            runs.append({"seed": seed, "train_seconds": round(time.perf_counter() - t0, 1), "threshold": model.threshold,
                         "min_px": model.min_px, "validation": r["learned"]["validation"], "learned": brief(r["learned"])})
            if seed == args.first_seed:
                out["split"] = {k: r[k] for k in ("train_frames", "test_frames", "n_train", "n_test")}
                out["peak_rule"] = brief(r["peak_rule"])
                best = model
        if args.segmenter:
            best = LearnedSegmenter.load(args.segmenter)
            out["segmenter"] = {"file": args.segmenter, "config": vars(best.config), "trained_on": best.trained_on}
        else:
            out["learned_runs"] = runs
            rec = [x["learned"]["object_recall"] for x in runs]
            pre = [x["learned"]["segment_precision"] for x in runs]
            out["learned_median"] = {"object_recall": float(np.median(rec)), "segment_precision": float(np.median(pre))}
            if args.save_segmenter:
                best.save(args.save_segmenter)
        variants = [("learned", best)]
        if args.compare_size_rules and not args.segmenter:
            # one network, two picks of (threshold, min_px) on its own validation frames: the rules compared
            # without the run-to-run variation of training
            from sonardesk.core.segments.learned import choose_threshold
            from sonardesk.core.segments.recall import object_scores
            mf = masked_frames(s)
            ims, mks = training_data(s, mf)
            v0, v1 = best.trained_on["val_frames"]
            va = [k for k, f in enumerate(mf) if v0 <= f <= v1]
            probs = [best.probability(ims[k]) for k in va]
            cut = int(round(len(mf) * 0.5))
            out["size_rules"] = {}
            for rule in ("largest-size", "margin"):
                thr, mp, sv = choose_threshold(probs, [mks[k] for k in va], best.config.target_recall,
                                               best.config.target_precision, rule=rule)
                seg = LearnedSegmenter(best.config, best.net, thr, mp, best.history, best.trained_on)
                held = object_scores([(seg(ims[k]), mks[k]) for k in range(cut, len(mf))])
                out["size_rules"][rule] = {"threshold": thr, "min_px": mp, "validation": sv, "held_out": held}
                if rule != best.config.size_rule:
                    variants.append((f"learned_{rule}_rule", seg))

        # 2. naming on each segmenter's segments, held out by frame (the same split)
        frames = masked_frames(s)
        images, masks = training_data(s, frames)
        names_map = class_names(s)
        cnn_cfg = replace(BASE_CNN, epochs=args.naming_epochs)
        n = len(frames)
        test_fraction = args.naming_test_fraction
        out["naming"] = {"test_fraction": test_fraction,
                         "note": "the segmenter trained on the first half; the namers on the frames before the test fraction"}
        timing_data = None
        peak = () if args.no_peak_rule else (("peak_rule", PeakSegmenter(params_for_session(s))),)
        if args.name_from_labels and not args.skip_naming:
            out["naming_from_operator"] = operator_naming(s, frames, images, masks, best, names_map, cnn_cfg, test_fraction)
        for label, seg in () if args.skip_naming or args.name_from_labels else (*peak, *variants):
            D, C = naming_data(s, frames, images, masks, seg, names_map)
            if args.namer_threshold_delta and label == "learned":
                from _namer_variants import with_threshold_variants
                D, n_extra = with_threshold_variants(D, s, frames, images, masks, seg, names_map, args.namer_threshold_delta,
                                                     test_fraction, lambda i, im, gs: (describe_all(s.frames[i], gs), *cut_patches(
                                                         im, ((g.bbox, g.mask_patch()) for g in gs), native=NATIVE)))
                out["naming"]["threshold_variants"] = {"delta": args.namer_threshold_delta, "extra_training_segments": n_extra}
            if args.ablation_seeds:
                out.setdefault("ablation", {})[label] = ablation(D, cnn_cfg, test_fraction, args.ablation_seeds)
                if args.ablation_only:
                    continue
            sv = held_out("svm", D, test_fraction)
            cn = held_out("cnn", D, test_fraction, cnn_config=cnn_cfg)
            out["naming"][label] = {"segments": int(len(D.y)), "test_segments": cn["test_segments"],
                                    "svm": {"mean_per_class": round(sv["mean_class_hit_rate"], 3), "per_class": sv["hit_rate"]},
                                    "cnn": {"mean_per_class": round(cn["mean_class_hit_rate"], 3), "per_class": cn["hit_rate"]}}
            kinds = [("svm", sv), ("cnn", cn)]
            if args.members > 1:
                from dataclasses import replace as _r
                en = held_out("cnn", D, test_fraction, cnn_config=_r(cnn_cfg, members=args.members))
                out["naming"][label]["cnn_ensemble"] = {"members": args.members, "mean_per_class": round(en["mean_class_hit_rate"], 3),
                                                        "per_class": en["hit_rate"]}
                kinds.append(("cnn_ensemble", en))
            for k, h in kinds:
                cm = np.array(h["confusion"]["matrix"])
                out["naming"][label][k]["all"] = round(float(np.trace(cm) / max(cm.sum(), 1)), 3)
                out["naming"][label][k]["confusion"] = h["confusion"]     # rows: the mask's class, columns: the name given
            if args.temporal_vote:
                out["naming"][label]["temporal_vote"] = temporal_vote(
                    D, C, test_fraction, _replace(cnn_cfg, members=max(args.members, 1)), radius_px=args.vote_radius)
            if label == "learned":
                timing_data = D

        # short CNNs on the learned segments, for their time only (one network, and the ensemble)
        if timing_data is None:
            timing_data = naming_data(s, frames[: n // 2], images[: n // 2], masks[: n // 2], best, names_map)[0]
        cnn = train_model("cnn", timing_data, cnn_config=replace(BASE_CNN, epochs=2))
        ens = train_model("cnn", timing_data, cnn_config=replace(BASE_CNN, epochs=2, members=args.members)) if args.members > 1 else None

        # 3. time per frame on one core (with --compare-engines: each engine's copies, frame by frame in turn)
        torch.set_num_threads(1)
        cv2.setNumThreads(1)
        from sonardesk.core.segments.cnn import SegmentCNN
        engines = ["auto", "torch"] if args.compare_engines else [os.environ.get("SONARDESK_INFERENCE", "auto")]
        copies = {}
        for e in engines:      # fresh copies made with the engine chosen (the networks are made on first use)
            os.environ["SONARDESK_INFERENCE"] = e
            g0 = LearnedSegmenter.from_bytes(best.to_bytes())
            c0 = SegmentCNN.from_bytes(cnn.to_bytes())
            e0 = SegmentCNN.from_bytes(ens.to_bytes()) if ens is not None else None
            im0 = images[n // 2]
            for m in (c0, e0):
                if m is not None and g0(im0):
                    name_segments(m, im0, g0(im0), describe_all(s.frames[frames[n // 2]], g0(im0)))
            copies[e] = (g0, c0, e0)
        T = {e: {k: [] for k in ("seg", "desc", "name", "ens", "n")} for e in engines}
        for k in range(n // 2, min(n, n // 2 + args.time_frames)):
            i, im = frames[k], images[k]
            for e in engines:
                g_, c_, e_ = copies[e]
                t = time.perf_counter()
                g = g_(im)
                T[e]["seg"].append((time.perf_counter() - t) * 1e3)
                T[e]["n"].append(len(g))
                t = time.perf_counter()
                desc = describe_all(s.frames[i], g)
                T[e]["desc"].append((time.perf_counter() - t) * 1e3)
                t = time.perf_counter()
                if g:
                    name_segments(c_, im, g, desc)
                T[e]["name"].append((time.perf_counter() - t) * 1e3)
                if e_ is not None:
                    t = time.perf_counter()
                    if g:
                        name_segments(e_, im, g, desc)
                    T[e]["ens"].append((time.perf_counter() - t) * 1e3)

        def timing(t, seg_copy):
            tot = np.add(np.add(t["seg"], t["desc"]), t["name"])
            return {"engine": seg_copy.engine, "polar_frame": list(images[n // 2].shape),
                    "learned_segmentation": round(float(np.median(t["seg"])), 2),
                    "description": round(float(np.median(t["desc"])), 2), "cnn_naming": round(float(np.median(t["name"])), 2),
                    "total": round(float(np.median(tot)), 2), "total_p90": round(float(np.percentile(tot, 90)), 2),
                    "cnn_ensemble_naming": round(float(np.median(t["ens"])), 2) if t["ens"] else None,
                    "total_with_ensemble": round(float(np.median(np.add(np.add(t["seg"], t["desc"]), t["ens"]))), 2) if t["ens"] else None,
                    "frames_timed": len(t["seg"]), "segments_per_frame_median": float(np.median(t["n"]))}
        out["time_one_core_ms"] = timing(T[engines[0]], copies[engines[0]][0])
        if args.compare_engines:
            out["time_one_core_ms_torch"] = timing(T["torch"], copies["torch"][0])
emit("learned_segmenter", out)
