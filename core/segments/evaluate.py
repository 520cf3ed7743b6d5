"""Evaluation as in section 4: 65/35 stratified splits, per-class hit rates, mean and spread over splits,
and the 'overfitting test' (train and test on all segments)."""

from __future__ import annotations

from ..errors import InputError

import numpy as np
from sklearn.metrics import confusion_matrix
from sklearn.model_selection import StratifiedShuffleSplit

from .classifier import ClassifierConfig, SegmentClassifier
from .features import feature_matrix


def hit_rates(y_true, y_pred, classes) -> dict[str, float]:
    out = {"all": float(np.mean(y_true == y_pred))}
    for c in classes:
        m = y_true == c
        out[c] = float(np.mean(y_pred[m] == c)) if m.any() else float("nan")
    return out


def evaluate(features: dict[str, np.ndarray], y, config: ClassifierConfig, splits: int = 10, test_size: float = 0.35,
             seed: int = 0, progress=None) -> dict:
    """Mean and std of hit rates over random stratified splits; the confusion matrix summed over splits."""
    y = np.asarray(y).astype(str)
    X = feature_matrix(features, list(config.features))
    names, counts = np.unique(y, return_counts=True)
    excluded = sorted(names[counts < 3].tolist())      # too few to split 65/35 and cross-validate
    if excluded:
        keep = ~np.isin(y, excluded)
        X, y = X[keep], y[keep]
    if len(set(y)) < 2:
        raise InputError(f"need segments of at least 2 classes with 3+ labels each (have {dict(zip(names, counts))})")
    classes = sorted(set(y), key=list(y).index)
    sss = StratifiedShuffleSplit(n_splits=splits, test_size=test_size, random_state=seed)
    runs, params = [], []
    cm = np.zeros((len(classes), len(classes)), np.int64)
    for k, (tr, te) in enumerate(sss.split(X, y)):
        m = SegmentClassifier.train(X[tr], y[tr], config, seed=seed + k)
        pred = m.predict(X[te])
        runs.append(hit_rates(y[te], pred, classes))
        params.append({"gamma": m.gamma, "C": m.C, "cv_score": m.cv_score})
        cm += confusion_matrix(y[te], pred, labels=classes)
        if progress is not None and progress(k + 1, splits) is False:
            break
    keys = ["all"] + classes
    summary = {c: {"mean": float(np.nanmean([r[c] for r in runs])), "std": float(np.nanstd([r[c] for r in runs]))}
               for c in keys}
    full = SegmentClassifier.train(X, y, config, seed=seed)
    over = hit_rates(y, full.predict(X), classes)
    return {"excluded_classes": excluded, "config": {"features": list(config.features), "log_heavy_tails": config.log_heavy_tails,
                       "class_weight": config.class_weight, "k": config.k, "scoring": config.scoring},
            "splits": len(runs), "test_size": test_size, "hit_rate": summary, "per_split": runs, "params": params,
            "confusion": {"classes": classes, "matrix": cm.tolist()},
            "overfitting_test": {"gamma": full.gamma, "C": full.C, **over}}
