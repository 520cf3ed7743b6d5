"""The architecture sweep of the active-labelling paper (section IV-B) on Table II's hardest scenario,
unseen shapes: every configuration is trained on the X dive (pool-x, seed 11) and scored by AP on the
frames of a second dive (pool-multi, seed 12) in which the X is not seen. The best configurations,
chosen there, and the plain CNNs are then trained again from other seeds and scored on a third dive
(pool-multi, seed 13, frames without the X) that no choice looked at: the figure that answers "does the
atrous network win on unseen shapes?" (the paper: 0.54 against 0.42 for the three-layer CNN).

    .venv/bin/python benchmarks/bench_atrous_sweep.py [--families atrous] [--runs 1] [--top 3] [--final-runs 3]
                                                      [--recording native] [--acoustics fitted]

One core by default (--threads), so the machine stays usable; about 50 minutes with the defaults.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
import torch  # noqa: E402
from _util import emit  # noqa: E402
from sklearn.metrics import average_precision_score  # noqa: E402

from sonardesk.core.informative.experiment import PAPER, _session, fit_predict, load_dataset  # noqa: E402
from sonardesk.core.informative.sweep import BUILD, sweep  # noqa: E402
from sonardesk.core.informative.training import predict, train  # noqa: E402
from sonardesk.core.sim.fitted import ACOUSTICS_KINDS  # noqa: E402
from sonardesk.core.sim.recording import RECORDING_KINDS  # noqa: E402

HPARAMS = ("layers", "filters", "kernel", "dilation", "dense")


def _final(build, xtr, ytr, xte, yte, seeds, epochs) -> list[float]:
    aps = []
    for s in seeds:
        torch.manual_seed(s)
        m = build()
        train(m, xtr, ytr, epochs=epochs, seed=s)
        aps.append(round(float(average_precision_score(yte, predict(m, xte))), 4))
    return aps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--families", nargs="+", default=["atrous"])
    ap.add_argument("--runs", type=int, default=1, help="runs per configuration in the sweep")
    ap.add_argument("--top", type=int, default=3, help="configurations taken on to the unseen dive")
    ap.add_argument("--final-runs", type=int, default=3)
    ap.add_argument("--epochs", type=int, default=10, help="as Table II")
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--cache", default=os.environ.get("SONARDESK_DATA", "/tmp/sonardesk-experiment"))
    ap.add_argument("--recording", choices=RECORDING_KINDS, default="native",
                    help="the dives' recording (full-scale with --acoustics plain: the dives of stops 27-37)")
    ap.add_argument("--acoustics", choices=ACOUSTICS_KINDS, default="fitted")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    t0 = time.perf_counter()
    from pathlib import Path
    cache = Path(a.cache)
    kw = dict(recording=a.recording, acoustics=a.acoustics)
    with _session(cache, "pool-x", 11, 600, 128, 200, **kw) as sx, \
            _session(cache, "pool-multi", 12, 300, 128, 200, **kw) as sv, \
            _session(cache, "pool-multi", 13, 400, 128, 200, **kw) as st:
        X_x, y_x, _ = load_dataset(sx)
        X_v, y_v, seen_v = load_dataset(sv)
        X_t, y_t, seen_t = load_dataset(st)
    X_v, y_v = X_v[~seen_v], y_v[~seen_v]
    X_t, y_t = X_t[~seen_t], y_t[~seen_t]
    ranked = sweep(X_x, y_x, X_v, y_v, families=a.families, runs=a.runs, epochs=a.epochs, limit=a.limit)
    sweep_s = time.perf_counter() - t0
    seeds = [100 + r for r in range(a.final_runs)]
    final = []
    for cfg in ranked[:a.top]:
        hp = {k: cfg[k] for k in HPARAMS if k in cfg}
        aps = _final(lambda: BUILD[cfg["family"]](**hp), X_x, y_x, X_t, y_t, seeds, a.epochs)
        final.append({"family": cfg["family"], **hp, "validation_ap": round(cfg["ap_mean"], 4), "test_aps": aps,
                      "test_ap_mean": round(float(np.mean(aps)), 4), "test_ap_std": round(float(np.std(aps)), 4)})
    default = {"family": "atrous (default: 16 filters, 3x3, rate 4, 3 layers, dense 64)"}
    for name in ("atrous", "cnn3", "kim2"):
        aps = [round(float(average_precision_score(y_t, fit_predict(name, X_x, y_x, X_t, seed=s, epochs=a.epochs))), 4)
               for s in seeds]
        final.append({**(default if name == "atrous" else {"family": name}), "test_aps": aps,
                      "test_ap_mean": round(float(np.mean(aps)), 4), "test_ap_std": round(float(np.std(aps)), 4)})
    emit("atrous_sweep", {
        "scenario": "no seeding, no X (unseen shapes)", "train": "pool-x seed 11, 600 frames",
        "validation": f"pool-multi seed 12, {len(y_v)} frames without the X", "test": f"pool-multi seed 13, {len(y_t)} frames without the X",
        "recording": a.recording, "acoustics": a.acoustics, "epochs": a.epochs, "sweep_runs": a.runs,
        "final_seeds": seeds, "threads": a.threads,
        "paper_unseen_shapes": {m: PAPER[m][2] for m in PAPER},
        "sweep": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()} for r in ranked],
        "unseen_dive": final, "seconds": {"sweep": round(sweep_s, 1), "total": round(time.perf_counter() - t0, 1)}})


if __name__ == "__main__":
    main()
