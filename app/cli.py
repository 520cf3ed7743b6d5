"""The `sonardesk` command line. Every subcommand calls core; errors are one line and exit 2."""

from __future__ import annotations

import argparse
import json
import sys
from importlib import import_module

from sonardesk.core import __version__

# modules that add subcommands: each has register(subparsers)
COMMAND_MODULES = ["sonardesk.app.cli_session", "sonardesk.app.cli_sim"]
OPTIONAL_COMMAND_MODULES = ["sonardesk.app.cli_io", "sonardesk.app.cli_segments", "sonardesk.app.cli_informative",
                            "sonardesk.app.cli_labels", "sonardesk.app.cli_recon", "sonardesk.app.cli_map", "sonardesk.app.cli_batch",
                            "sonardesk.app.cli_live"]


class CliError(Exception):
    """A user-facing failure: printed as one line."""


def print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, default=_default)
    sys.stdout.write("\n")


def _default(o):
    import numpy as np
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sonardesk", description="SonarDesk: a workstation for underwater imaging sonar. "
                                "`sonardesk [SESSION]` opens the window (no SESSION: the demo dive).")
    p.add_argument("--version", action="version", version=f"sonardesk {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for mod in COMMAND_MODULES + OPTIONAL_COMMAND_MODULES:
        try:
            m = import_module(mod)
        except ModuleNotFoundError as e:
            if e.name == mod:
                continue
            raise
        m.register(sub)
    return p


def main(argv: list[str]) -> int:
    parser = build_parser()
    commands = set(parser._subparsers._group_actions[0].choices) if parser._subparsers else set()
    if not argv or (argv[0] not in commands and not argv[0].startswith("-")) or argv[0] in ("--connect", "--record"):
        return _open_window(argv)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("sonardesk: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # one clear line, never a traceback
        from sonardesk.core.errors import user_message
        msg = user_message(e)
        if msg is None:
            raise
        print(f"sonardesk: error: {msg}", file=sys.stderr)
        return 2


def _open_window(argv: list[str]) -> int:
    gp = argparse.ArgumentParser(prog="sonardesk")
    gp.add_argument("session", nargs="?", help="session file to open (default: the demo dive)")
    gp.add_argument("--connect", metavar="ADDRESS", help="start a live dive: a vehicle's Zenoh endpoint or a growing bag")
    gp.add_argument("--record", metavar="S.sonardesk", help="with --connect: the new session to record into")
    args = gp.parse_args(argv)
    import torch  # noqa: F401  (torch before Qt: one OpenMP runtime, one libstdc++)
    from .run_app import run_app
    return run_app(args.session, args.connect, args.record)
