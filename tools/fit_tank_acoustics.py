"""Fit the tank simulator's crosstalk and range-row interference, speckle grain or banding to real ARIS
frames (issue 16):

    .venv/bin/python tools/fit_tank_acoustics.py [--real ../shared/data/watertank-fls] [--fit crosstalk|grain|banding|chain]
        [--fit coherence]           (the Rician speckle's coherent share, by the patch discriminator's AUC)
        [--fit picture-chain]       (the tank pictures' 8-bit chain: top level measured, power by the AUC)
        [--fit wedge-grain]         (the grain for pings drawn as wedges, by the AUC)
        [--beams bilinear|wedges]   (wedges: drawn as the real pictures draw beams, from tank.WEDGE_ACOUSTICS)

The fitting frames (realism.read_fitting_fans) are files[5::20] of the folder less the three of them (345, 365, 385) that are also among
the 60 the realism figures use (read_real_fans' evenly spread pick): 27 frames, none on both sides. (The
earlier fits of the grain, banding and 8-bit chain used all 30, so those three were on both sides.) Prints JSON; the
values go into core/sim/tank.py by hand, with the command that found them.
"""

import argparse
import json
from pathlib import Path


from sonardesk.core.sim import tank
from sonardesk.core.sim.realism import read_fitting_fans
from sonardesk.core.sim.realism_fit import (fit_banding, fit_coherence, fit_crosstalk, fit_picture_chain, fit_power_law_chain,
                                            fit_speckle_grain, fit_wedge_grain)

ap = argparse.ArgumentParser()
ap.add_argument("--real", default=str(Path(__file__).resolve().parents[2] / "shared" / "data" / "watertank-fls"))
ap.add_argument("--fit", default="crosstalk", choices=("crosstalk", "grain", "banding", "chain", "coherence",
                                                             "picture-chain", "wedge-grain"))
ap.add_argument("--beams", default=tank.BEAMS, choices=("bilinear", "wedges"), help="how simulated pings are drawn")
ap.add_argument("--grains-bins", default="0.8,0.9,1.0,1.2", help="--fit grain: the range grains tried (bins)")
ap.add_argument("--grains-beams", default="0.5,0.6,0.7,0.8,0.9,1.0", help="--fit grain: the bearing grains tried (beams)")
args = ap.parse_args()
tank.BEAMS = args.beams          # the fits draw and simulate as this (tank.tank_layout, tank.tank_simulator)
real = read_fitting_fans(args.real)
if args.fit == "grain":
    fit = fit_speckle_grain(real, grains_bins=tuple(map(float, args.grains_bins.split(","))),
                            grains_beams=tuple(map(float, args.grains_beams.split(","))))
elif args.fit == "chain":          # the power-law 8-bit chain, on 20 simulated pings
    pings, g = tank.simulated_tank_pings(20, 0, size=(real[0].shape[1], real[0].shape[0]))
    fit = fit_power_law_chain(real, pings, g, gammas=(0.15, 0.2, 0.25, 0.3))
elif args.fit == "coherence":
    fit = fit_coherence(real)
elif args.fit == "picture-chain":
    fit = fit_picture_chain(real)
elif args.fit == "wedge-grain":
    fit = fit_wedge_grain(real)
else:
    fit = fit_banding(real) if args.fit == "banding" else fit_crosstalk(real)
print(json.dumps({"fitting_frames": len(real), "fit": args.fit, "beams": args.beams, **fit}, indent=1))
