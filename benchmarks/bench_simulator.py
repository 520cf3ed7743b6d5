"""Simulator speed: frames per second for each preset at its native size, and a 400-frame bay-cinder run
(target < 60 s).

    .venv/bin/python benchmarks/bench_simulator.py [--quick]
"""

import argparse
import os
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _util import emit  # noqa: E402

from sonardesk.core.sim import scenario, simulate  # noqa: E402
from sonardesk.core.sim.acoustics import SonarSimulator  # noqa: E402
from sonardesk.core.sim.recording import recording_for  # noqa: E402
from sonardesk.core.sonar.nav import Pose  # noqa: E402
from sonardesk.core.sonar.presets import PRESETS  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--quick", action="store_true")
args = ap.parse_args()

per_preset = {}
for preset, scen in (("gemini-720i", "pool-multi"), ("p900-130", "marina"), ("aris-3000", "pool-x"), ("mb2250", "oilfield")):
    sc = scenario(scen)
    spec = PRESETS[preset]
    spec = replace(spec, max_range=sc.spec.max_range) if preset != "mb2250" else spec
    scene, traj = sc.build(np.random.default_rng(0))
    sim = SonarSimulator(scene, spec, sc.mounting, sc.params, seed=1, recording=recording_for(spec))
    n = 3 if args.quick else 8
    ts = np.arange(n) / spec.frame_rate
    xyz, rpy = traj.sample(ts)
    times = []
    for t, p, r in zip(ts, xyz, rpy):
        t0 = time.perf_counter()
        sim.render(float(t), Pose(0, tuple(p), tuple(r)))
        times.append(time.perf_counter() - t0)
    med = float(np.median(times))
    per_preset[preset] = {"scene": scen, "size": [spec.n_bins, spec.n_beams], "median_s_per_frame": round(med, 3),
                          "fps": round(1 / med, 2)}

with tempfile.TemporaryDirectory() as d:
    n = 40 if args.quick else 400
    t0 = time.perf_counter()
    simulate("bay-cinder", os.path.join(d, "bay.sonardesk"), seed=0, frames=n).close()
    wall = time.perf_counter() - t0
emit("simulator", {"presets_native": per_preset,
                   "bay_cinder": {"frames": n, "size": [scenario("bay-cinder").spec.n_bins, scenario("bay-cinder").spec.n_beams],
                                  "wall_s": round(wall, 1), "fps": round(n / wall, 2)}})
