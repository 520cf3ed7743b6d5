"""Experiment 3 of the active-labelling paper, timed: a 400-frame (20 s) simulated dive played at real
time (20 Hz), every frame scored live by the bundled atrous network as it arrives, the proposal queue
(N_thresh = 5) handing frames to the scripted operator (2.6 s a click set, the paper's measured 2.63 s),
and the reconstruction rerun after each accepted frame (JCBB + iSAM2 + batch LM), as the window does.
Prints the total time, the time from the last accepted annotation to the final reconstruction, and the
quality. Paper: 14.88 +- 0.49 s total.

    .venv/bin/python benchmarks/bench_experiment3.py [--scenario bay-cinder|pool-x] [--seed 71]
"""

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402

from sonardesk.core.informative.scoring import FrameScorer  # noqa: E402
from sonardesk.core.proposal.queue_defaults import queue_defaults  # noqa: E402
from sonardesk.core.proposal.policy import make_policy  # noqa: E402
from sonardesk.core.proposal.scripted_operator import ScriptedOperator  # noqa: E402
from sonardesk.core.recon.graph import ReconParams, elevation_extent  # noqa: E402
from sonardesk.core.recon.pipeline import reconstruct  # noqa: E402
from sonardesk.core.session import SetFrameFeatures  # noqa: E402
from sonardesk.core.sim import simulate  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--scenario", default="pool-x")
ap.add_argument("--seed", type=int, default=71)
ap.add_argument("--frames", type=int, default=400)
args = ap.parse_args()
p = tempfile.mktemp(suffix=".sonardesk")
s = simulate(args.scenario, p, seed=args.seed, frames=args.frames, beams=128, bins=200)
sc = FrameScorer.load()
q = queue_defaults()
pol = make_policy("atrous", t_info=q.t_info, persist=q.persist, t_motion_s=2.0, n_thresh=5)
op = ScriptedOperator(seed=args.seed)
params = ReconParams(aperture_v=elevation_extent(s.spec))
period = 1.0 / 20.0
busy_until, pending = -1.0, None          # the operator works on one frame at a time
score_ms, recon_ms, last_accept, final = [], [], None, None
t0 = time.perf_counter()
for i in range(len(s)):
    due = t0 + i * period
    while time.perf_counter() < due:      # frames arrive at the sonar's rate
        time.sleep(0.001)
    now = time.perf_counter() - t0
    a = time.perf_counter()
    n_info = sc.score_one(s.frames[i].intensity)
    score_ms.append((time.perf_counter() - a) * 1e3)
    pol.offer(i, int(s.frames.timestamps[i]), n_info)
    if pending is not None and now >= busy_until:                 # the operator finished clicking
        clicks = op.annotate(s, pending)
        pol.result(clicks is not None)
        if clicks:
            s.commands.push(SetFrameFeatures(pending, clicks, annotate_ms=op.delay_s * 1e3))
            last_accept = time.perf_counter()
            if len(s.annotated_frames()) >= 2:
                a = time.perf_counter()
                try:
                    final = reconstruct(s, "annotated", params)
                except Exception as e:             # too few views yet: wait for the next frame
                    final = final
                    print("reconstruction waits:", str(e).split(": ")[-1], file=sys.stderr)
                recon_ms.append((time.perf_counter() - a) * 1e3)
        pending = None
    if pol.stopped:
        break
    if pending is None and now >= busy_until:
        c = pol.propose()
        if c is not None:
            pending, busy_until = c.frame, now + op.delay_s
total = time.perf_counter() - t0
out = {"scenario": args.scenario, "seed": args.seed, "frames_played": i + 1, "total_s": round(total, 2),
       "paper_total_s": "14.88 +- 0.49", "annotated": len(s.annotated_frames()), "stopped": pol.stopped,
       "score_ms_median": round(float(np.median(score_ms)), 2), "score_ms_p99": round(float(np.percentile(score_ms, 99)), 2),
       "reconstruct_ms_median": round(float(np.median(recon_ms)), 1) if recon_ms else None,
       "last_annotation_to_final_reconstruction_ms": round(recon_ms[-1], 1) if recon_ms else None}
if final is not None:
    out["final"] = {"landmarks": len(final.result.landmarks), **final.truth}
emit("experiment3", out)
s.close()
os.remove(p)
