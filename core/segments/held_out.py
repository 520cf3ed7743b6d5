"""The number that counts: train on the earlier frames, test on the later ones, never a frame on both
sides (neighbouring sonar frames are near-duplicates; a random split of segments reports what the model
memorised). The same split for the SVM and the CNN, so they are compared on the same unseen segments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.metrics import confusion_matrix

from ..errors import InputError
from .evaluate import hit_rates


@dataclass
class SegmentData:
    """Everything either model learns from, one row per labelled segment."""
    X: np.ndarray                    # (N, F) features, in `names` order
    y: np.ndarray                    # (N,) class names
    frames: np.ndarray               # (N,) frame index (sessions offset apart)
    names: list[str]
    patches: np.ndarray | None = None   # (N, 2, CONTEXT, CONTEXT); None: features only (ARACATI)
    scale: np.ndarray | None = None     # (N, 2)

    def take(self, idx: np.ndarray) -> "SegmentData":
        return SegmentData(self.X[idx], self.y[idx], self.frames[idx], self.names,
                           None if self.patches is None else self.patches[idx],
                           None if self.scale is None else self.scale[idx])


def split_by_frame(frames: np.ndarray, test_fraction: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the segments of the earliest (1 - test_fraction) of frames, and of the rest."""
    f = np.asarray(frames)
    u = np.unique(f)
    if len(u) < 2:
        raise InputError("a held-out split needs labelled segments on at least 2 frames")
    cut = u[min(max(int(round(len(u) * (1 - test_fraction))), 1), len(u) - 1)]
    idx = np.arange(len(f))
    return idx[f < cut], idx[f >= cut]


def _images(d: SegmentData) -> tuple[np.ndarray, np.ndarray]:
    """Patches and box scales; placeholders for features-only data (the CNN's head then ignores them)."""
    P = d.patches if d.patches is not None else np.zeros((len(d.y), 2, 1, 1), np.float32)
    S = d.scale if d.scale is not None else np.zeros((len(d.y), 2), np.float32)
    return P, S


def train_model(kind: str, d: SegmentData, svm_config=None, cnn_config=None, progress=None):
    if kind == "svm":
        from .classifier import ClassifierConfig, SegmentClassifier
        cfg = svm_config or ClassifierConfig.named("best", 5)
        cols = [d.names.index(n) for n in cfg.features]
        return SegmentClassifier.train(d.X[:, cols], d.y, cfg, progress=progress)
    if kind == "cnn":
        from .cnn import CNNConfig, SegmentCNN
        cfg = cnn_config or CNNConfig(inputs="patch+features" if d.patches is not None else "features")
        if cfg.inputs != "features" and d.patches is None:
            raise InputError("the segment CNN on patches needs frames; these segments have features only")
        cols = [d.names.index(n) for n in cfg.features]
        P, S = _images(d)
        return SegmentCNN.train(P, S, d.X[:, cols], d.y, cfg, frames=d.frames, progress=progress)
    raise InputError(f"unknown segment model {kind!r} (svm, cnn)")


def predict(model, d: SegmentData) -> tuple[np.ndarray, np.ndarray]:
    cols = [d.names.index(n) for n in model.config.features]
    if getattr(model, "needs_image", False):
        return model.predict_with_confidence(*_images(d), d.X[:, cols])
    return model.predict_with_confidence(d.X[:, cols])


def held_out(kind: str, d: SegmentData, test_fraction: float = 0.3, svm_config=None, cnn_config=None,
             progress=None) -> dict:
    """Per-class hit rates on the later frames of a model trained on the earlier ones; classes the
    training side never saw are reported, their segments counted as misses."""
    tr, te = split_by_frame(d.frames, test_fraction)
    m = train_model(kind, d.take(tr), svm_config, cnn_config, progress)
    pred, conf = predict(m, d.take(te))
    yt = d.y[te]
    classes = sorted(set(yt.tolist()))
    hr = hit_rates(yt, pred, classes)
    bins = np.linspace(0, 1, 6)
    cal = []
    for a, b in zip(bins[:-1], bins[1:]):
        s = (conf >= a) & (conf < b if b < 1 else conf <= b)
        if s.any():
            cal.append({"confidence": [round(a, 1), round(b, 1)], "segments": int(s.sum()),
                        "mean_confidence": round(float(conf[s].mean()), 3), "accuracy": round(float(np.mean(pred[s] == yt[s])), 3)})
    return {"model": kind, "train_segments": int(len(tr)), "test_segments": int(len(te)),
            "train_frames": [int(d.frames[tr].min()), int(d.frames[tr].max())] if len(tr) else None,
            "test_frames": [int(d.frames[te].min()), int(d.frames[te].max())] if len(te) else None,
            "unseen_classes": sorted(set(classes) - set(d.y[tr].tolist())),
            "hit_rate": hr, "mean_class_hit_rate": float(np.nanmean([hr[c] for c in classes])),
            "confusion": {"classes": classes, "matrix": confusion_matrix(yt, pred, labels=classes).tolist()},
            "calibration": cal, "model_info": getattr(m, "history", {"gamma": getattr(m, "gamma", None), "C": getattr(m, "C", None)})}
