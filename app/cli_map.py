"""`sonardesk map SESSION [--catalogue DIR] [--resolution M] [--delta-ne M] [--json]`,
`sonardesk map experiment table1 [--session S] [--json]` and `sonardesk map export SESSION --out FILE`:
the semantic-landmarks paper (field map, recognition, fitting, world model) from the command line."""

from __future__ import annotations

import sys

from sonardesk.core.errors import InputError

from .cli import print_json


def register(sub) -> None:
    p = sub.add_parser("map", help="field map from a downward multibeam: swaths, CAD recognition and fitting, world model")
    p.add_argument("session", help="the session, or the word experiment or export")
    p.add_argument("what", nargs="?", help="with experiment: table1; with export: the session")
    p.add_argument("--catalogue", metavar="DIR", help="folder of CAD models (.stl, .obj, .ply); default the bundled structures")
    p.add_argument("--resolution", type=float, help="elevation-map cell, m (default 0.05)")
    p.add_argument("--delta-ne", type=float, help="recognition patch spacing Delta_NE, m (default 0.08, the paper's)")
    p.add_argument("--frames", help="first-last frame numbers as shown (1-based), e.g. 1-6000; default all")
    p.add_argument("--session", dest="exp_session", metavar="S", help="experiment table1: a simulated oilfield session "
                   "(default: simulate one, about 15 minutes)")
    p.add_argument("--out", help="export: .gltf, .glb, .ply, .vtm or .json")
    p.add_argument("--run", type=int, help="export: which stored run (default the latest)")
    p.add_argument("--no-store", action="store_true", help="do not keep the result in the session")
    p.add_argument("--json", action="store_true", help="everything: swaths, every detection and fit, the graph")
    p.set_defaults(func=run)


def _frames(spec: str | None):
    if not spec:
        return None
    try:
        a, b = (int(x) for x in spec.split("-"))
    except ValueError:
        raise InputError(f"--frames {spec!r}: give first-last, like 1-6000") from None
    if a < 1 or b < a:
        raise InputError(f"--frames {spec!r}: first must be at least 1 and not after last")
    return (a - 1, b - 1)


def _params(args):
    from sonardesk.core.mapping import MapParams
    return MapParams.with_grid(args.resolution, args.delta_ne, frames=_frames(args.frames))


def _progress():
    from .progress import TextProgress
    bars: dict = {}

    def cb(stage, done, total):
        if stage not in bars:
            bars[stage] = TextProgress(f"map: {stage}")
        return bars[stage](done, total)
    return cb


def run(args) -> int:
    from sonardesk.core.session import Session
    if args.session == "experiment":
        if args.what != "table1":
            raise InputError("map experiment: name table1")
        from sonardesk.core.mapping.experiments import table1
        r = table1(args.exp_session, _params(args), progress=_progress())
        from sonardesk.core.mapping.pipeline import _plain
        print_json(_plain(r))
        return 0
    if args.session == "export":
        if not args.what or not args.out:
            raise InputError("map export: give the session and --out FILE")
        from sonardesk.core.mapping.export import export
        with Session.open(args.what) as s:
            files = export(s, args.out, args.run)
        print_json({"session": args.what, "written": [str(f) for f in files]})
        return 0
    if args.what:
        raise InputError(f"{args.what}: unexpected after a session (did you mean `map experiment table1`?)")
    from sonardesk.core.mapping import build_field_map, load_catalogue, store
    from sonardesk.core.mapping.evaluate import evaluate
    catalogue = load_catalogue(args.catalogue)
    with Session.open(args.session) as s:
        rep = build_field_map(s, catalogue, _params(args), _progress())
        res = rep.result()
        out = {"session": args.session, "points": len(rep.cloud), "swaths": len(rep.swaths),
               "shifts": [sh.to_dict() for sh in rep.shifts],
               "recognition": [{k: d.to_dict()[k] for k in ("model", "found", "score", "ratio", "xy", "seconds")}
                               for d in rep.detections],
               "fits": [{k: f.to_dict()[k] for k in ("model", "pose", "median_4d_m", "median_m", "mean_m", "seconds_4d",
                                                       "seconds_icp")} for f in rep.fits],
               "world": rep.world.stats, "seconds": rep.seconds}
        if len(s.nav_truth()):
            out["against_truth"] = evaluate(s, rep)
        if args.json:
            out["result"] = res
        if not args.no_store:
            out["stored_as"] = store(s, rep)
    from sonardesk.core.mapping.pipeline import _plain
    print_json(_plain(out))
    sys.stdout.flush()
    return 0
