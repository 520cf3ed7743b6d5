"""The active-labelling paper's reconstruction experiments on simulated dives (Sec. V-C):

- Table III: reconstruction SSE for every frame, every informative frame (annotated off the clock: they
  cannot be annotated live), naive subsampling to as many frames as ours, Huang and Kaess's random
  proposal with association rejection, and our atrous proposal with N_thresh = 5 (T_info and persistence:
  the queue's pair for the bundled weights, core/proposal/queue_defaults.py); also atrous-views, the
  same candidates chosen for the views' triangulation (core/proposal/view_policy.py). Ours, atrous-views
  and Huang-Kaess run with the same scripted operators (`hk_runs` of them per dive), so each gives pairs.
- Fig. 9: all k-subsets (k = 3..6) of 7 proposed frames: SSE mean and variance per k.

SSE (cm^2) is the sum over landmarks of the squared 3D error against the simulator's true feature
positions. Two are reported: absolute (landmarks in the navigation's world, so the DVL/INS drift of the
simulated vehicle is in it) and shape (after the best rigid fit of landmarks to truth: what the
reconstruction itself got right). The paper states only one; its vehicle's navigation was better than
our simulator's drifting one.
"""

from __future__ import annotations

import itertools
import os
import tempfile
from contextlib import contextmanager

import numpy as np

from ..errors import InputError
from ..proposal.policy import make_policy
from ..proposal.queue_defaults import QueueDefaults, queue_defaults
from ..proposal.scripted_operator import ScriptedOperator, run_queue
from ..proposal.view_policy import SessionViews
from ..session.ground_truth import GroundTruth
from ..session.operator_commands import SetFrameFeatures
from ..session.session import Session
from .graph import ReconParams, elevation_extent
from .pipeline import reconstruct

VIEWS = "atrous-views (ours, views chosen)"
PAPER_TABLE3 = {"every frame": 8761.9, "every informative frame": 16.37, "subsample": 71.24,
                "huang-kaess random": "18.42 +- 6.47", "atrous (ours)": "13.12 +- 3.72"}


def annotate_frames(s: Session, frames, op: ScriptedOperator) -> list[int]:
    """The scripted operator clicks each frame (where it finds 3+ features); returns those annotated."""
    done = []
    for f in frames:
        c = op.annotate(s, int(f))
        if c:
            s.commands.push(SetFrameFeatures(int(f), c))
            done.append(int(f))
    return done


def score_frames(s: Session, frames: list[int]) -> dict:
    """Reconstruct from these frames' clicks and score it against the simulator's truth (absolute and
    shape SSE, its range/bearing/elevation split, association, the navigation's error); a set the
    reconstruction refuses gives its reason instead."""
    try:
        rep = reconstruct(s, frames, ReconParams(aperture_v=elevation_extent(s.spec)))
    except InputError as e:
        return {"frames": len(frames), "failed": str(e).split(": ", 1)[-1]}
    t = rep.truth
    return {"frames": len(rep.frames_used), "rejected": len(rep.frames_rejected), "sse_cm2": t.get("sse_cm2"),
            "sse_shape_cm2": t.get("sse_shape_cm2"), "association_correct": t.get("association_correct"),
            "sse_split_cm2": t.get("sse_split_cm2"),
            "solve_ms": round(rep.result.solve_ms, 1), **_nav_error(s, rep.frames_used)}


def _nav_error(s: Session, frames: list[int]) -> dict:
    """How wrong the navigation was at the frames a reconstruction used: the RMS of its position error
    (cm), and the time they span (s). The absolute SSE carries this offset; the shape SSE does not."""
    gt = GroundTruth(s)
    errs = []
    for f in frames:
        g = gt.frame(int(f), with_mask=False)
        if g is not None:
            errs.append(np.subtract(s.pose_of_frame(int(f)).xyz, g["pose"]["xyz"]))
    if not errs:
        return {}
    t = s.frames.timestamps[[int(f) for f in frames]]
    return {"nav_error_cm": round(float(100 * np.sqrt(np.mean(np.sum(np.square(errs), 1)))), 2),
            "span_s": round(float((t.max() - t.min()) / 1e9), 2)}


@contextmanager
def simulated_dive(scenario: str, seed: int, frames: int):
    """A simulated dive in a temporary file, removed afterwards."""
    from ..sim import simulate
    path = tempfile.mktemp(suffix=".sonardesk")
    s = simulate(scenario, path, seed=seed, frames=frames, beams=128, bins=200)
    try:
        yield s
    finally:
        s.close()
        for p in (path, path + "-wal", path + "-shm"):
            if os.path.exists(p):
                os.remove(p)


def clear_annotations(s: Session) -> None:
    """Remove every frame's clicks (as undoable commands), so the next method starts from none."""
    for f in s.annotated_frames():
        s.commands.push(SetFrameFeatures(f, []))


def _queue_and_click(s: Session, policy, scores, sigma_px: float, op_seed: int) -> tuple[list[int], int]:
    """The queue played live with one scripted operator; the frames it accepted, clicked again by the same
    operator (same seed, so the same clicks) and stored. Returns (accepted frames, frames proposed)."""
    q = run_queue(s, policy, ScriptedOperator(sigma_px=sigma_px, seed=op_seed), scores, write=False)
    frames = [p["frame"] for p in q["proposals"] if p["accepted"]]
    annotate_frames(s, frames, ScriptedOperator(sigma_px=sigma_px, seed=op_seed))
    return frames, len(q["proposals"])


def table3_run(seed: int, frames: int = 400, scenario: str = "bay-cinder", scores_fn=None, hk_runs: int = 5,
               sigma_px: float = 0.5, queue: QueueDefaults | None = None) -> dict:
    """One dive: every method's SSE. scores_fn(session) -> n_info per frame (default: the bundled weights);
    queue: the atrous policies' (T_info, persist) (default: the pair tuned for the bundled weights)."""
    from ..informative.scoring import FrameScorer
    with simulated_dive(scenario, seed, frames) as s:
        gt = GroundTruth(s)
        y = gt.informative()
        scores = scores_fn(s) if scores_fn else FrameScorer.load().score_session(s)
        q = queue or queue_defaults()
        out = {"seed": seed, "queue": {"t_info": q.t_info, "persist": q.persist, "source": q.source}}
        # ours and Huang-Kaess with the same operators (one per run, paired): the atrous queue live,
        # N_thresh = 5, the operator busy 2.6 s per frame; random proposal with association rejection
        ops = [seed * 10 + k for k in range(max(hk_runs, 1))]
        mine, views, hk = [], [], []
        for k, op_seed in enumerate(ops):
            pol = make_policy("atrous", t_info=q.t_info, persist=q.persist, t_motion_s=2.0, n_thresh=5)
            ours, n = _queue_and_click(s, pol, scores, sigma_px, op_seed)
            mine.append({**score_frames(s, ours), "proposed": n})
            clear_annotations(s)
            # the same candidates, chosen for the views' triangulation once a frame is annotated
            pol = make_policy("atrous-views", t_info=q.t_info, persist=q.persist, t_motion_s=2.0, n_thresh=5,
                              views=SessionViews(s))
            fr, n = _queue_and_click(s, pol, scores, sigma_px, op_seed)
            views.append({**score_frames(s, fr), "proposed": n})
            clear_annotations(s)
            if k == 0:                         # naive subsampling to as many frames as ours got
                sub = np.linspace(0, len(s) - 1, max(len(ours), 3)).astype(int).tolist()
                annotate_frames(s, sub, ScriptedOperator(sigma_px=sigma_px, seed=op_seed))
                out["subsample"] = score_frames(s, s.annotated_frames())
                clear_annotations(s)
            _, n = _queue_and_click(s, make_policy("random", rate=0.05, n_thresh=5, seed=op_seed), scores, sigma_px, op_seed)
            hk.append({**score_frames(s, s.annotated_frames()), "proposed": n})
            clear_annotations(s)
        out["atrous (ours)"] = mine
        out[VIEWS] = views
        out["huang-kaess random"] = hk
        inf = np.flatnonzero(y == 1).tolist()
        annotate_frames(s, inf, ScriptedOperator(sigma_px=sigma_px, seed=seed))
        out["every informative frame"] = score_frames(s, s.annotated_frames())
        clear_annotations(s)
        annotate_frames(s, range(len(s)), ScriptedOperator(sigma_px=sigma_px, seed=seed))
        out["every frame"] = score_frames(s, s.annotated_frames())
        return out


def _stat(xs):
    xs = [x for x in xs if x is not None]
    return {"mean": round(float(np.mean(xs)), 2), "std": round(float(np.std(xs)), 2), "n": len(xs)} if xs else None


def table3(runs: int = 5, frames: int = 400, seed0: int = 51, progress=None, weights=None,
           queue: QueueDefaults | None = None) -> dict:
    """Table III over `runs` dives (seeds seed0...). weights: another frame network's file (default: the
    bundled one); queue: another (T_info, persist) for the atrous policies (default: the tuned pair)."""
    from ..informative.scoring import FrameScorer
    scorer = FrameScorer.load(weights) if weights else None
    per = []
    for k in range(runs):
        per.append(table3_run(seed0 + k, frames, scores_fn=scorer.score_session if scorer else None, queue=queue))
        if progress is not None:
            progress(k + 1, runs)
    return summarize_table3(per, frames)


def summarize_table3(per: list[dict], frames: int = 400) -> dict:
    """Table III from the dives' runs (table3_run's), so runs made apart can be joined."""
    methods = ["every frame", "every informative frame", "subsample", "huang-kaess random", "atrous (ours)", VIEWS]
    summary = {}
    for m in methods:
        rows = [r for run in per if m in run for r in (run[m] if isinstance(run[m], list) else [run[m]])]
        summary[m] = {"sse_cm2": _stat([r.get("sse_cm2") for r in rows]),
                      "sse_shape_cm2": _stat([r.get("sse_shape_cm2") for r in rows]),
                      "frames": _stat([r.get("frames") for r in rows]),
                      "nav_error_cm": _stat([r.get("nav_error_cm") for r in rows]),
                      "sse_split_cm2": {k: _stat([(r.get("sse_split_cm2") or {}).get(k) for r in rows])
                                        for k in ("range", "bearing", "elevation")},
                      "span_s": _stat([r.get("span_s") for r in rows]),
                      "failed": sum("failed" in r for r in rows)}
    return {"table": summary, "paired": _paired(per), "paper_sse_cm2": PAPER_TABLE3, "runs": per, "frames_per_dive": frames}


def _paired(per: list[dict]) -> dict:
    """Ours against Huang-Kaess, operator by operator: where both reconstruct, which is lower; and where
    only one does."""
    both = lower = only_ours = only_hk = 0
    for run in per:
        for a, b in zip(run["atrous (ours)"], run["huang-kaess random"]):
            ea, eb = a.get("sse_cm2"), b.get("sse_cm2")
            if ea is not None and eb is not None:
                both += 1
                lower += ea < eb
            else:
                only_ours += ea is not None and eb is None
                only_hk += eb is not None and ea is None
    out = {"pairs_both_reconstructed": both, "ours_lower": lower, "only_ours_reconstructed": only_ours,
           "only_huang_kaess_reconstructed": only_hk}
    pairs = [(a, b) for run in per for a, b in zip(run.get(VIEWS, []), run["atrous (ours)"])
             if a.get("sse_shape_cm2") is not None and b.get("sse_shape_cm2") is not None]
    if pairs:                 # the views' choice against the score's, operator by operator
        out["views_against_atrous"] = {"pairs": len(pairs), "different": sum(a["sse_cm2"] != b["sse_cm2"] for a, b in pairs),
                                       "shape_lower": sum(a["sse_shape_cm2"] < b["sse_shape_cm2"] for a, b in pairs),
                                       "shape_higher": sum(a["sse_shape_cm2"] > b["sse_shape_cm2"] for a, b in pairs),
                                       "absolute_lower": sum(a["sse_cm2"] < b["sse_cm2"] for a, b in pairs)}
    return out


def fig9(seed: int = 61, frames: int = 400, n_proposed: int = 7, scenario: str = "pool-x", png: str | None = None) -> dict:
    """SSE over all k-subsets of 7 frames the atrous queue proposed (N_thresh raised to 7)."""
    from ..informative.scoring import FrameScorer
    with simulated_dive(scenario, seed, frames) as s:
        scores = FrameScorer.load().score_session(s)
        qd = queue_defaults()
        pol = make_policy("atrous", t_info=qd.t_info, persist=qd.persist, t_motion_s=1.0, n_thresh=n_proposed)
        q = run_queue(s, pol, ScriptedOperator(seed=seed, delay_s=1.0), scores, write=False)
        got = [p["frame"] for p in q["proposals"] if p["accepted"]][:n_proposed]
        annotate_frames(s, got, ScriptedOperator(sigma_px=0.5, seed=seed))
        out = {"frames": got, "per_k": {}}
        for k in range(3, min(6, len(got)) + 1):
            vals, shapes = [], []
            for combo in itertools.combinations(got, k):
                r = score_frames(s, list(combo))
                if r.get("sse_cm2") is not None:
                    vals.append(r["sse_cm2"])
                    shapes.append(r["sse_shape_cm2"])
            out["per_k"][k] = {"combinations": len(vals), "sse_median": round(float(np.median(vals)), 2) if vals else None,
                               "shape_median": round(float(np.median(shapes)), 2) if shapes else None,
                               "sse_mean": round(float(np.mean(vals)), 2) if vals else None,
                               "sse_var": round(float(np.var(vals)), 2) if vals else None,
                               "shape_mean": round(float(np.mean(shapes)), 2) if shapes else None,
                               "shape_var": round(float(np.var(shapes)), 2) if shapes else None}
        if png and out["per_k"]:
            _plot_fig9(out, png)
            out["png"] = png
        return out


def _plot_fig9(out: dict, png: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ks = sorted(out["per_k"])
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4))
    for a, key, title in ((ax[0], "sse", "absolute SSE (cm²)"), (ax[1], "shape", "shape SSE (cm²)")):
        m = [out["per_k"][k][f"{key}_mean"] for k in ks]
        md = [out["per_k"][k][f"{key}_median"] for k in ks]
        sd = [np.sqrt(out["per_k"][k][f"{key}_var"]) for k in ks]
        a.errorbar(ks, m, yerr=sd, marker="o", capsize=4, label="mean ± sd")
        a.plot(ks, md, "s--", label="median")
        a.set_yscale("log")
        a.set_xlabel("frames used (k of 7 proposed)")
        a.set_title(title)
        a.set_xticks(ks)
        a.legend()
    fig.suptitle("Fig. 9 on simulated pool-x: SSE over all k-subsets of 7 proposed frames")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
