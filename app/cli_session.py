"""`sonardesk info SESSION`."""

from __future__ import annotations

from sonardesk.core.session import Session

from .cli import print_json


def register(sub) -> None:
    p = sub.add_parser("info", help="print a JSON summary of a session")
    p.add_argument("session")
    p.set_defaults(func=run_info)


def run_info(args) -> int:
    with Session.open(args.session) as s:
        print_json(s.summary())
    return 0
