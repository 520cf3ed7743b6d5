"""`sonardesk reconstruct SESSION [--frames A,B,...|annotated|proposed] [--init arc|zero-elevation] [--json]`
and `sonardesk reconstruct experiment table3|fig9 [--runs N] [--frames N] [--png FILE] [--weights W] [--pair T,P]`
(the paper's Sec. V-C)."""

from __future__ import annotations

import numpy as np

from sonardesk.core.errors import InputError
from sonardesk.core.session import Session

from .cli import print_json


def register(sub) -> None:
    p = sub.add_parser("reconstruct", help="3D landmarks from the annotated frames (acoustic structure from motion)")
    p.add_argument("session", help="the session, or the word experiment")
    p.add_argument("experiment", nargs="?", choices=["table3", "fig9"], help="with `experiment`: which one")
    p.add_argument("--runs", type=int, default=5, help="experiment table3: simulated dives")
    p.add_argument("--dive-frames", type=int, default=400, help="experiment: frames per simulated dive")
    p.add_argument("--png", help="experiment fig9: save the plot here")
    p.add_argument("--weights", metavar="W", help="experiment table3: another frame network's weights (default: the bundled)")
    p.add_argument("--pair", metavar="T,P", help="experiment table3: the queue's T_info,persist (default: the tuned pair)")
    p.add_argument("--frames", default="annotated",
                   help="annotated (default), proposed (accepted proposals), or frame numbers as shown (1-based): 12,40,77")
    p.add_argument("--init", choices=["arc", "zero-elevation"], default="arc",
                   help="landmark start: best point on the elevation arc from two views, or phi = 0 as the paper")
    p.add_argument("--fit", metavar="MODEL", help="fit this catalogue model to the landmarks (x, square, triangle, t, cinder)")
    p.add_argument("--fit-mode", choices=["rigid", "similarity"], default="rigid")
    p.add_argument("--export", metavar="FILE", help="write the result: .json, .ply, .vtm or .gltf")
    p.add_argument("--no-store", action="store_true", help="do not keep the result in the session")
    p.add_argument("--json", action="store_true", help="also every landmark with its covariance")
    p.set_defaults(func=run)


def parse_frames(spec: str):
    if spec in ("annotated", "proposed"):
        return spec
    try:
        return [int(x) - 1 for x in spec.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"--frames {spec!r}: give annotated, proposed or frame numbers like 12,40,77") from None


def parse_pair(spec: str | None):
    """--pair 0.3,4 -> the queue's (T_info, persist); None keeps the tuned pair."""
    if spec is None:
        return None
    from sonardesk.core.proposal.queue_defaults import QueueDefaults
    try:
        t, n = spec.split(",")
        t, n = float(t), int(n)
    except ValueError:
        raise InputError(f"--pair {spec!r}: give T_info,persist like 0.3,4") from None
    if not 0.0 <= t <= 1.0 or n < 1:
        raise InputError(f"--pair {spec!r}: T_info lies in 0..1 and persist is 1 or more")
    return QueueDefaults(t, n, "--pair")


def run_experiment(args) -> int:
    from sonardesk.core.recon import experiments
    from .progress import TextProgress
    if args.experiment == "table3":
        r = experiments.table3(args.runs, args.dive_frames, progress=TextProgress("table3"), weights=args.weights,
                               queue=parse_pair(args.pair))
        if not args.json:
            r = {"table": r["table"], "paper_sse_cm2": r["paper_sse_cm2"], "frames_per_dive": r["frames_per_dive"]}
    elif args.experiment == "fig9":
        r = experiments.fig9(frames=args.dive_frames, png=args.png)
    else:
        raise InputError("reconstruct experiment: name table3 or fig9")
    print_json(r)
    return 0


def run(args) -> int:
    if args.session == "experiment":
        return run_experiment(args)
    if args.experiment:
        raise InputError(f"{args.experiment}: give it after `reconstruct experiment`, not after a session")
    from sonardesk.core.recon import ReconParams, reconstruct, store
    from sonardesk.core.recon.graph import elevation_extent
    frames = parse_frames(args.frames)
    with Session.open(args.session) as s:
        params = ReconParams(aperture_v=elevation_extent(s.spec), init=args.init)
        rep = reconstruct(s, frames, params)
        out = {"session": args.session, **rep.to_dict(), "frames_used": [f + 1 for f in rep.frames_used],
               "frames_rejected": {str(int(k) + 1): v for k, v in rep.frames_rejected.items()}}
        fit = model = None
        if args.fit:
            from sonardesk.core.recon.object_fit import fit_model, load_model, pose_error
            from sonardesk.core.session.ground_truth import GroundTruth
            model = load_model(args.fit)
            f = fit_model(model, rep.result.landmarks, rep.result.covariances, args.fit_mode)
            fit = f.to_dict()
            truth = [o for o in GroundTruth(s).objects() if o.get("class") == args.fit]
            if truth:
                fit["error_vs_truth"] = pose_error(f, model, np.asarray(truth[0]["features"]))
            out["object_fit"] = fit
        if not args.no_store:
            out["stored_as"] = store(s, rep, params, frames)
        if args.export:
            from sonardesk.core.recon.export import export
            out["exported"] = str(export(rep.result.to_dict(), {"frames": rep.frames_used}, args.export, fit, model))
        if args.json:
            out["landmarks_xyz"] = {str(k): v.tolist() for k, v in rep.result.landmarks.items()}
            out["covariances"] = {str(k): v.tolist() for k, v in rep.result.covariances.items()}
    print_json(out)
    return 0
