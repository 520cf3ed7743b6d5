"""The tank simulator's trials of stops 47-48 (issue 16), each on the 27 fitting frames (seeds 100-102) or the
60 evaluation frames (seeds 0-2): one set of AcousticParams or tank_simulator overrides, optionally with
each ping a shot of its own (every debris kept with probability KEEP, the wall always, a ping whose fan
holds no debris drawn again, up to 5 times), as the dataset's independent shots of 1-4 objects. Prints
the AUCs, the statistics' relative differences per seed and their means (JSON). About 5 min a trial on
one core. The simulator is the whole scene's (debris "all", its fits) with the overrides; the tank as in
use since stop 48 is --shots 0.5 --set '{"object_gain": 3, "sensitivity_spread": 0.165}' (tank.TANK_SHOTS,
tank.SHOT_ACOUSTICS).

    .venv/bin/python benchmarks/bench_realism_trials.py [--frames fitting|evaluation] [--set '{"psf_range_bins": 0.8}']
        [--set '{"tilt_deg": 11, "coherent_share": 1.5}'] [--shots 0.5 --set '{"object_gain": 3}']
"""

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _util import emit  # noqa: E402

from sonardesk.core.sim import tank  # noqa: E402
from sonardesk.core.sim.realism import compare, read_fitting_fans, read_real_fans  # noqa: E402
from sonardesk.core.sonar import FanGeometry  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--frames", default="fitting", choices=("fitting", "evaluation"))
ap.add_argument("--set", default="{}", help="JSON: AcousticParams fields, or tank_simulator's tilt_deg")
ap.add_argument("--shots", type=float, default=None, help="each ping keeps every debris with this probability")
a = ap.parse_args()
overrides = json.loads(a.set)
src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data", "watertank-fls")
real = read_fitting_fans(src) if a.frames == "fitting" else read_real_fans(src, 60)
seeds = (100, 101, 102) if a.frames == "fitting" else (0, 1, 2)
size, layout = (real[0].shape[1], real[0].shape[0]), tank.tank_layout(real)


runs, counts = [], []
for s in seeds:
    sim = tank.tank_simulator("aris-3000", s + 2, "all", **overrides)
    g = FanGeometry.fit(sim.bearings, sim.ranges, width=size[0], height=size[1])
    pings, c = tank.shot_pings(len(real), s, sim, a.shots)
    counts += c
    r = compare(real, [tank.display_fan(p, g, tank.TANK_CHAIN, layout) for p in pings], seed=s)
    r.pop("range_profile")
    runs.append({"seed": s, **r})
out = {"frames": a.frames, "set": overrides, "shots": a.shots,
       "auc_patch": [r["auc_patch_statistics"] for r in runs], "auc_cnn": [r["auc_cnn"] for r in runs],
       "floor_histogram_ks": [r["floor_histogram_ks"] for r in runs],
       "within_20pct": [r["statistics_within_20pct"] for r in runs],
       "relative_difference": {k: [r["statistics"][k]["relative_difference"] for r in runs] for k in runs[0]["statistics"]}}
out["mean"] = {k: round(float(np.mean(out[k])), 3) for k in ("auc_patch", "auc_cnn", "within_20pct")}
if a.shots is not None:
    out["debris_per_fan"] = {"median": float(np.median(counts)), "mean": round(float(np.mean(counts)), 2)}
emit("realism_trials", out)
