"""Evaluation as in section 4: per-class hit rates, mean and spread over splits, and the 'overfitting
test' (train and test on all segments).

Neighbouring sonar frames are near-duplicates: a random split puts the same object seen 50 ms apart on
both sides and reports 100 %. With `groups` (frames in time blocks, or dives) every split keeps each
group whole on one side (StratifiedGroupKFold, 3 folds: about the paper's 65/35), repeated with new
shuffles. Classes too small to split are named in `excluded_classes` with the reason, never dropped silently.
"""

from __future__ import annotations

from ..errors import InputError

import numpy as np
from sklearn.metrics import confusion_matrix
from sklearn.model_selection import StratifiedGroupKFold, StratifiedShuffleSplit

from .classifier import ClassifierConfig, SegmentClassifier
from .features import feature_matrix


def hit_rates(y_true, y_pred, classes) -> dict[str, float]:
    out = {"all": float(np.mean(y_true == y_pred))}
    for c in classes:
        m = y_true == c
        out[c] = float(np.mean(y_pred[m] == c)) if m.any() else float("nan")
    return out


def time_blocks(frames, block: int | None = 20) -> np.ndarray:
    """Group of each segment for splitting: its frame's block of `block` consecutive frames (None: about
    a twelfth of the labelled span, 2 to 20 frames, so a short dive still has blocks to split)."""
    frames = np.asarray(frames, np.int64)
    if block is None:
        span = int(frames.max() - frames.min() + 1) if frames.size else 1
        block = int(np.clip(span // 12, 2, 20))
    return frames // max(int(block), 1)


def _group_splits(X, y, groups, splits: int, seed: int):
    """`splits` train/test pairs, each group whole on one side (the first fold of a reshuffled 3-fold)."""
    for k in range(splits):
        sgkf = StratifiedGroupKFold(n_splits=3, shuffle=True, random_state=seed + k)
        yield next(iter(sgkf.split(X, y, groups)))


def evaluate(features: dict[str, np.ndarray], y, config: ClassifierConfig, splits: int = 10, test_size: float = 0.35,
             seed: int = 0, progress=None, groups=None) -> dict:
    """Mean and std of hit rates over splits; the confusion matrix summed over splits. groups: a group id
    per segment (time block or dive); None: random stratified splits, as the paper (optimistic)."""
    y = np.asarray(y).astype(str)
    X = feature_matrix(features, list(config.features))
    g = None if groups is None else np.asarray(groups)
    names, counts = np.unique(y, return_counts=True)
    why = {n: f"{c} labelled segment(s), 3 needed" for n, c in zip(names, counts) if c < 3}
    if g is not None:
        for n in names:
            k = len(set(g[y == n].tolist()))
            if n not in why and k < 2:
                why[n] = f"seen in {k} time block, 2 needed to keep train and test apart"
    excluded = sorted(why)
    if excluded:
        keep = ~np.isin(y, excluded)
        X, y = X[keep], y[keep]
        g = None if g is None else g[keep]
    if len(set(y)) < 2:
        raise InputError(f"need segments of at least 2 classes that can be split (left out: "
                         f"{'; '.join(f'{n}: {w}' for n, w in why.items()) or 'none'})")
    classes = sorted(set(y), key=list(y).index)
    it = (StratifiedShuffleSplit(n_splits=splits, test_size=test_size, random_state=seed).split(X, y) if g is None
          else _group_splits(X, y, g, splits, seed))
    runs, params = [], []
    cm = np.zeros((len(classes), len(classes)), np.int64)
    for k, (tr, te) in enumerate(it):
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
    return {"excluded_classes": excluded, "excluded_why": why,
            "split_by": "random segments (frames may be on both sides)" if g is None else
            f"groups ({len(set(g.tolist()))} time blocks or dives; each whole on one side)", "config": {"features": list(config.features), "log_heavy_tails": config.log_heavy_tails,
                       "class_weight": config.class_weight, "k": config.k, "scoring": config.scoring},
            "splits": len(runs), "test_size": test_size, "hit_rate": summary, "per_split": runs, "params": params,
            "confusion": {"classes": classes, "matrix": cm.tolist()},
            "overfitting_test": {"gamma": full.gamma, "C": full.C, **over}}
