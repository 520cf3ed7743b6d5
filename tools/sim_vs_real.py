"""Side-by-side picture: simulated ARIS 3000 fans next to real ARIS frames of the watertank data.

    .venv/bin/python tools/sim_vs_real.py [--out sim_vs_real.png]
The simulated frames use the ARIS 3000 preset (30 deg, 128 beams, 14 deg vertical) looking at debris-like
objects (a tyre-sized torus stand-in, a bottle, a chain of boxes) on a concrete tank floor, shown with the
same display chain (fan remap, 8-bit, percentile stretch) as the real 8-bit fans.
"""

import argparse
import os
from dataclasses import replace

import cv2
import numpy as np

from sonardesk.core.sim.acoustics import AcousticParams, SonarSimulator
from sonardesk.core.sim.mesh import Mesh, box, ellipsoid, segment_pipe
from sonardesk.core.sim.scene import Scene, SceneObject, Seabed
from sonardesk.core.sonar import FanGeometry, Mounting, Pose
from sonardesk.core.sonar.presets import preset

HERE = os.path.dirname(os.path.abspath(__file__))
REAL = os.path.join(HERE, "..", "..", "shared", "data", "watertank-fls", "images")


def tank_scene(rng):
    bed = Seabed.rough(4.0, rng, (-10, 20, -10, 10), 0.25, relief=0.02, reflectivity=0.9, patchiness=0.3)
    ring = [(0.3 * np.cos(a), 0.3 * np.sin(a), -0.1) for a in np.linspace(0, 2 * np.pi, 17)]
    tyre = Mesh.merge([segment_pipe(a, b, 0.09, 8) for a, b in zip(ring[:-1], ring[1:])])
    objs = [SceneObject("tyre", "tire", tyre, (3.6, 0.2, 4.0), 0.3, reflectivity=2.5),
            SceneObject("bottle", "bottle", ellipsoid((0.15, 0.04, 0.04), 5, 8, (0, 0, -0.04)), (4.4, -0.5, 4.0), 1.0,
                        reflectivity=3.0, specular=True),
            SceneObject("chain", "chain", Mesh.merge([box((0.06, 0.04, 0.03), (0.07 * k, 0.02 * np.sin(k), -0.02))
                                                       for k in range(12)]), (5.2, 0.4, 4.0), 0.8, reflectivity=2.0)]
    return Scene(bed, objs, surface_z=0.0, volume_scatter=10.0)


def to8(polar, g):
    f = g.remap(polar.astype(np.float32))
    v = f[g.valid_mask]
    lo, hi = np.percentile(v, 2), np.percentile(v, 99.7)
    return np.clip((f - lo) / (hi - lo) * 255, 0, 255).astype(np.uint8)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="sim_vs_real.png")
    args = ap.parse_args()
    spec = replace(preset("aris-3000"), min_range=2.9, max_range=7.2, n_bins=430)
    # 1 m above the floor, tilted 14 deg down: the 14 deg aperture then covers the floor over the whole window
    sim = SonarSimulator(tank_scene(np.random.default_rng(0)), spec, Mounting((0, 0, 0), (0, np.radians(-14), 0)),
                         AcousticParams(r_ref=3.0, noise_floor=3e-4, psf_beams=0.8, tvg_exponent=3.8), seed=2)
    g = FanGeometry.fit(sim.bearings, sim.ranges, width=320, height=480)
    tiles = []
    for k, x in enumerate((0.0, 0.4, 0.8)):
        img, _ = sim.render(0.0, Pose(0, (x, 0.1 * k, 3.0), (0, 0, 0.05 * k)))
        tiles.append(to8(img, g))
    real = [cv2.imread(os.path.join(REAL, f"marine-debris-aris3k-{i}.png"), 0) for i in (10, 120, 305)]
    pad = lambda a: cv2.copyMakeBorder(cv2.resize(a, (320, 480)), 20, 4, 4, 4, cv2.BORDER_CONSTANT, value=40)
    top = np.hstack([pad(t) for t in tiles])
    bot = np.hstack([pad(r) for r in real])
    cv2.putText(top, "simulated ARIS 3000 (SonarDesk)", (10, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, 255, 1)
    cv2.putText(bot, "real ARIS Explorer 3000 (watertank)", (10, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, 255, 1)
    cv2.imwrite(args.out, np.vstack([top, bot]))
    print(args.out)
