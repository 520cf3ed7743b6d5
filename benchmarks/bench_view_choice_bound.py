"""How much could the atrous queue gain by choosing its views for triangulation? (JSON)

Three queues on the same candidates: the atrous queue (Table III's row); atrous-views
(core/proposal/view_policy.py), which picks by the bound of what was clicked so far, with no truth; and an
upper bound, not a policy: at each Ready, among the candidates the queue holds (InformationGreedy's N,
the same T_info and T_motion), an oracle proposes the one whose views, with those already annotated,
have the lowest Cramer-Rao bound (core/recon/view_bound.py) at the simulator's true features, with the
elevation a priori uniform over the aperture. It knows which features each candidate shows, which no
live policy can. The first proposal is the queue's own (no views yet). The same dives, operators and
scores as Table III's atrous row; each run reconstructed and scored the same way.

    .venv/bin/python benchmarks/bench_view_choice_bound.py [--seeds 51,52,53,54,55] [--operators 5]
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
import numpy as np  # noqa: E402
from _util import emit  # noqa: E402

from sonardesk.core.informative.scoring import FrameScorer  # noqa: E402
from sonardesk.core.proposal.queue_defaults import queue_defaults  # noqa: E402
from sonardesk.core.proposal.policy import InformationGreedy  # noqa: E402
from sonardesk.core.proposal.scripted_operator import ScriptedOperator, run_queue  # noqa: E402
from sonardesk.core.proposal.view_policy import SessionViews, ViewAwareGreedy  # noqa: E402
from sonardesk.core.recon.experiments import annotate_frames, clear_annotations, score_frames, simulated_dive  # noqa: E402
from sonardesk.core.recon.graph import elevation_extent  # noqa: E402
from sonardesk.core.recon.pipeline import sonar_poses  # noqa: E402
from sonardesk.core.recon.view_bound import views_bound_cm2  # noqa: E402
from sonardesk.core.session.ground_truth import GroundTruth  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--seeds", default="51,52,53,54,55")
ap.add_argument("--operators", type=int, default=5)
ap.add_argument("--sigma-px", type=float, default=0.5)
args = ap.parse_args()


class BoundOracle(InformationGreedy):
    """InformationGreedy whose pick, once a view is annotated, is the candidate of least views bound."""

    def attach(self, session, sigma_r: float, aperture: float) -> None:
        self.session, self.gt, self.sigma_r, self.aperture = session, GroundTruth(session), sigma_r, aperture
        self.views, self.seen, self.choices = [], {}, []

    def _features(self, f: int) -> dict:
        if f not in self.seen:
            vis = [x for x in self.gt.frame(f, with_mask=False)["features"] if x["visible"]][:6]
            self.seen[f] = {(x["object"], x["id"]): (x["r"], x["theta"], x["phi"]) for x in vis}
        return self.seen[f]

    def _pick(self):
        ok = [c for c in self.candidates if len(self._features(c.frame)) >= 3]
        if not self.views or not ok:
            return super()._pick()
        poses = sonar_poses(self.session, [c.frame for c in ok] + self.views)
        c = min(ok, key=lambda c: views_bound_cm2(poses, self.seen, self.views + [c.frame], self.sigma_r, self.aperture))
        self.choices.append(len(ok))
        return c

    def result(self, accepted: bool, clicks=None) -> None:
        if accepted:
            self.views.append(self.proposed[-1].frame)
        super().result(accepted, clicks)


def summary(rows: list[dict]) -> dict:
    ok = [r for r in rows if r.get("sse_cm2") is not None]
    a, s = np.array([r["sse_cm2"] for r in ok]), np.array([r["sse_shape_cm2"] for r in ok])
    return {"reconstructions": len(ok), "of": len(rows), "sse_median_cm2": round(float(np.median(a)), 1),
            "sse_mean_cm2": round(float(np.mean(a)), 1), "shape_median_cm2": round(float(np.median(s)), 2),
            "shape_mean_cm2": round(float(np.mean(s)), 2), "frames_mean": round(float(np.mean([r["frames"] for r in ok])), 2)}


rows = {"atrous (ours)": [], "atrous-views (no truth)": [], "bound oracle": []}
POLICY = {"atrous (ours)": InformationGreedy, "atrous-views (no truth)": ViewAwareGreedy, "bound oracle": BoundOracle}
differ, differ_views, pool = 0, 0, []
for seed in [int(v) for v in args.seeds.split(",")]:
    with simulated_dive("bay-cinder", seed, 400) as s:
        scores = FrameScorer.load().score_session(s)
        qd = queue_defaults()
        for k in range(args.operators):
            op_seed = seed * 10 + k
            picked = {}
            for name in rows:
                pol = POLICY[name](t_info=qd.t_info, persist=qd.persist, t_motion_s=2.0, n_thresh=5)
                if isinstance(pol, ViewAwareGreedy):
                    pol.views = SessionViews(s)
                if isinstance(pol, BoundOracle):
                    pol.attach(s, args.sigma_px * ScriptedOperator().px_m, elevation_extent(s.spec))
                q = run_queue(s, pol, ScriptedOperator(sigma_px=args.sigma_px, seed=op_seed), scores, write=False)
                fr = [p["frame"] for p in q["proposals"] if p["accepted"]]
                annotate_frames(s, fr, ScriptedOperator(sigma_px=args.sigma_px, seed=op_seed))
                rows[name].append({"seed": seed, "operator": k, "frames_used": fr, **score_frames(s, fr)})
                clear_annotations(s)
                picked[name] = fr
                pool += getattr(pol, "choices", [])
            differ += picked["atrous (ours)"] != picked["bound oracle"]
            differ_views += picked["atrous (ours)"] != picked["atrous-views (no truth)"]
emit("view_choice_bound", {"seeds": args.seeds, "operators": args.operators, "click_px": args.sigma_px,
                           "runs_where_the_oracle_chose_other_frames": differ,
                           "runs_where_atrous_views_chose_other_frames": differ_views,
                           "candidates_per_choice_median": float(np.median(pool)) if pool else None,
                           "summary": {k: summary(v) for k, v in rows.items()},
                           "runs": {k: [{kk: r.get(kk) for kk in ("seed", "operator", "frames_used", "sse_cm2", "sse_shape_cm2")}
                                        for r in v] for k, v in rows.items()}})
