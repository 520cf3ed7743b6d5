"""`sonardesk simulate SCENARIO --out SESSION`."""

from __future__ import annotations

import os

from sonardesk.core.sim import SCENARIOS, simulate

from .cli import print_json
from .progress import TextProgress


def register(sub) -> None:
    p = sub.add_parser("simulate", help="write a simulated session with ground truth",
                       description="Scenarios: " + "; ".join(f"{k}: {v.description}" for k, v in SCENARIOS.items()))
    p.add_argument("scenario", choices=sorted(SCENARIOS))
    p.add_argument("--out", required=True, help="session file to write")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--frames", type=int)
    p.add_argument("--beams", type=int)
    p.add_argument("--bins", type=int)
    p.add_argument("--force", action="store_true", help="overwrite an existing session")
    p.set_defaults(func=run_simulate)


def run_simulate(args) -> int:
    if os.path.exists(args.out):
        if not args.force:
            raise FileExistsError(17, "already exists (use --force to overwrite)", args.out)
        os.remove(args.out)
    s = simulate(args.scenario, args.out, seed=args.seed, frames=args.frames, beams=args.beams, bins=args.bins,
                 progress=TextProgress(f"simulate {args.scenario}"))
    with s:
        print_json(s.summary())
    return 0
