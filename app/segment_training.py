"""Training the segment classifier from the GUI: a worker with progress and cancel, then the results
(per-class hit rates, confusion matrix, 2D decision regions)."""

from __future__ import annotations

from sonardesk.core.errors import InputError

import numpy as np
from PySide6 import QtWidgets

from sonardesk.core.segments.classifier import ClassifierConfig, SegmentClassifier
from sonardesk.core.segments.evaluate import evaluate
from sonardesk.core.segments.evaluate import time_blocks
from sonardesk.core.segments.pipeline import labelled_training_set, save_model, training_frames
from sonardesk.core.segments.semantic_map import build_semantic_map
from sonardesk.widgets.plots import ConfusionTable, DecisionRegions


def cnn_train_job(session_path: str, epochs: int = 60, members: int | None = None):
    """The CNN: scored on the later frames by a model trained on the earlier ones, then trained on all."""
    def job(progress):
        from sonardesk.core.segments.cnn import PRODUCT_MEMBERS, CNNConfig
        from sonardesk.core.segments.features import FEATURE_SETS
        from sonardesk.core.segments.held_out import SegmentData, held_out, train_model
        from sonardesk.core.segments.naming import cnn_training_set
        from sonardesk.core.session import Session
        names = list(FEATURE_SETS["10d"])
        with Session.open(session_path) as s:
            cfg = CNNConfig(epochs=epochs, members=members or PRODUCT_MEMBERS)
            P, S, X, y, frames, origin = cnn_training_set(s, names, native=cfg.native)
            if len(set(y)) < 2 or len(y) < 20:
                raise InputError(f"{session_path}: label at least 20 segments of 2 classes before training the CNN")
            d = SegmentData(X, y.astype(str), frames, names, P, S)
            r = held_out("cnn", d, 0.3, cnn_config=cfg, progress=lambda a, b: progress(a, 2 * b + 1))
            model = train_model("cnn", d, cnn_config=cfg, progress=lambda a, b: progress(b + a, 2 * b + 1))
            ev = {"hit_rate": {k: {"mean": v, "std": 0.0} for k, v in r["hit_rate"].items()}, "splits": 1,
                  "confusion": r["confusion"], "held_out": r}
            ev["learned_from"] = origin.describe()
            save_model(s, model, "cnn", {"hit_rate": ev["hit_rate"]}, origin)
            build_semantic_map(s, model)
            cfg2 = ClassifierConfig.named("2d", 5)
            X2, y2, _ = labelled_training_set(s, list(cfg2.features))
            m2 = SegmentClassifier.train(X2, y2, cfg2)
            progress(1, 1)
            return {"evaluation": ev, "model2d": m2, "X2": X2, "y2": y2, "colors": {c.name: c.color for c in s.classes()}}
    return job


def train_job(session_path: str, feature_set: str = "best", splits: int = 3, block: int | None = None):
    def job(progress):
        from sonardesk.core.session import Session
        with Session.open(session_path) as s:
            cfg = ClassifierConfig.named(feature_set, 5)
            X, y, _ = labelled_training_set(s, list(cfg.features))
            if len(set(y)) < 2 or len(y) < 6:
                raise InputError(f"{session_path}: label at least 6 segments of 2 classes before training")
            F = {n: X[:, i] for i, n in enumerate(cfg.features)}
            frames = training_frames(s)
            groups = time_blocks(frames, block)
            ev = evaluate(F, y, cfg, splits=splits, progress=lambda a, b: progress(a, b + 1), groups=groups)
            ev["block_frames"] = int(block or max(1, round(np.ptp(frames) + 1) // max(len(set(groups.tolist())), 1)))
            model = SegmentClassifier.train(X, y, cfg)
            save_model(s, model, f"svm-{feature_set}", {"hit_rate": ev["hit_rate"]})
            cfg2 = ClassifierConfig.named("2d", 5)
            X2, y2, _ = labelled_training_set(s, list(cfg2.features))
            m2 = SegmentClassifier.train(X2, y2, cfg2)
            build_semantic_map(s, model)
            progress(splits + 1, splits + 1)
            return {"evaluation": ev, "model2d": m2, "X2": X2, "y2": y2,
                    "colors": {c.name: c.color for c in s.classes()}}
    return job


class TrainingResults(QtWidgets.QDialog):
    def __init__(self, result: dict, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Segment classifier")
        ev = result["evaluation"]
        lay = QtWidgets.QVBoxLayout(self)
        hr = ev["hit_rate"]
        txt = "  ".join(f"{k}: {v['mean'] * 100:.1f}±{v['std'] * 100:.1f}%" for k, v in hr.items())
        if "held_out" in ev:
            h = ev["held_out"]
            txt = "  ".join(f"{k}: {v['mean'] * 100:.1f}%" for k, v in hr.items())
            head = QtWidgets.QLabel(
                f"CNN on segment patches{', learned from ' + ev['learned_from'] if ev.get('learned_from') else ''}: "
                f"trained on frames {h['train_frames'][0] + 1}-{h['train_frames'][1] + 1}, "
                f"tested on the later frames {h['test_frames'][0] + 1}-{h['test_frames'][1] + 1} it never saw "
                f"({h['test_segments']} segments); the stored model is then trained on all:<br><b>{txt}</b>")
        else:
            head = QtWidgets.QLabel(
                f"Validation hit rate over {ev['splits']} splits, each {ev.get('block_frames', 20)}-frame block of the dive "
                f"wholly in training or in test (neighbouring frames are near-duplicates, so a random split would "
                f"report near-100 %):<br><b>{txt}</b>")
        head.setWordWrap(True)
        lay.addWidget(head)
        if ev.get("excluded_why"):
            left = QtWidgets.QLabel("Left out (too few to split): " + "; ".join(
                f"<b>{n}</b>: {w}" for n, w in ev["excluded_why"].items()))
            left.setObjectName("leftOut")
            left.setWordWrap(True)
            lay.addWidget(left)
        cm = ConfusionTable()
        cm.set_matrix(ev["confusion"]["classes"], ev["confusion"]["matrix"])
        lay.addWidget(cm)
        plot = DecisionRegions()
        plot.show_model(result["model2d"], result["X2"], result["y2"], colors=result.get("colors"))
        lay.addWidget(plot, 1)
        self.resize(800, 700)


def run_training(window, kind: str = "svm") -> None:
    s = window.session
    if s is None:
        return window.show_error("open a session first")

    def done(result):
        window.session.events.models_changed.emit()
        window.session.events.semantic_map_changed.emit()
        dlg = TrainingResults(result, window)
        dlg.setObjectName("trainingResults")
        dlg.show()
        window._training_results = dlg
    if kind == "cnn":
        window.run_job("Training the segment CNN…", cnn_train_job(str(s.path)), done)
    else:
        window.run_job("Training the segment classifier…", train_job(str(s.path)), done)


def segmenter_train_job(session_path: str, config=None, source: str = "masks"):
    """The learned segmenter from the session's masked frames (or, source "labels", the frames whose
    segments the operator labelled); stored and made the session's segmenter."""
    def job(progress):
        from sonardesk.core.segments.learned import SegmenterConfig
        from sonardesk.core.segments.segmenters import choose, train_segmenter
        from sonardesk.core.session import Session
        with Session.open(session_path) as s:
            seg, mid = train_segmenter(s, None, config or SegmenterConfig(), progress=progress, source=source)
            choose(s, "learned", mid)
            from sonardesk.core.segments.namer_origin import namer_mismatch
            return {"model_id": mid, "source": source, "namer": namer_mismatch(s), "threshold": seg.threshold, "min_px": seg.min_px, "trained_on": seg.trained_on,
                    "validation": seg.history[-1] if seg.history else None}
    return job


def segmenter_summary(r: dict) -> str:
    t, v = r["trained_on"], r["validation"]
    labels = r.get("source") == "labels"
    text = (f"Learned segmenter #{r['model_id']} trained on frames {t['train_frames'][0] + 1}-{t['train_frames'][1] + 1} "
            f"{'from your labelled segments' if labels else 'from their object masks'} "
            f"and now the session's segmenter (probability > {r['threshold']:.2f}, at least {r['min_px']} pixels).")
    if v:
        against = "your labelled segments there" if labels else "their masks"
        text += (f"\nOn the later frames {t['val_frames'][0] + 1}-{t['val_frames'][1] + 1} it never trained on, against "
                 f"{against}: object recall {v['val_recall'] * 100:.1f} %, segment precision {v['val_precision'] * 100:.1f} %.")
    text += "\nFrames already segmented keep their segments until re-segmented (Apply to unlabelled frames)."
    return text + (f"\n{r['namer']}." if r.get("namer") else "")


def run_segmenter_training(window, config=None, source: str = "masks") -> None:
    s = window.session
    if s is None:
        return window.show_error("open a session first")

    def done(result):
        window.session.events.models_changed.emit()
        box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Information, "Learned segmenter", segmenter_summary(result),
                                    parent=window)
        box.setObjectName("segmenterResults")
        box.show()
        window._segmenter_results = box
        window.segment_panel.apply_params()
    what = "labelled segments" if source == "labels" else "object masks"
    window.run_job(f"Training the learned segmenter from {what}…", segmenter_train_job(str(s.path), config, source), done)
