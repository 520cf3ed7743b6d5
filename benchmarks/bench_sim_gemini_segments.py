"""The peak rule's preset for simulated Gemini dives ("Gemini 720i (simulated)", core/segments/params.py),
chosen again whenever the simulator's recording or acoustics change: a grid of h_peak x grow_fraction x
win_sz (x max_seg) searched by mean F1 (object recall against segment precision, core/segments/recall.py) on a
bay-cinder and a pool-multi dive (seed 21), then the chosen setting and the preset in use scored on seed-22
dives the search never saw. Prints JSON.

    .venv/bin/python benchmarks/bench_sim_gemini_segments.py [--frames 15] [--recording native] [--acoustics fitted]
        [--beams 128] [--bins 200] [--h-peak H ...] [--grow G ...] [--win W ...] [--max-seg M ...]
"""

import argparse
import itertools
import os
import sys
import tempfile
from dataclasses import asdict, replace

sys.path.insert(0, os.path.dirname(__file__))
from _util import emit  # noqa: E402

from sonardesk.core.segments.params import PRESETS  # noqa: E402
from sonardesk.core.segments.pipeline import pattern_for, segment_frame  # noqa: E402
from sonardesk.core.segments.recall import object_scores  # noqa: E402
from sonardesk.core.session.ground_truth import GroundTruth  # noqa: E402
from sonardesk.core.sim import simulate  # noqa: E402
from sonardesk.core.sim.fitted import ACOUSTICS_KINDS  # noqa: E402
from sonardesk.core.sim.recording import RECORDING_KINDS  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=15)
ap.add_argument("--beams", type=int, default=128)
ap.add_argument("--bins", type=int, default=200)
ap.add_argument("--recording", choices=RECORDING_KINDS, default="native")
ap.add_argument("--acoustics", choices=ACOUSTICS_KINDS, default="fitted")
# the defaults: the last of the three grids that chose the preset in use (params.py says the others)
ap.add_argument("--h-peak", type=float, nargs="+", default=[35, 45, 55, 65])
ap.add_argument("--grow", type=float, nargs="+", default=[0.75, 1.0])
ap.add_argument("--win", type=int, nargs="+", default=[40, 60])
ap.add_argument("--max-seg", type=int, nargs="+", default=[1000, 2000, 6000])
args = ap.parse_args()
IN_USE = PRESETS["Gemini 720i (simulated)"]


def dives(seed, d):
    out = []
    for name in ("bay-cinder", "pool-multi"):
        s = simulate(name, os.path.join(d, f"{name}-{seed}.sonardesk"), seed=seed, frames=args.frames, beams=args.beams,
                     bins=args.bins, recording=args.recording, acoustics=args.acoustics)
        gt = GroundTruth(s)
        out.append((name, s, [gt.frame(i)["mask"] for i in range(len(s))]))
    return out


def scores(dive, params):
    name, s, masks = dive
    return object_scores([(segment_frame(s, i, params, pattern=pattern_for(s, i))[0], masks[i])
                          for i in range(len(s))])


with tempfile.TemporaryDirectory() as d:
    search, held = dives(21, d), dives(22, d)
    grid = []
    for h, g, w, m in itertools.product(args.h_peak, args.grow, args.win, args.max_seg):
        p = replace(IN_USE, h_peak=h, grow_fraction=g, win_sz=w, max_seg=m)
        per = [scores(dv, p) for dv in search]
        grid.append({"h_peak": h, "grow_fraction": g, "win_sz": w, "max_seg": m,
                     "mean_f1": round(sum(x["f1"] for x in per) / 2, 4),
                     "dives": {dv[0]: x for dv, x in zip(search, per)}})
    best = max(grid, key=lambda r: r["mean_f1"])
    chosen = replace(IN_USE, h_peak=best["h_peak"], grow_fraction=best["grow_fraction"], win_sz=best["win_sz"],
                     max_seg=best["max_seg"])
    out = {"recording": args.recording, "acoustics": args.acoustics, "frames_per_dive": args.frames,
           "frame_size": [args.bins, args.beams],
           "settings_searched": len(grid), "chosen_on_seed_21": best,
           "held_out_seed_22": {"chosen": {dv[0]: scores(dv, chosen) for dv in held},
                                "in_use": {dv[0]: scores(dv, IN_USE) for dv in held}},
           "in_use": asdict(IN_USE), "top_5": sorted(grid, key=lambda r: -r["mean_f1"])[:5]}
    for _, s, _ in search + held:
        s.close()
emit("sim_gemini_segments", out)
