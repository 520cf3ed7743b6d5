"""`sonardesk batch segments|score|status SESSIONS... [--scheduler tcp://HOST:8786] [--workers N]`: a campaign
on Dask (a LocalCluster on this machine by default). Progress per session on stderr, the report as JSON;
a session that cannot be processed is reported on its own line and the others go on (exit 2 if any)."""

from __future__ import annotations

import sys

from .cli import print_json


def register(sub) -> None:
    p = sub.add_parser("batch", help="segment or score many sessions at once on Dask (laptop or cluster)")
    p.add_argument("job", choices=["import", "segments", "score", "evaluate", "status"])
    p.add_argument("sessions", nargs="+", help="session files (a shell glob: DIR/*.sonardesk); for import: the logs")
    p.add_argument("--out", help="import: the folder the new sessions go to")
    p.add_argument("--profiler", action="store_true", help="import: the sonar is a downward profiling multibeam")
    p.add_argument("--scheduler", help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a local cluster)")
    p.add_argument("--workers", type=int, help="local cluster: worker processes (default: one per core)")
    p.add_argument("--chunk", type=int, default=100, help="frames per task (default 100)")
    p.add_argument("--weights", help="score: weights file (default: the bundled ones)")
    p.add_argument("--in-process", action="store_true", help="no Dask: the plain single-process loop")
    p.add_argument("--features", choices=["2d", "10d", "best"], default="best", help="evaluate: segment features")
    p.add_argument("--splits", type=int, default=10, help="evaluate: splits")
    p.add_argument("--block", type=int, default=20, help="evaluate: frames per block (never straddling two dives)")
    p.set_defaults(func=run)


def run(args) -> int:
    from sonardesk.core.batch import campaign_status, open_client
    from sonardesk.core.batch import run as run_batch
    if args.job == "evaluate":
        # the campaign's labelled segments as one set, split by blocks of frames within each dive
        import argparse

        from .cli_segments import run_evaluate
        return run_evaluate(argparse.Namespace(session=args.sessions, aracati=None, features=args.features, k=10,
                                               splits=args.splits, block=args.block, json=False, model="svm",
                                               held_out=None, inputs=None, epochs=60))
    if args.job == "status":
        rows = campaign_status(args.sessions)
        print_json(rows)
        return 2 if any("error" in r for r in rows) else 0
    last: dict = {}

    def progress(path, done, total):
        if sys.stderr.isatty():
            last[path] = (done, total)
            d, t = sum(v[0] for v in last.values()), sum(v[1] for v in last.values())
            sys.stderr.write(f"\rbatch {args.job}: {d}/{t} frames; {path}: {done}/{total}   ")
            sys.stderr.flush()
    if args.job == "import" and not args.out:
        from sonardesk.core.errors import InputError
        raise InputError("batch import: give --out FOLDER for the new sessions")
    client = None if args.in_process else open_client(args.scheduler, args.workers)
    try:
        if args.job == "import":
            from sonardesk.core.batch.campaign import run_imports
            rep = run_imports(args.sessions, args.out, client, {"profiler": args.profiler} if args.profiler else {})
        else:
            rep = run_batch("segments" if args.job == "segments" else "scores", args.sessions, client, args.chunk,
                            args.weights, progress)
    finally:
        if client is not None:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None:
                cluster.close()
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    for r in rep.sessions:
        if r.status == "failed":
            print(f"sonardesk: {r.error}" if r.error and r.error.startswith(r.path) else f"sonardesk: {r.path}: {r.error}",
                  file=sys.stderr)
    print_json(rep.to_dict())
    return 2 if any(r.status == "failed" for r in rep.sessions) else 0
