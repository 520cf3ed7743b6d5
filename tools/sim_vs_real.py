"""Side-by-side picture: simulated ARIS 3000 fans next to real ARIS frames of the watertank data.

    .venv/bin/python tools/sim_vs_real.py [--out sim_vs_real.png]
The simulated frames use the ARIS 3000 preset (30 deg, 128 beams, 14 deg vertical) looking at the debris the
dataset's masks name (tyre, bottle, chain, can, drink carton, valve, propeller, hook) on a concrete tank floor,
with the tank's wall across the far range (core/sim/tank.py tank_scene), each ping a shot of them as the
realism measure draws them (tank.shot_pings: every debris kept with probability 0.5), shown with the
same display chain as the real 8-bit fans (the tank pictures' fitted 8-bit chain, each beam drawn as a wedge in the real
pictures' own layout).
"""

import argparse
import os

import cv2
import numpy as np

from sonardesk.core.sim.realism import read_real_fans
from sonardesk.core.sim.tank import TANK_SHOTS, display_fan, shot_pings, tank_layout, tank_simulator
from sonardesk.core.sonar import FanGeometry

HERE = os.path.dirname(os.path.abspath(__file__))
REAL = os.path.join(HERE, "..", "..", "shared", "data", "watertank-fls", "images")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="sim_vs_real.png")
    args = ap.parse_args()
    sim = tank_simulator()
    g = FanGeometry.fit(sim.bearings, sim.ranges, width=320, height=480)
    real = [cv2.imread(os.path.join(REAL, f"marine-debris-aris3k-{i}.png"), 0) for i in (10, 120, 305)]
    layout = tank_layout(read_real_fans(os.path.dirname(REAL), 60))     # the real pictures' own layout
    tiles = [display_fan(p, g, layout=layout) for p in shot_pings(3, 0, sim, TANK_SHOTS)[0]]   # the measure's first three
    pad = lambda a: cv2.copyMakeBorder(cv2.resize(a, (320, 480)), 20, 4, 4, 4, cv2.BORDER_CONSTANT, value=40)
    top = np.hstack([pad(t) for t in tiles])
    bot = np.hstack([pad(r) for r in real])
    cv2.putText(top, "simulated ARIS 3000 (SonarDesk)", (10, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, 255, 1)
    cv2.putText(bot, "real ARIS Explorer 3000 (watertank)", (10, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, 255, 1)
    cv2.imwrite(args.out, np.vstack([top, bot]))
    print(args.out)
