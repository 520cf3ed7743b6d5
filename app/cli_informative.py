"""`sonardesk informative train|score|experiment` and `sonardesk propose`."""

from __future__ import annotations

from sonardesk.core.errors import InputError

import numpy as np

from sonardesk.core.proposal.policy import POLICIES
from sonardesk.core.session import Session
from sonardesk.core.sim.fitted import ACOUSTICS_KINDS
from sonardesk.core.sim.recording import RECORDING_KINDS

from .cli import print_json
from .progress import TextProgress


def register(sub) -> None:
    p = sub.add_parser("informative", help="informative-frame networks (active-labelling paper)")
    ss = p.add_subparsers(dest="informative_cmd", metavar="SUBCOMMAND", required=True)
    t = ss.add_parser("train", help="train a frame scorer on sessions with informative labels")
    t.add_argument("sessions", nargs="+")
    t.add_argument("--workers", type=int, help="prepare the frames on a local Dask cluster of N workers")
    t.add_argument("--scheduler", help="... or on a running Dask scheduler (tcp://HOST:8786)")
    t.add_argument("--out", required=True, help="weights file (.safetensors)")
    t.add_argument("--arch", default="atrous", choices=["atrous", "combined", "multirate", "kim2", "cnn3"])
    t.add_argument("--epochs", type=int, default=12)
    t.add_argument("--seed", type=int, default=0)
    t.set_defaults(func=run_train)
    s = ss.add_parser("score", help="store n_info for every frame (and print AP when there is ground truth)")
    s.add_argument("session")
    s.add_argument("--weights", help="a weights file (default: the session's chosen network: the newest trained in "
                                     "it, else the bundled atrous weights)")
    s.add_argument("--json", action="store_true", help="print one score per frame")
    s.set_defaults(func=run_score)
    e = ss.add_parser("experiment", help="Table II on simulated pool data")
    e.add_argument("--runs", type=int, default=3)
    e.add_argument("--x-frames", type=int, default=600)
    e.add_argument("--seed-frames", type=int, default=300)
    e.add_argument("--test-frames", type=int, default=400)
    e.add_argument("--epochs", type=int, default=10)
    e.add_argument("--recording", choices=RECORDING_KINDS, default="native",
                   help="simulated pings as the sonar stores them (8-bit compressed as fitted to the real pictures), "
                        "through stop 27's full-scale chain, or as the old 16-bit linear counts")
    e.add_argument("--acoustics", choices=ACOUSTICS_KINDS, default="fitted",
                   help="the sonar's acoustics fitted to real pictures (speckle grain, crosstalk, rows, gain spread) "
                        "or the scenario's plain ones (with --recording full-scale: the dives of stops 27-37)")
    e.add_argument("--json", action="store_true")
    e.set_defaults(func=run_experiment)
    w = ss.add_parser("sweep", help="architecture sweep scored by AP over repeated runs")
    w.add_argument("train_session")
    w.add_argument("val_session")
    w.add_argument("--families", nargs="+", default=["atrous", "combined", "multirate"])
    w.add_argument("--runs", type=int, default=3)
    w.add_argument("--epochs", type=int, default=8)
    w.add_argument("--limit", type=int, help="at most this many configurations per family")
    w.set_defaults(func=run_sweep)
    q = sub.add_parser("propose", help="run the proposal queue over a recorded session as if live")
    q.add_argument("session")
    q.add_argument("--policy", default="atrous-views", choices=list(POLICIES),
                   help="atrous-views (default): the atrous candidates, chosen for the views' triangulation once a "
                        "frame is annotated; atrous: the paper's, the candidate of highest n_info")
    q.add_argument("--operator", default="scripted", choices=["scripted"])
    q.add_argument("--t-info", type=float, help="default: the queue's for the network (0.99, the paper's, "
                   "for weights that suggest none)")
    q.add_argument("--persist", type=int, help="a candidate's score must hold for this many frames (default: as "
                   "T_info; 1 is the paper's rule)")
    q.add_argument("--t-motion", type=float, default=2.0)
    q.add_argument("--n-thresh", type=int, default=5)
    q.add_argument("--weights")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=run_propose)


def _labels(s: Session) -> np.ndarray:
    from sonardesk.core.session.ground_truth import GroundTruth
    y = np.full(len(s), -1)
    gt = GroundTruth(s).informative() if GroundTruth(s) else None
    if gt is not None:
        y = gt.astype(int)
    for f, v in s.frame_labels().items():   # the operator's labels win over ground truth
        y[f] = int(v)
    return y


def run_train(args) -> int:
    from sonardesk.core.informative.data import prepare_many
    from sonardesk.core.informative.fit import fit_frame_scorer
    from sonardesk.core.informative.scoring import save_weights
    xs, ys, jobs, kept = [], [], [], []
    distributed = bool(getattr(args, "workers", None) or getattr(args, "scheduler", None))
    for path in args.sessions:
        with Session.open(path) as s:
            y = _labels(s)
            keep = np.flatnonzero(y >= 0)
            if keep.size == 0:
                raise InputError(f"{path}: no informative labels or ground truth")
            kept.append(keep)
            if distributed:
                jobs.append((str(path), keep))
            else:
                xs.append(prepare_many(s.frames[int(i)] for i in keep))
            ys.append(y[keep])
    if distributed:                              # frame reading and preparation spread over the cluster
        from sonardesk.core.batch import open_client
        from sonardesk.core.batch.campaign import prepared_frames
        client = open_client(args.scheduler, args.workers)
        try:
            xs = prepared_frames(client, jobs)
        finally:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None:
                cluster.close()
    x, y = np.concatenate(xs), np.concatenate(ys)
    frames = np.concatenate(kept)                # calibrated on the latest fifth of each session's frames
    groups = np.concatenate([np.full(len(k), i) for i, k in enumerate(kept)])
    f = fit_frame_scorer(x, y, frames, groups, args.arch, args.epochs, args.seed, progress=TextProgress("train"))
    save_weights(f.model, args.arch, {}, args.out, {"frames": int(len(y)), "informative": float(y.mean()),
                                                    "sessions": [str(p) for p in args.sessions], "epochs": args.epochs,
                                                    **f.meta()})
    print_json({"weights": args.out, "arch": args.arch, "frames": int(len(y)), "loss": f.losses,
                "held_back_frames": f.held_back, "suggested_t_info": f.suggested_t_info, "restarts": f.restarts})
    return 0


def run_score(args) -> int:
    from sklearn.metrics import average_precision_score
    with Session.open(args.session) as s:
        sc = _scorer(s, args.weights)
        n_info = sc.score_session(s, progress=TextProgress("score"))
        y = _labels(s)
        out = {"session": args.session, "model": sc.name, "weights": sc.weights.key, "weights_origin": sc.weights.origin,
               "frames": len(n_info), "mean_n_info": float(n_info.mean())}
        if (y >= 0).any() and len(set(y[y >= 0])) > 1:
            out["average_precision"] = float(average_precision_score(y[y >= 0], n_info[y >= 0]))
        if args.json:
            out["n_info"] = [round(float(v), 5) for v in n_info]
    print_json(out)
    return 0


def run_experiment(args) -> int:
    from sonardesk.core.informative.experiment import run_experiment as run
    r = run(runs=args.runs, x_frames=args.x_frames, seed_frames=args.seed_frames, test_frames=args.test_frames,
            epochs=args.epochs, progress=TextProgress("experiment"), recording=args.recording,
            acoustics=args.acoustics)
    if not args.json:
        r = {m: {k: f"{v['mean']:.2f} ± {v['std']:.2f}" for k, v in d.items()} for m, d in r["table"].items()}
    print_json(r)
    return 0


def run_sweep(args) -> int:
    from sonardesk.core.informative.data import prepare_many
    from sonardesk.core.informative.sweep import sweep
    data = []
    for path in (args.train_session, args.val_session):
        with Session.open(path) as s:
            y = _labels(s)
            keep = np.flatnonzero(y >= 0)
            data += [prepare_many(s.frames[int(i)] for i in keep), y[keep]]
    print_json(sweep(*data, families=args.families, runs=args.runs, epochs=args.epochs, limit=args.limit,
                     progress=TextProgress("sweep")))
    return 0


def _scorer(s, weights_path):
    """--weights FILE, else the session's chosen network (trained in it, or the bundled weights)."""
    from sonardesk.core.informative import weights
    from sonardesk.core.informative.scoring import FrameScorer
    return FrameScorer.load(weights_path) if weights_path else weights.scorer(s)


def run_propose(args) -> int:
    from sonardesk.core.proposal.policy import make_policy
    from sonardesk.core.proposal.queue_defaults import QueueDefaults, queue_defaults
    from sonardesk.core.proposal.scripted_operator import ScriptedOperator, run_queue
    from sonardesk.core.proposal.view_policy import SessionViews
    with Session.open(args.session) as s:
        scores = np.zeros(len(s))
        qd = QueueDefaults(0.99, 1, "paper")
        if args.policy in ("atrous", "atrous-views", "informative"):
            sc = _scorer(s, args.weights)
            qd = queue_defaults(sc.weights.sha256, sc.meta)
            scores = s.scores(sc.weights)
            if np.isnan(scores).any():
                scores = sc.score_session(s)
        n = len(s)
        t_info = qd.t_info if args.t_info is None else args.t_info
        persist = qd.persist if args.persist is None else args.persist
        if persist < 1:
            raise InputError(f"{args.session}: --persist must be at least 1 frame (got {persist})")
        pol = make_policy(args.policy, t_info=t_info, persist=persist, t_motion_s=args.t_motion, n_thresh=args.n_thresh,
                          every=max(n // max(args.n_thresh, 1), 1), views=SessionViews(s))
        r = run_queue(s, pol, ScriptedOperator(), np.nan_to_num(scores))
        r = {"t_info": t_info, "persist": persist, **r}
    if not args.json:
        r = {k: v for k, v in r.items() if k != "proposals"} | {"frames": [p["frame"] for p in r["proposals"]]}
    print_json(r)
    return 0
