"""Architecture sweep (section IV-B): each family over layers, filters, kernel size, dilation and dense size,
scored by average precision averaged over repeated runs (the paper used 20; pass `runs`)."""

from __future__ import annotations

import itertools

import numpy as np
import torch
from sklearn.metrics import average_precision_score

from .networks import AtrousNet, CombinedNet, MultiRateNet
from .training import predict, train

GRID = {
    "atrous": {"layers": (2, 3), "filters": (8, 16), "kernel": (3, 5), "dilation": (2, 4, 8), "dense": (32, 64)},
    "combined": {"filters": (8, 16), "dilation": (4, 8), "dense": (32, 64)},
    "multirate": {"filters": (8, 16), "dense": (32, 64)},
}
BUILD = {"atrous": AtrousNet, "combined": CombinedNet, "multirate": MultiRateNet}


def configurations(family: str, limit: int | None = None):
    g = GRID[family]
    keys = list(g)
    combos = [dict(zip(keys, v)) for v in itertools.product(*(g[k] for k in keys))]
    return combos[:limit] if limit else combos


def sweep(xtr, ytr, xva, yva, families=("atrous", "combined", "multirate"), runs: int = 3, epochs: int = 8,
          limit: int | None = None, progress=None) -> list[dict]:
    jobs = [(f, c) for f in families for c in configurations(f, limit)]
    out = []
    for k, (fam, cfg) in enumerate(jobs):
        aps = []
        for r in range(runs):
            torch.manual_seed(r)       # the initial weights are the run's too: one configuration repeats alone
            m = BUILD[fam](**cfg)
            train(m, xtr, ytr, epochs=epochs, seed=r)
            aps.append(float(average_precision_score(yva, predict(m, xva))))
        out.append({"family": fam, **cfg, "ap_mean": float(np.mean(aps)), "ap_std": float(np.std(aps)), "runs": runs})
        if progress is not None and progress(k + 1, len(jobs)) is False:
            break
    return sorted(out, key=lambda d: -d["ap_mean"])
