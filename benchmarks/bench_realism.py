"""How like the real ARIS watertank frames the simulated ARIS 3000 is (issue 16's measurement): held-out
ROC AUC of two discriminators (patch statistics; a small CNN), and the statistics side by side: as in use
(beams drawn as wedges as the real pictures draw them, with the grain fitted so, tank.WEDGE_ACOUSTICS;
the tank pictures' chain, tank.TANK_CHAIN; in the real pictures' own layout, core/sim/picture.py), as
in use before stop 37 (drawn bilinearly, the old grain, the chain stretched to full scale, ARIS_8BIT),
drawn bilinearly with the tank chain (the chain's share of the change), with the fitted log chain
(tank.LOG_8BIT), without the fitted crosstalk and range-row interference, drawn with square pixels (as
before stop 32), the tank scene before stop 36 (three objects, no wall), every debris in every ping
(as before stop 48: the scene in use is a shot of them a ping, tank.TANK_SHOTS), with the pings clipped at 16
bits (as before stop 39), and the in-use simulator at seeds 1 and 2; and real against real, the floor
every figure is read against: two interleaved halves of 120 frames, and the 27 fitting frames against the
60 evaluation frames.

    .venv/bin/python benchmarks/bench_realism.py [--frames 60]
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _util import emit  # noqa: E402

from sonardesk.core.sim.realism import compare, read_fitting_fans, read_real_fans, realism  # noqa: E402
from sonardesk.core.sim.tank import ARIS_8BIT, LOG_8BIT  # noqa: E402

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
stop36 = realism(src, n_frames=a.frames, beams="bilinear", chain=ARIS_8BIT)   # in use before stop 37
stop36.pop("range_profile")
bilinear = realism(src, n_frames=a.frames, beams="bilinear")   # the tank chain alone
bilinear.pop("range_profile")
three = realism(src, n_frames=a.frames, debris="three")   # the tank scene before stop 36: tyre, bottle, chain
three.pop("range_profile")
whole = realism(src, n_frames=a.frames, debris="all")   # every debris in every ping, as before stop 48
whole.pop("range_profile")
clipped = realism(src, n_frames=a.frames, counts16=True)   # pings clipped at 16 bits, as before stop 39
clipped.pop("range_profile")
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
                 "simulated_square_pixels_vs_real": square, "simulated_as_before_stop_37_vs_real": stop36,
                 "simulated_16bit_clipped_as_before_stop_39_vs_real": clipped,
                 "simulated_bilinear_with_tank_chain_vs_real": bilinear,
                 "simulated_three_objects_vs_real": three, "simulated_whole_scene_as_before_stop_48_vs_real": whole,
                 "simulated_vs_real_seeds_1_2": seeds,
                 "real_vs_real": rr, "real_fitting_frames_vs_real_evaluation_frames": rf, "seconds": round(time.perf_counter() - t0, 1)})
