"""`sonardesk info SESSION`, `sonardesk salvage SESSION --out NEW`."""

from __future__ import annotations

from sonardesk.core.session import Session

from .cli import print_json


def register(sub) -> None:
    p = sub.add_parser("info", help="print a JSON summary of a session")
    p.add_argument("session")
    p.set_defaults(func=run_info)
    s = sub.add_parser("salvage", help="copy what is readable of a damaged session into a new file")
    s.add_argument("session")
    s.add_argument("--out", required=True, help="the new session file")
    s.set_defaults(func=run_salvage)


def run_info(args) -> int:
    with Session.open(args.session) as s:
        print_json(s.summary())
    return 0


def run_salvage(args) -> int:
    from sonardesk.core.session.salvage import salvage
    print_json(salvage(args.session, args.out))
    return 0
