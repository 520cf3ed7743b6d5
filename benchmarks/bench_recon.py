"""Acoustic structure from motion speed and behaviour (issue 13 targets; the paper's bundle adjustment
took 77.1 ms):
- batch Levenberg-Marquardt for 5 frames x 6 features (target <= 10 ms),
- one iSAM2 update after one more frame (target <= 5 ms),
- JCBB association of one frame's 6 clicks against 30 landmarks (target <= 5 ms),
- the track stage (each landmark's latest click moved into the new frame, then JCBB): 6 clicks against
  6 features clicked 50 ms before,
- how often each landmark initialisation converges (phi = 0 as the paper, or on the elevation arc),
- association correctness with shuffled ids on a simulated pool-x dive at 0.5 and 2 px click noise.

    .venv/bin/python benchmarks/bench_recon.py [--skip-sim]
"""

import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit, median_ms  # noqa: E402

from sonardesk.core.recon.association import jcbb, predict  # noqa: E402
from sonardesk.core.recon.graph import IncrementalRecon, ReconParams, solve_batch  # noqa: E402
from sonardesk.core.recon.synthetic import TARGET, orbit  # noqa: E402

res = {}
poses, clicks, pts = orbit(seed=1)
for init in ("arc", "zero-elevation"):
    res[f"batch_lm_5x6_{init}"] = median_ms(lambda: solve_batch(poses, clicks, ReconParams(init=init)), repeat=30)

upd = []
for rep in range(10):
    inc = IncrementalRecon(ReconParams())
    for k, f in enumerate(sorted(poses)):
        inc.add_frame(f, poses[f], [c for c in clicks if c.frame == f])
        if k >= 1:
            upd.append(inc.last_ms)
res["isam2_update_ms"] = {"median_ms": round(float(np.median(upd)), 3), "p90_ms": round(float(np.percentile(upd, 90)), 3),
                          "n": len(upd)}

# 30 landmarks: five targets side by side, each seen well; one frame's 6 clicks on the third
lms = {j: TARGET[j % 6] + np.array([0.0, 2.0 * (j // 6) - 4.0, 0.0]) for j in range(30)}
covs = {j: np.diag([0.05, 0.05, 0.2]) ** 2 for j in range(30)}
T = poses[20]
R = np.diag([0.02 ** 2, np.radians(0.2) ** 2])
from sonardesk.core.recon.sonar_factor import range_bearing  # noqa: E402
from sonardesk.core.recon.graph import pose3  # noqa: E402
z = np.array([range_bearing(pose3(T), lms[j])[0] for j in range(12, 18)])
pose_cov = np.diag([np.radians(0.1) ** 2] * 3 + [0.02 ** 2] * 3)


def assoc():
    preds = predict(T, lms, covs, R, pose_cov)
    return jcbb(z, preds, pose_cov=pose_cov)


h, _ = assoc()
res["jcbb_6_clicks_vs_30_landmarks"] = {**median_ms(assoc, repeat=30), "correct": h == list(range(12, 18))}

# the track stage: 6 features clicked 50 ms before (a view 5 cm and 0.5 degrees on), the new frame's 6 clicks
from sonardesk.core.recon.graph import Click  # noqa: E402
from sonardesk.core.recon.track_association import relative_pose_cov, track_predictions  # noqa: E402
from sonardesk.core.sonar.rotation import rpy_to_matrix  # noqa: E402
tp = ReconParams(nav_white=(0.02, 0.02, 0.02, *[np.radians(0.2)] * 3))
Tg = poses[20]
Tf = Tg.copy()
Tf[:3, :3] = Tg[:3, :3] @ rpy_to_matrix(0.0, 0.0, np.radians(0.5))
Tf[:3, 3] = Tg[:3, 3] + Tg[:3, :3] @ np.array([0.05, 0.0, 0.0])
prev = {j: (Click(20, *range_bearing(pose3(Tg), TARGET[j])[0][:2], landmark=j), Tg) for j in range(6)}
zt = np.array([range_bearing(pose3(Tf), TARGET[j])[0] for j in range(6)])


def track():
    preds = track_predictions(Tf, prev, tp, {})
    shared, own = relative_pose_cov(Tg, None, None, tp), {20: relative_pose_cov(Tg, None, None, tp)}
    for q in preds:
        q.S = q.S_own + q.Hb @ shared @ q.Hb.T + q.Hg @ own[20] @ q.Hg.T
    return jcbb(zt, preds, 0.9999, pose_cov=shared, group_cov=own)


h, _ = track()
res["track_stage_6_clicks_vs_6_recent"] = {**median_ms(track, repeat=30), "correct": h == list(range(6))}

# initialisation: which converges more often (within 3 sigma of the truth, or 10 cm) over noisy view sets
conv = {"arc": 0, "zero-elevation": 0}
runs = 40
err = {"arc": [], "zero-elevation": []}
for seed in range(runs):
    P, C, X = orbit(seed=100 + seed, n=5, arc=0.6)
    for init in conv:
        r = solve_batch(P, C, ReconParams(init=init))
        e = [float(np.linalg.norm(r.landmarks[j] - X[j])) for j in range(len(X))]
        ok = all(ei < max(3 * r.sigma(j), 0.10) for j, ei in enumerate(e))
        conv[init] += ok
        err[init].append(float(np.sqrt(np.mean(np.square(e)))))
res["initialisation"] = {k: {"converged": f"{v}/{runs}", "rms_error_cm_median": round(100 * float(np.median(err[k])), 2)}
                         for k, v in conv.items()}

if "--skip-sim" not in sys.argv:
    from sonardesk.core.proposal.scripted_operator import ScriptedOperator
    from sonardesk.core.recon.pipeline import reconstruct
    from sonardesk.core.session import SetFrameFeatures
    from sonardesk.core.session.ground_truth import GroundTruth
    from sonardesk.core.sim import simulate
    out = {}
    for px in (0.5, 2.0):
        rates, sses, shapes = [], [], []
        for seed in (21, 22, 23):
            p = tempfile.mktemp(suffix=".sonardesk")
            s = simulate("pool-x", p, seed=seed, frames=200, beams=128, bins=256)
            gt = GroundTruth(s)
            ok = [i for i in range(len(s)) if sum(f["visible"] for f in gt.frame(i, with_mask=False)["features"]) >= 3]
            op = ScriptedOperator(sigma_px=px, seed=seed)
            rng = np.random.default_rng(seed)
            for f in ok[::max(len(ok) // 6, 1)][:6]:
                c = op.annotate(s, f)
                if c:
                    s.commands.push(SetFrameFeatures(f, [c[i] for i in rng.permutation(len(c))]))   # ids shuffled
            rep = reconstruct(s)
            rates.append(rep.truth["association_correct"])
            sses.append(rep.truth["sse_cm2"])
            shapes.append(rep.truth.get("sse_shape_cm2", float("nan")))
            s.close()
            os.remove(p)
        out[f"{px}px"] = {"association_correct_mean": round(float(np.mean(rates)), 4), "sse_cm2_median": round(float(np.median(sses)), 1),
                          "sse_shape_cm2_median": round(float(np.nanmedian(shapes)), 1),
                          "dives": 3}
    res["pool_x_scripted_operator"] = out
emit("recon", res)
