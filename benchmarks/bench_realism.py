"""How like the real ARIS watertank frames the simulated ARIS 3000 is (issue 16's measurement): held-out
ROC AUC of two discriminators (patch statistics; a small CNN), and the statistics side by side: with the
8-bit chain in use (tank.ARIS_8BIT, the fitted power-law chain, drawn in the real pictures' own layout:
core/sim/picture.py), with the fitted log chain (tank.LOG_8BIT), without the fitted crosstalk and
range-row interference (the simulator before them), drawn with square pixels (as before stop 32), with
each beam drawn as a wedge of one value as the real pictures draw them (tank.WEDGE_ACOUSTICS), the tank
scene before stop 36 (three objects, no wall), and the in-use simulator at seeds 1 and 2; and real against
real, the floor every figure is read against: two interleaved halves of 120 frames, and the 27 fitting
frames against the 60 evaluation frames.

    .venv/bin/python benchmarks/bench_realism.py [--frames 60]
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _util import emit  # noqa: E402

from sonardesk.core.sim.realism import compare, read_fitting_fans, read_real_fans, realism  # noqa: E402
from sonardesk.core.sim.tank import LOG_8BIT  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=60)
a = ap.parse_args()
src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data", "watertank-fls")
t0 = time.perf_counter()
sim = realism(src, n_frames=a.frames)
sim.pop("range_profile")
log = realism(src, n_frames=a.frames, chain=LOG_8BIT)   # the log chain, measured beside it
log.pop("range_profile")
before = realism(src, n_frames=a.frames, acoustics={"crosstalk_db": None, "row_gain_db": 0.0})
before.pop("range_profile")
square = realism(src, n_frames=a.frames, layout="square")   # drawn with square pixels, as before stop 32
square.pop("range_profile")
wedges = realism(src, n_frames=a.frames, beams="wedges")    # each beam a wedge of one value, as the real pictures
wedges.pop("range_profile")
three = realism(src, n_frames=a.frames, debris="three")   # the tank scene before stop 36: tyre, bottle, chain
three.pop("range_profile")
seeds = [realism(src, n_frames=a.frames, seed=s) for s in (1, 2)]   # other simulated pings, patches, CNN starts
for r in seeds:
    r.pop("range_profile")
real = read_real_fans(src, 2 * a.frames)
rr = compare(real[0::2], real[1::2])
rr.pop("range_profile")
# the 27 fitting frames against the 60 evaluation frames: real against real with no frame, and no
# neighbour of a frame, on both sides (the halves above interleave neighbouring frames)
rf = compare(read_fitting_fans(src), read_real_fans(src, a.frames))
rf.pop("range_profile")
emit("realism", {"simulated_vs_real": sim, "simulated_log_chain_vs_real": log,
                 "simulated_without_crosstalk_vs_real": before,
                 "simulated_square_pixels_vs_real": square, "simulated_beams_as_wedges_vs_real": wedges,
                 "simulated_three_objects_vs_real": three, "simulated_vs_real_seeds_1_2": seeds,
                 "real_vs_real": rr, "real_fitting_frames_vs_real_evaluation_frames": rf, "seconds": round(time.perf_counter() - t0, 1)})
