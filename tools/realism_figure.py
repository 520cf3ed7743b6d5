"""The statistics figure of the realism measurement (issue 16): real ARIS watertank frames beside the
simulated ARIS 3000 as in use (drawn in the real pictures' layout, each beam a wedge, the tank pictures'
chain, a shot of the debris a ping), as in use before stop 48 (every debris in every ping), and without
the fitted crosstalk and range-row interference: floor intensity
histograms, intensity along range, mean per beam (banding), and every statistic's relative difference
with the +-20 % goal.

    .venv/bin/python tools/realism_figure.py [--bench realism.json] [--out docs/sim_vs_real_statistics.png]

--bench takes the JSON that benchmarks/bench_realism.py printed, to put the discriminators' AUCs in the
titles. The frames are the 60 the realism figures use (read_real_fans' evenly spread pick).
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sonardesk.core.sim import tank  # noqa: E402
from sonardesk.core.sim.realism import STATISTICS, frame_statistics, read_real_fans, to_polar  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ap = argparse.ArgumentParser()
ap.add_argument("--real", default=str(ROOT.parent / "shared" / "data" / "watertank-fls"))
ap.add_argument("--frames", type=int, default=60)
ap.add_argument("--bench", help="bench_realism.py's JSON, for the AUCs")
ap.add_argument("--out", default=str(ROOT / "docs" / "sim_vs_real_statistics.png"))
a = ap.parse_args()

real = read_real_fans(a.real, a.frames)
size = (real[0].shape[1], real[0].shape[0])
layout = tank.tank_layout(real)
pings, g = tank.simulated_tank_pings(len(real), 0, size=size)
whole = tank.tank_simulator("aris-3000", 2, "all")
pings_before, _ = tank.simulated_tank_pings(len(real), 0, size=size, simulator=whole, shots=None)
plain = tank.tank_simulator("aris-3000", 2, crosstalk_db=None, row_gain_db=0.0)
pings_plain, _ = tank.simulated_tank_pings(len(real), 0, size=size, simulator=plain)
IN_USE, BEFORE, PLAIN = ("simulated (in use: shots of the debris, wedges, tank chain)",
                         "simulated before stop 48 (every debris in every ping)",
                         "simulated, no crosstalk or row interference")
sets = {"real ARIS 3000": real,
        IN_USE: [tank.display_fan(p, g, layout=layout) for p in pings],
        BEFORE: [tank.display_fan(p, g, layout=layout) for p in pings_before],
        PLAIN: [tank.display_fan(p, g, layout=layout) for p in pings_plain]}
polars = {k: [to_polar(f) for f in v] for k, v in sets.items()}
stats = {k: frame_statistics(v, sets[k]) for k, v in polars.items()}
auc = {}
if a.bench:
    b = json.loads(Path(a.bench).read_text())
    b = b.get("realism", b)
    for k, key in ((IN_USE, "simulated_vs_real"), (BEFORE, "simulated_whole_scene_as_before_stop_48_vs_real"),
                   (PLAIN, "simulated_without_crosstalk_vs_real")):
        if key in b:
            auc[k] = f" (AUC {b[key]['auc_patch_statistics']:.2f} / {b[key]['auc_cnn']:.2f})"

colours = ["black", "tab:blue", "tab:orange", "tab:green"]
fig, ax = plt.subplots(2, 2, figsize=(13, 9))
for (k, s), c in zip(stats.items(), colours):
    ax[0, 0].hist(s["floor"], bins=np.arange(0, 257, 4), density=True, histtype="step", color=c, label=k + auc.get(k, ""))
    ax[0, 1].plot(np.linspace(0, 1, s["range_profile"].size), s["range_profile"], color=c, label=k)
    beam = np.nanmean([[col[col > 0].mean() if np.any(col > 0) else np.nan for col in p.T] for p in polars[k]], axis=0)
    ax[1, 0].plot(beam, color=c, label=k)
ax[0, 0].set(title="floor intensity (pixels below each frame's 90th percentile)", xlabel="8-bit level", ylabel="density")
ax[0, 0].legend(fontsize=7, loc="upper right")
ax[0, 1].set(title="mean intensity along range (per frame, over its mean)", xlabel="range, near to far", ylabel="relative")
ax[1, 0].set(title="mean per beam (banding)", xlabel="beam", ylabel="8-bit level")
ks = list(STATISTICS)
w = 0.25
for i, (k, c) in enumerate(zip(list(stats)[1:], colours[1:])):
    rel = [(stats[k][s] - stats["real ARIS 3000"][s]) / abs(stats["real ARIS 3000"][s]) * 100 for s in ks]
    ax[1, 1].bar(np.arange(len(ks)) + (i - 1) * w, np.clip(rel, -100, 100), w, color=c, label=k)
ax[1, 1].axhspan(-20, 20, color="0.9", zorder=0)
ax[1, 1].axhline(0, color="black", lw=0.8)
ax[1, 1].set_xticks(np.arange(len(ks)), [s.replace("_", "\n") for s in ks], fontsize=8)
ax[1, 1].set(title="relative difference to the real (grey: the +-20 % goal)", ylabel="%")
ax[1, 1].legend(fontsize=8)
fig.suptitle(f"Simulated ARIS 3000 against {len(real)} real watertank frames", fontsize=13)
fig.tight_layout()
fig.savefig(a.out, dpi=90)
print(a.out)
