"""The proposal queue on bay-cinder dives the bundled weights never saw: what it proposes, whether those
frames are informative by the simulator's truth (precision), and how many the scripted operator could
annotate; beside the every-frame policy. Issue 13's first requirement.

    .venv/bin/python benchmarks/bench_queue.py [--frames 200] [--seeds 31 32 33] [--weights W]
                                               [--recording native|full-scale|linear16] [--acoustics fitted|plain]

(--recording linear16, or full-scale with --acoustics plain, with the weights of an older simulator measures
that simulator's figures again.)
"""

import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402

from sonardesk.core.informative.scoring import FrameScorer, default_weights_path, load_weights  # noqa: E402
from sonardesk.core.proposal.policy import make_policy  # noqa: E402
from sonardesk.core.proposal.queue_defaults import queue_defaults  # noqa: E402
from sonardesk.core.proposal.scripted_operator import ScriptedOperator, run_queue  # noqa: E402
from sonardesk.core.session.ground_truth import GroundTruth  # noqa: E402
from sonardesk.core.sim import simulate  # noqa: E402
from sonardesk.core.sim.fitted import ACOUSTICS_KINDS  # noqa: E402
from sonardesk.core.sim.recording import RECORDING_KINDS  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=200)
ap.add_argument("--seeds", type=int, nargs="+", default=[31, 32, 33])
ap.add_argument("--weights", help="weights to score with (default: the bundled ones)")
ap.add_argument("--recording", choices=RECORDING_KINDS, default="native")
ap.add_argument("--acoustics", choices=ACOUSTICS_KINDS, default="fitted")
args = ap.parse_args()
meta = load_weights(args.weights or default_weights_path())[2]
t_info = float(meta.get("suggested_t_info", 0.99))
sc = FrameScorer.load(args.weights)
qd = queue_defaults(sc.weights.sha256, meta)
out = {"weights": sc.weights.key, "suggested_t_info": t_info, "queue": {"t_info": qd.t_info, "persist": qd.persist,
       "source": qd.source}, "recording": args.recording,
       "acoustics": args.acoustics, "dives": []}
for seed in args.seeds:
    p = tempfile.mktemp(suffix=".sonardesk")
    s = simulate("bay-cinder", p, seed=seed, frames=args.frames, beams=128, bins=200, recording=args.recording,
                 acoustics=args.acoustics)
    y = GroundTruth(s).informative()
    scores = sc.score_session(s)
    from sklearn.metrics import average_precision_score
    d = {"seed": seed, "frames": len(s), "informative_by_truth": int((y == 1).sum()),
         "average_precision": round(float(average_precision_score(y == 1, scores)), 3) if (y == 1).any() else None}
    for name, thr, k in (("atrous", qd.t_info, qd.persist), ("atrous@suggested", t_info, 1), ("atrous@0.99", 0.99, 1),
                         ("every", 0.0, 1)):
        pol = make_policy(name.split("@")[0], t_info=thr, persist=k, t_motion_s=2.0, n_thresh=5, every=1)
        r = run_queue(s, pol, ScriptedOperator(seed=seed), scores, write=False)
        frames = [q["frame"] for q in r["proposals"]]
        d[name] = {"proposed": len(frames), "annotated": r["annotated"],
                   "precision": round(float(np.mean([y[f] == 1 for f in frames])), 3) if frames else None,
                   "stopped": r["stopped"]}
    out["dives"].append(d)
    s.close()
    os.remove(p)
for k in ("atrous", "atrous@suggested", "atrous@0.99", "every"):
    ps = [d[k]["precision"] for d in out["dives"] if d[k]["precision"] is not None]
    out[f"{k}_precision_mean"] = round(float(np.mean(ps)), 3) if ps else None
    out[f"{k}_annotated_mean"] = round(float(np.mean([d[k]["annotated"] for d in out["dives"]])), 2)
emit("queue", out)
