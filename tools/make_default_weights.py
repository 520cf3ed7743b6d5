"""Train the bundled default atrous weights on simulated pool and bay data (documented, reproducible):

    .venv/bin/python tools/make_default_weights.py      # ~3-5 minutes on 2 CPU cores
writes resources/weights/atrous.safetensors. Training dives and calibration dives are different dives
(neighbouring frames are near-duplicates: a random frame split would calibrate on the training set).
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
    def dives(specs):
        xs, ys = [], []
        with tempfile.TemporaryDirectory() as d:
            for name, seed, n in specs:
                with simulate(name, os.path.join(d, f"{name}-{seed}.sonardesk"), seed=seed, frames=n, beams=128,
                              bins=200) as s:
                    x, y, _ = load_dataset(s)
                    xs.append(x)
                    ys.append(y)
        return np.concatenate(xs), np.concatenate(ys)
    TRAIN = (("pool-x", 21, 500), ("pool-multi", 22, 500), ("bay-cinder", 23, 400), ("bay-cinder", 26, 400))
    CALIBRATE = (("pool-x", 41, 300), ("bay-cinder", 43, 300))           # other dives: held out
    x, y = dives(TRAIN)
    xv, yv = dives(CALIBRATE)
    model = build("atrous")
    r = train(model, x, y, epochs=15, seed=0)
    cal = calibrate(model, xv, yv)
    from sonardesk.core.informative.scoring import FrameScorer, suggest_t_info
    scorer = FrameScorer(model, "atrous", cal)
    import torch
    with torch.no_grad():
        sv = torch.sigmoid(cal[0] * model(torch.from_numpy(xv)) + cal[1]).numpy()
    t_info = suggest_t_info(sv, yv)
    out = path("weights", "atrous.safetensors")
    out.parent.mkdir(exist_ok=True)
    save_weights(model, "atrous", {}, out, {"frames": int(len(y)), "informative": float(y.mean()),
                                            "train_dives": [list(t) for t in TRAIN],
                                            "calibration_dives": [list(t) for t in CALIBRATE], "epochs": 15,
                                            "frame_size": [200, 128], "command": "tools/make_default_weights.py",
                                            "calibration": cal, "suggested_t_info": t_info})
    print(out, "final loss", r.losses[-1], "frames", len(y), "informative", y.mean())
