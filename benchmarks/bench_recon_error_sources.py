"""Where a few-frame reconstruction's error comes from (JSON): random sets of 4 frames (>= 2 s apart, the
queue's T_motion) among those the scripted operator clicks on a simulated bay-cinder dive, reconstructed
with the dive's own navigation, without its white error, and with none at all, at several click noises.
Beside each set: the Cramer-Rao bound of its landmarks (core/recon/view_bound.py: sum over landmarks of
the trace of the inverse Fisher information of the (r, theta) clicks at the true points and poses, cm^2),
which says how good the views are for triangulation, apart from what the solver does.

The same frames and the same operator seeds in every condition, so the conditions compare set by set.

    .venv/bin/python benchmarks/bench_recon_error_sources.py [--seed 51] [--sets 40] [--sigmas 0,0.5,2]
"""

import argparse
import os
import sys
from dataclasses import replace

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402
from scipy.stats import spearmanr  # noqa: E402

import sonardesk.core.sim.scenarios as scenarios  # noqa: E402
from sonardesk.core.proposal.scripted_operator import ScriptedOperator  # noqa: E402
from sonardesk.core.recon.experiments import annotate_frames, clear_annotations, score_frames, simulated_dive  # noqa: E402
from sonardesk.core.recon.pipeline import sonar_poses  # noqa: E402
from sonardesk.core.recon.view_bound import views_bound_cm2  # noqa: E402
from sonardesk.core.session.ground_truth import GroundTruth  # noqa: E402
from sonardesk.core.sim.trajectories import NavNoise  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--seed", type=int, default=51)
ap.add_argument("--sets", type=int, default=40)
ap.add_argument("--views", type=int, default=4)
ap.add_argument("--sigmas", default="0,0.5,2", help="click noise in display pixels (Table III uses 0.5)")
args = ap.parse_args()
SCENE = "bay-cinder"
base = scenarios.SCENARIOS[SCENE]
NAV = {"navigation as simulated": base.nav_noise,
       "no white error (drift only)": replace(base.nav_noise, white_xyz=0.0, white_rpy=0.0),
       "no navigation error": NavNoise(0.0, 0.0, 0.0, 0.0, 0.0)}


def clickable(s, gt) -> tuple[list[int], dict]:
    """Frames with 3+ visible features, and each one's true (r, theta, phi) per feature."""
    ok, seen = [], {}
    for f in range(len(s)):
        vis = [x for x in gt.frame(f, with_mask=False)["features"] if x["visible"]][:6]
        if len(vis) >= 3:
            ok.append(f)
            seen[f] = {(x["object"], x["id"]): (x["r"], x["theta"], x["phi"]) for x in vis}
    return ok, seen


sigmas = [float(v) for v in args.sigmas.split(",")]
picks, out = None, {"scenario": SCENE, "seed": args.seed, "views": args.views, "sets": args.sets, "conditions": {}}
for nav_name, noise in NAV.items():
    scenarios.SCENARIOS[SCENE] = replace(base, nav_noise=noise)
    with simulated_dive(SCENE, args.seed, 400) as s:
        gt = GroundTruth(s)
        ok, seen = clickable(s, gt)
        t = s.frames.timestamps * 1e-9
        if picks is None:                       # the same sets in every condition
            rng = np.random.default_rng(args.seed)
            picks = []
            while len(picks) < args.sets:
                p = sorted(rng.choice(ok, args.views, replace=False).tolist())
                if np.all(np.diff(t[p]) >= 2.0):
                    picks.append(p)
            out["clickable_frames"] = len(ok)
        true_poses = None
        for sigma in sigmas if nav_name == "no navigation error" else [0.5]:
            rows = []
            for k, p in enumerate(picks):
                op = ScriptedOperator(sigma_px=sigma, seed=args.seed * 100 + k)
                annotate_frames(s, p, op)
                rows.append(score_frames(s, s.annotated_frames()))
                clear_annotations(s)
            solved = [r for r in rows if r.get("sse_cm2") is not None]
            sse = np.array([r["sse_cm2"] for r in solved])
            shape = np.array([r["sse_shape_cm2"] for r in solved])
            elev = np.array([r["sse_split_cm2"]["elevation"] for r in solved])
            d = {"solved": len(solved), "sse_median_cm2": round(float(np.median(sse)), 1), "sse_mean_cm2": round(float(np.mean(sse)), 1),
                 "shape_median_cm2": round(float(np.median(shape)), 2), "shape_mean_cm2": round(float(np.mean(shape)), 2),
                 "elevation_share_median": round(float(np.median(elev / np.maximum(sse, 1e-9))), 3) if sigma else None}
            if nav_name == "no navigation error" and sigma > 0:
                if true_poses is None:
                    true_poses = {f: T for f, T in sonar_poses(s, sorted(set().union(*picks))).items()}
                op = ScriptedOperator()
                c = np.array([views_bound_cm2(true_poses, seen, p, sigma * op.px_m) for p, r in zip(picks, rows) if r.get("sse_cm2") is not None])
                d["crlb"] = {"median_cm2": round(float(np.median(c)), 1), "best_set_cm2": round(float(np.min(c)), 1),
                             "worst_set_cm2": round(float(np.max(c)), 1),
                             "spearman_with_sse": round(float(spearmanr(c, sse)[0]), 2),
                             "spearman_with_shape": round(float(spearmanr(c, shape)[0]), 2),
                             "sse_median_of_the_better_half_cm2": round(float(np.median(sse[c <= np.median(c)])), 1),
                             "sse_median_of_the_worse_half_cm2": round(float(np.median(sse[c > np.median(c)])), 1)}
            out["conditions"][f"{nav_name}, clicks {sigma:g} px"] = d
scenarios.SCENARIOS[SCENE] = base
emit("recon_error_sources", out)
