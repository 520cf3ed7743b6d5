"""`sonardesk import` and `sonardesk export`."""

from __future__ import annotations

from sonardesk.core.errors import InputError

from sonardesk.core.io import export_bag, import_source, list_topics
from sonardesk.core.session import Session

from .cli import print_json
from .progress import TextProgress


def register(sub) -> None:
    p = sub.add_parser("import", help="import a ROS 1/2 bag or a folder of fan images into a new session")
    p.add_argument("source", help=".bag file, ROS 2 bag folder (.db3/.mcap), or a folder of fan images")
    p.add_argument("--out", help="session file to write")
    p.add_argument("--list", action="store_true", help="list topics, types and counts, and stop")
    p.add_argument("--topic", help="sonar topic (default: the ProjectedSonarImage or image topic with most messages)")
    p.add_argument("--nav-topic", help="navigation topic (Odometry, PoseStamped, PoseWithCovarianceStamped)")
    p.add_argument("--fan-fov", type=float, metavar="DEG", help="fan images: true horizontal field of view")
    p.add_argument("--fan-range", type=float, metavar="M", help="fan images: maximum range in metres")
    p.add_argument("--beams", type=int, default=128, help="fan images: beams of the polar frames (default 128)")
    p.add_argument("--reference", action="store_true", help="reference frames in place instead of copying them")
    p.add_argument("--profiler", action="store_true", help="the sonar is a downward profiling multibeam (field mapping)")
    p.set_defaults(func=run_import)
    e = sub.add_parser("export", help="export a session to a ROS 2 bag (ProjectedSonarImage + PoseStamped)")
    e.add_argument("session")
    e.add_argument("--out", required=True, help="bag folder to create")
    e.add_argument("--storage", choices=["sqlite3", "mcap"], default="sqlite3")
    e.add_argument("--frames", metavar="A:B", help="frame range (Python slice)")
    e.set_defaults(func=run_export)


def run_import(args) -> int:
    if args.list:
        print_json(list_topics(args.source))
        return 0
    if not args.out:
        raise InputError("import: --out SESSION is required (or --list)")
    r = import_source(args.source, args.out, topic=args.topic, nav_topic=args.nav_topic, fan_fov_deg=args.fan_fov,
                      fan_range_m=args.fan_range, n_beams=args.beams, reference=args.reference, profiler=args.profiler,
                      progress=TextProgress("import"))
    import sys
    for w in r.get("warnings", []):
        print(f"sonardesk: warning: {w}", file=sys.stderr)
    print_json({"session": args.out, **r})
    return 0


def run_export(args) -> int:
    with Session.open(args.session) as s:
        print_json(export_bag(s, args.out, args.storage, args.frames, progress=TextProgress("export")))
    return 0
