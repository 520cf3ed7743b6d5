"""`sonardesk vehicle SCENARIO|SESSION [--rate HZ] [--seconds N] [--publish ADDRESS]`,
`sonardesk record [ADDRESS] --out S.sonardesk [--seconds N]`, `sonardesk mount SESSION --tilt DEG --offset X,Y,Z`
and `sonardesk marks SESSION [--export FILE.csv|.geojson]`: a live dive on one machine, headless."""

from __future__ import annotations

import sys
from pathlib import Path

from sonardesk.core.errors import InputError

from .cli import print_json


def register(sub) -> None:
    p = sub.add_parser("vehicle", help="a simulated vehicle publishing a dive live on Zenoh (rmw_zenoh layout)")
    p.add_argument("source", help="a scenario name (rendered once, then cached) or a .sonardesk session to replay")
    p.add_argument("--rate", type=float, help="pings per second (default: the sonar's frame rate)")
    p.add_argument("--seconds", type=float, help="stop after this long (default: run until interrupted)")
    p.add_argument("--publish", default=None, help="serve here: tcp/HOST:PORT on Zenoh (default tcp/127.0.0.1:7447), "
                                                    "or ws://HOST:PORT as a Foxglove WebSocket server")
    p.add_argument("--frames", type=int, default=100, help="scenario: pings rendered (looped)")
    p.add_argument("--beams", type=int)
    p.add_argument("--bins", type=int)
    p.add_argument("--once", action="store_true", help="stop at the end of the dive instead of looping")
    p.set_defaults(func=run_vehicle)
    r = sub.add_parser("record", help="record a live dive (a vehicle on Zenoh, or a bag being written) into a new session")
    r.add_argument("address", nargs="?", default=None, help="the vehicle: tcp/HOST:PORT on Zenoh (default "
                   "tcp/127.0.0.1:7447) or ws://HOST:PORT (foxglove_bridge); or a ROS 2 bag still being recorded")
    r.add_argument("--out", required=True, help="the new session file")
    r.add_argument("--seconds", type=float, help="stop after this long (default: until interrupted)")
    r.add_argument("--sonar-topic", help="default: the first sonar topic that appears")
    r.add_argument("--nav-topic", help="default: the first navigation topic that appears")
    r.add_argument("--sonar", help="the sonar model, a preset (gemini-720i, p900-130, aris-3000, mb2250): the stream "
                                   "does not name it, and it picks the segmentation and display presets")
    _mount_args(r)
    r.set_defaults(func=run_record)
    m = sub.add_parser("mount", help="set where the sonar sits on the vehicle (offset, tilt) for a session")
    m.add_argument("session")
    _mount_args(m)
    m.set_defaults(func=run_mount)
    k = sub.add_parser("marks", help="list a session's target marks, or export them as CSV / GeoJSON")
    k.add_argument("session")
    k.add_argument("--export", metavar="FILE", help=".csv or .geojson")
    k.add_argument("--origin", metavar="LAT,LON", help="the dive's geodetic origin, for GeoJSON in WGS 84")
    k.set_defaults(func=run_marks)


def _mount_args(p) -> None:
    p.add_argument("--tilt", type=float, help="sonar tilt in degrees, positive down")
    p.add_argument("--offset", help="sonar offset on the vehicle in m: forward,starboard,down")
    p.add_argument("--roll", type=float, default=0.0, help="degrees")
    p.add_argument("--yaw", type=float, default=0.0, help="degrees, positive to starboard")


def _mounting(args, required: bool = False):
    from sonardesk.core.session import mounting_from_user
    if args.tilt is None and args.offset is None:
        if required:
            raise InputError("give --tilt and/or --offset")
        return None
    xyz = _floats(args.offset, 3, "--offset", "forward,starboard,down in metres") if args.offset else (0.0, 0.0, 0.0)
    return mounting_from_user(xyz, args.tilt or 0.0, args.roll, args.yaw)


def _floats(text: str, n: int, option: str, expected: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in text.split(","))
    except ValueError:
        out = ()
    if len(out) != n:
        raise InputError(f"{option} {text!r}: expected {expected}")
    return out


def _sonar(name: str | None):
    from sonardesk.core.sonar.presets import PRESETS
    if name is None:
        return None
    if name not in PRESETS:
        raise InputError(f"--sonar {name!r}: known sonars are {', '.join(PRESETS)}")
    return PRESETS[name]


def run_vehicle(args) -> int:
    from sonardesk.core.live.rmw_zenoh import DEFAULT_ENDPOINT
    from sonardesk.core.live.vehicle import Vehicle, scenario_session
    src = Path(args.source)
    if src.suffix == ".sonardesk":
        if not src.exists():
            raise InputError(f"{src}: no such session")
        path = src
    else:
        print(f"rendering {args.frames} pings of {args.source} (cached after the first time)...", file=sys.stderr)
        path = scenario_session(args.source, args.frames, args.beams, args.bins)
    try:
        v = Vehicle(path, args.publish or DEFAULT_ENDPOINT, args.rate, loop=not args.once)
    except Exception as e:
        if "address" in str(e).lower() or "bind" in str(e).lower() or "listen" in str(e).lower():
            raise InputError(f"cannot publish on {args.publish or DEFAULT_ENDPOINT}: {str(e).splitlines()[0]}") from None
        raise
    print(f"publishing {path.name} at {v.rate:g} Hz on {v.endpoint}", file=sys.stderr)
    try:
        stats = v.run(args.seconds)
    except KeyboardInterrupt:
        stats = v.stats
    finally:
        v.close()
    print_json({"pings": stats.pings, "poses": stats.poses, "bytes": stats.bytes, "late": stats.late})
    return 0


def run_record(args) -> int:
    from sonardesk.core.live.dive import record
    from sonardesk.core.live.rmw_zenoh import DEFAULT_ENDPOINT
    from sonardesk.core.live.dive import check_address
    try:
        addr = check_address(args.address or DEFAULT_ENDPOINT)
    except ValueError as e:
        raise InputError(str(e)) from None
    rep = record(args.out, addr, args.seconds, args.sonar_topic, args.nav_topic, _mounting(args),
                 sonar=_sonar(args.sonar))
    print_json(rep)
    if rep["frames"] == 0:
        raise InputError(rep["problem"])
    return 0


def run_mount(args) -> int:
    from sonardesk.core.session import Session, SetMounting
    m = _mounting(args, required=True)
    with Session.open(args.session) as s:
        s.commands.push(SetMounting(m))
        print_json({"session": args.session, "mounting": s.mounting.to_dict()})
    return 0


def run_marks(args) -> int:
    from sonardesk.core.session import Session
    from sonardesk.core.session.marks import write_marks
    origin = _floats(args.origin, 2, "--origin", "LAT,LON in degrees") if args.origin else None
    with Session.open(args.session) as s:
        marks = s.marks()
        if args.export:
            try:
                fmt = write_marks(marks, args.export, origin)
            except ValueError as e:
                raise InputError(str(e)) from None
            print_json({"marks": len(marks), "file": args.export, "format": fmt})
        else:
            print_json([m.to_dict() for m in marks])
    return 0
