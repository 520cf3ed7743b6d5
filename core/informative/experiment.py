"""Table II of the active-labelling paper on simulated data: average precision of the DCT+SVM baseline, the
two- and three-layer CNNs and the atrous network in three scenarios:
  seeding, X present:   train on X frames + multi-object frames, test on multi-object frames (all shapes);
  seeding, no X:        same training, test on multi-object frames in which the X is not seen;
  no seeding, no X:     train on X frames only, test on frames without the X (triangle, square, T).
Frames come from the simulator's pool-x and pool-multi scenarios (two dives of pool-multi: one to seed
training, one to test); labels are the simulator's informative rule.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import torch
from sklearn.metrics import average_precision_score

from ..session.ground_truth import GroundTruth
from ..session.session import Session
from .data import prepare_many
from .dct_baseline import DCTClassifier
from .networks import build
from .training import predict, train

METHODS = ("dct", "kim2", "cnn3", "atrous")
PAPER = {"dct": (0.57, 0.55, 0.48), "kim2": (0.69, 0.58, 0.42), "cnn3": (0.70, 0.64, 0.42), "atrous": (0.72, 0.68, 0.54)}


def _session(cache: Path, name: str, seed: int, frames: int, beams: int, bins: int, progress=None,
             recording: str = "native", acoustics: str = "fitted") -> Session:
    from ..sim import simulate
    p = cache / f"{name}-s{seed}-{frames}-{beams}x{bins}-{recording}-{acoustics}.sonardesk"
    if not p.exists():
        cache.mkdir(parents=True, exist_ok=True)
        simulate(name, p, seed=seed, frames=frames, beams=beams, bins=bins, progress=progress,
                 recording=recording, acoustics=acoustics).close()
    return Session.open(p)


def load_dataset(s: Session) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inputs, informative labels, X visible) for every frame."""
    gt = GroundTruth(s)
    y = gt.informative().astype(int)
    x_seen = np.zeros(len(s), bool)
    objs = {o["index"]: o["class"] for o in gt.objects()}
    for i in range(len(s)):
        f = gt.frame(i)
        x_seen[i] = any(ft["visible"] and objs.get(ft["object"]) == "x" for ft in f["features"])
    return prepare_many(s.frames[i] for i in range(len(s))), y, x_seen


def fit_predict(method: str, xtr, ytr, xte, seed: int, epochs: int, restarts: list | None = None) -> np.ndarray:
    """Scores of xte; `restarts` (when given) gets the number of dead starts trained again."""
    if method == "dct":
        return DCTClassifier().fit(xtr, ytr).predict_proba(xte)
    torch.manual_seed(seed)        # the initial weights are the run's too: one run repeats alone
    model = build(method)
    r = train(model, xtr, ytr, epochs=epochs, seed=seed)
    if restarts is not None:
        restarts.append(r.restarts)
    return predict(model, xte)


def run_experiment(runs: int = 3, x_frames: int = 600, seed_frames: int = 300, test_frames: int = 400, beams: int = 128,
                   bins: int = 200, epochs: int = 10, cache: str | os.PathLike | None = None, methods=METHODS,
                   progress=None, recording: str = "native", acoustics: str = "fitted") -> dict:
    cache = Path(cache or os.environ.get("SONARDESK_DATA", "/tmp/sonardesk-experiment"))
    t0 = time.perf_counter()
    kw = dict(recording=recording, acoustics=acoustics)
    with _session(cache, "pool-x", 11, x_frames, beams, bins, **kw) as sx, \
            _session(cache, "pool-multi", 12, seed_frames, beams, bins, **kw) as sm, \
            _session(cache, "pool-multi", 13, test_frames, beams, bins, **kw) as st:
        X_x, y_x, _ = load_dataset(sx)
        X_m, y_m, _ = load_dataset(sm)
        X_t, y_t, seen_t = load_dataset(st)
    sim_s = time.perf_counter() - t0
    seeded = (np.concatenate([X_x, X_m]), np.concatenate([y_x, y_m]))
    scen = {
        "seeding_x_present": (seeded, np.ones(len(y_t), bool)),
        "seeding_no_x": (seeded, ~seen_t),
        "no_seeding_no_x": ((X_x, y_x), ~seen_t),
    }
    res: dict = {m: {k: [] for k in scen} for m in methods}
    restarts: dict = {m: [] for m in methods}
    total = runs * len(methods) * 2
    done = 0
    for r in range(runs):
        for m in methods:
            cache_pred = {}
            for key, ((xtr, ytr), sel) in scen.items():
                tr_key = id(xtr)
                if tr_key not in cache_pred:
                    cache_pred[tr_key] = fit_predict(m, xtr, ytr, X_t, seed=r, epochs=epochs, restarts=restarts[m])
                    done += 1
                    if progress is not None:
                        progress(done, total)
                p = cache_pred[tr_key][sel]
                yy = y_t[sel]
                res[m][key].append(float(average_precision_score(yy, p)) if yy.any() else float("nan"))
    table = {m: {k: {"mean": float(np.nanmean(v)), "std": float(np.nanstd(v)), "runs": v} for k, v in d.items()}
             for m, d in res.items()}
    return {"table": table, "training_restarts": restarts, "paper": {m: dict(zip(scen, PAPER[m])) for m in methods if m in PAPER},
            "data": {"x_frames": len(y_x), "seed_frames": len(y_m), "test_frames": len(y_t),
                     "test_frames_without_x": int((~seen_t).sum()), "informative_fraction": {
                         "x": float(y_x.mean()), "multi_seed": float(y_m.mean()), "multi_test": float(y_t.mean())},
                     "frame_size": [bins, beams], "input": "polar 96x96", "epochs": epochs, "runs": runs,
                     "recording": recording, "acoustics": acoustics},
            "seconds": {"simulation": round(sim_s, 1), "total": round(time.perf_counter() - t0, 1)}}
