"""Choose the proposal queue's T_info and persistence for the bundled frame network by playing the queue
(core/proposal/queue_defaults.py says why a frame threshold is not the queue's):

    .venv/bin/python tools/tune_queue.py [--seeds 31 32 33 34 35 36] [--frames 400] [--write]

Simulated bay-cinder dives that neither the weights (23, 26; calibration 43) nor Table III (51-60) use;
on each, the atrous queue with the scripted operator (2.6 s a frame, N_thresh 5) for every pair. Prints
the frames annotated and the rejections of each pair (JSON); --write stores the best pair, with the
weights' SHA-256 and these figures, in resources/weights/atrous.queue.json.
"""

import argparse
import hashlib
import json
import os
import tempfile

import numpy as np

from sonardesk.core.informative.scoring import FrameScorer, default_weights_path, load_weights
from sonardesk.core.proposal.policy import make_policy
from sonardesk.core.proposal.queue_defaults import queue_file
from sonardesk.core.proposal.scripted_operator import ScriptedOperator, run_queue
from sonardesk.core.sim import simulate

T_INFOS = (0.3, 0.4, 0.5, 0.6, 0.7)
PERSISTS = (1, 2, 3, 4, 5)

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[31, 32, 33, 34, 35, 36])
    ap.add_argument("--frames", type=int, default=400)
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args()
    wp = default_weights_path()
    suggested = float(load_weights(wp)[2].get("suggested_t_info", 0.99))
    pairs = [(t, k) for t in sorted(set(T_INFOS) | {round(suggested, 3)}) for k in PERSISTS]
    tally = {p: [0, 0] for p in pairs}                   # (annotated, proposed) over the dives
    scorer = FrameScorer.load()
    with tempfile.TemporaryDirectory() as d:
        for seed in a.seeds:
            with simulate("bay-cinder", os.path.join(d, f"{seed}.sonardesk"), seed=seed, frames=a.frames,
                          beams=128, bins=200) as s:
                scores = scorer.score_session(s)
                for p in pairs:
                    pol = make_policy("atrous", t_info=p[0], persist=p[1], t_motion_s=2.0, n_thresh=5)
                    q = run_queue(s, pol, ScriptedOperator(sigma_px=0.5, seed=seed), scores, write=False)
                    tally[p][0] += q["annotated"]
                    tally[p][1] += q["proposed"]
    rows = [{"t_info": t, "persist": k, "annotated": n, "proposed": m, "precision": round(n / max(m, 1), 3)}
            for (t, k), (n, m) in tally.items()]
    best = max(rows, key=lambda r: (r["annotated"], r["precision"], r["t_info"]))
    base = next(r for r in rows if r["t_info"] == round(suggested, 3) and r["persist"] == 1)
    out = {"weights_sha256": hashlib.sha256(wp.read_bytes()).hexdigest(), "t_info": best["t_info"],
           "persist": best["persist"], "chosen_by": "tools/tune_queue.py: most frames annotated, then fewest rejections",
           "dives": [["bay-cinder", s, a.frames] for s in a.seeds], "chosen": best,
           "weights_suggested_t_info": {**base}, "grid": rows}
    print(json.dumps(out, indent=1))
    if a.write:
        queue_file().write_text(json.dumps(out, indent=1) + "\n")
        print("wrote", queue_file())
