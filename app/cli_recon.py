"""`sonardesk reconstruct SESSION [--frames A,B,...|annotated|proposed] [--init arc|zero-elevation] [--json]`."""

from __future__ import annotations

import numpy as np

from sonardesk.core.errors import InputError
from sonardesk.core.session import Session

from .cli import print_json


def register(sub) -> None:
    p = sub.add_parser("reconstruct", help="3D landmarks from the annotated frames (acoustic structure from motion)")
    p.add_argument("session")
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


def run(args) -> int:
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
