"""`sonardesk simulate SCENARIO --out SESSION`."""

from __future__ import annotations

import os

from sonardesk.core.errors import InputError
from sonardesk.core.sim import SCENARIOS, simulate
from sonardesk.core.sim.fitted import ACOUSTICS_KINDS
from sonardesk.core.sim.recording import RECORDING_KINDS

from .cli import print_json
from .progress import TextProgress


def register(sub) -> None:
    p = sub.add_parser("simulate", help="write a simulated session with ground truth (or: simulate realism --real DIR)",
                       description="Scenarios: " + "; ".join(f"{k}: {v.description}" for k, v in SCENARIOS.items())
                       + ". `simulate realism --real DIR` measures how like real sonar pictures the simulator is.")
    p.add_argument("scenario", choices=sorted(SCENARIOS) + ["realism"])
    p.add_argument("--out", help="session file to write")
    p.add_argument("--real", metavar="DIR", help="realism: a folder of real 8-bit fan pictures (watertank-fls)")
    p.add_argument("--preset", default="aris-3000", help="realism: the sonar preset simulated")
    p.add_argument("--json", action="store_true", help="realism: everything, range profiles included")
    p.add_argument("--chain", choices=("power", "log"), default="power",
                   help="realism: the simulated pictures' 8-bit chain (power: the power law fitted to the tank pictures, "
                        "in use; log: the fitted log chain)")
    p.add_argument("--layout", choices=("real", "square"), default="real",
                   help="realism: simulated pictures drawn in the real pictures' own layout (as detected, with the "
                        "preset's field of view), or with square pixels (the measurement before stop 32)")
    p.add_argument("--draw-beams", choices=("bilinear", "wedges"), default=None,
                   help="realism: simulated beams drawn each as a wedge of one value, as the real pictures draw them, "
                        "with the grain fitted so (in use), or bilinearly (before stop 37)")
    p.add_argument("--coherent-share", type=float, default=None, metavar="K",
                   help="realism: Rician speckle, coherent-to-diffuse power K x (echo / the frame's median echo), so "
                        "bright returns are smoother (default: the preset's fitted share, 1.0 for the ARIS 3000 tank drawn as wedges; 0: "
                        "fully developed speckle)")
    p.add_argument("--debris", choices=("shots", "all", "three"), default="shots",
                   help="realism: the simulated tank's debris: each ping a shot of the kinds the watertank masks name, "
                        "each kept with probability 0.5, and the tank's wall (in use; the real frames hold about 2), "
                        "every kind in every ping (before stop 48), or the tyre, bottle and chain of the scene before stop 36")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seeds", type=int, default=1, metavar="N",
                   help="realism: measure at seeds SEED..SEED+N-1 (other simulated pings, patches and CNN starts) and "
                        "print each run and the medians")
    p.add_argument("--frames", type=int)
    p.add_argument("--beams", type=int)
    p.add_argument("--bins", type=int)
    p.add_argument("--recording", choices=RECORDING_KINDS, default="native",
                   help="how pings are stored: native (as the sonar's software writes them: 8-bit compressed for "
                        "ARIS and Gemini, as fitted to the real pictures), full-scale (stop 27's chain, every ping "
                        "stretched to 255) or linear16 (the 16-bit linear counts of the simulator before the 8-bit "
                        "chain)")
    p.add_argument("--acoustics", choices=ACOUSTICS_KINDS, default="fitted",
                   help="fitted: the sonar's acoustics fitted to its real pictures (ARIS and Gemini: speckle "
                        "grain, crosstalk, rows, gain spread); plain: the scenario's own (with --recording "
                        "full-scale, the dives of stops 27-37)")
    p.add_argument("--force", action="store_true", help="overwrite an existing session")
    p.set_defaults(func=run_simulate)


def run_simulate(args) -> int:
    if args.scenario == "realism":
        return run_realism(args)
    if not args.out:
        raise InputError("simulate: --out SESSION is required")
    if os.path.exists(args.out):
        if not args.force:
            raise FileExistsError(17, "already exists (use --force to overwrite)", args.out)
        os.remove(args.out)
    s = simulate(args.scenario, args.out, seed=args.seed, frames=args.frames, beams=args.beams, bins=args.bins,
                 progress=TextProgress(f"simulate {args.scenario}"), recording=args.recording,
                 acoustics=args.acoustics)
    with s:
        print_json(s.summary())
    return 0


def run_realism(args) -> int:
    """Discriminator AUCs (0.5: simulated and real cannot be told apart) and the statistics side by side."""
    from sonardesk.core.sim.realism import realism, realism_over_seeds
    if not args.real:
        raise InputError("simulate realism: give --real DIR (a folder of real fan pictures)")
    from sonardesk.core.sim.tank import LOG_8BIT
    if args.coherent_share is not None and args.coherent_share < 0:
        raise InputError(f"simulate realism: --coherent-share must be 0 or more (got {args.coherent_share})")
    if args.seeds < 1:
        raise InputError(f"simulate realism: --seeds must be 1 or more (got {args.seeds})")
    acoustics = {"coherent_share": args.coherent_share} if args.coherent_share is not None else None
    kw = dict(n_frames=args.frames or 60, sonar=args.preset, chain=LOG_8BIT if args.chain == "log" else "fitted",
              layout=args.layout, beams=args.draw_beams, acoustics=acoustics, debris=args.debris)
    if args.seeds == 1:
        r = realism(args.real, seed=args.seed, **kw)
        runs = [r]
    else:
        r = realism_over_seeds(args.real, range(args.seed, args.seed + args.seeds), **kw)
        runs = r["runs"]
    if not args.json:
        for run in runs:
            run.pop("range_profile")
    print_json(r)
    return 0
