"""Train the bundled default atrous weights on simulated pool data (documented, reproducible):

    .venv/bin/python tools/make_default_weights.py      # ~2-4 minutes on 2 CPU cores
writes resources/weights/atrous.safetensors.
"""

import os
import tempfile

import numpy as np

from sonardesk.core.informative.data import prepare_many
from sonardesk.core.informative.experiment import load_dataset
from sonardesk.core.informative.networks import build
from sonardesk.core.informative.scoring import calibrate, save_weights
from sonardesk.core.informative.training import train
from sonardesk.core.sim import simulate
from sonardesk.resources import path

if __name__ == "__main__":
    xs, ys = [], []
    with tempfile.TemporaryDirectory() as d:
        for name, seed, n in (("pool-x", 21, 500), ("pool-multi", 22, 500), ("bay-cinder", 23, 300)):
            with simulate(name, os.path.join(d, f"{name}.sonardesk"), seed=seed, frames=n, beams=128, bins=200) as s:
                x, y, _ = load_dataset(s)
                xs.append(x)
                ys.append(y)
    x, y = np.concatenate(xs), np.concatenate(ys)
    rng = np.random.default_rng(0)
    val = rng.random(len(y)) < 0.2          # held out for calibration (Platt scaling)
    model = build("atrous")
    r = train(model, x[~val], y[~val], epochs=15, seed=0)
    cal = calibrate(model, x[val], y[val])
    from sonardesk.core.informative.scoring import FrameScorer, suggest_t_info
    scorer = FrameScorer(model, "atrous", cal)
    import torch
    with torch.no_grad():
        sv = torch.sigmoid(cal[0] * model(torch.from_numpy(x[val])) + cal[1]).numpy()
    t_info = suggest_t_info(sv, y[val])
    out = path("weights", "atrous.safetensors")
    out.parent.mkdir(exist_ok=True)
    save_weights(model, "atrous", {}, out, {"frames": int(len(y)), "informative": float(y.mean()),
                                            "scenarios": ["pool-x", "pool-multi", "bay-cinder"], "epochs": 15,
                                            "frame_size": [200, 128], "command": "tools/make_default_weights.py",
                                            "calibration": cal, "suggested_t_info": t_info})
    print(out, "final loss", r.losses[-1], "frames", len(y), "informative", y.mean())
