"""A water-tank scene like the real ARIS watertank frames' (../shared/data/watertank-fls): debris on a
concrete floor seen by an ARIS 3000 from 1 m up, tilted 14 deg down, and the display chain (fan remap,
8-bit, percentile stretch) that turns a rendered ping into a picture like the dataset's. Used by the
side-by-side picture (tools/sim_vs_real.py) and the realism measurement (realism.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..sonar import FanGeometry, Mounting, Pose
from ..sonar.presets import preset
from .acoustics import AcousticParams, SonarSimulator
from .mesh import Mesh, box, ellipsoid, segment_pipe
from .scene import Scene, SceneObject, Seabed


def tank_scene(rng: np.random.Generator) -> Scene:
    bed = Seabed.rough(4.0, rng, (-10, 20, -10, 10), 0.25, relief=0.02, reflectivity=0.9, patchiness=0.3)
    ring = [(0.3 * np.cos(a), 0.3 * np.sin(a), -0.1) for a in np.linspace(0, 2 * np.pi, 17)]
    tyre = Mesh.merge([segment_pipe(a, b, 0.09, 8) for a, b in zip(ring[:-1], ring[1:])])
    objs = [SceneObject("tyre", "tire", tyre, (3.6, 0.2, 4.0), 0.3, reflectivity=2.5),
            SceneObject("bottle", "bottle", ellipsoid((0.15, 0.04, 0.04), 5, 8, (0, 0, -0.04)), (4.4, -0.5, 4.0), 1.0,
                        reflectivity=3.0, specular=True),
            SceneObject("chain", "chain", Mesh.merge([box((0.06, 0.04, 0.03), (0.07 * k, 0.02 * np.sin(k), -0.02))
                                                       for k in range(12)]), (5.2, 0.4, 4.0), 0.8, reflectivity=2.0)]
    return Scene(bed, objs, surface_z=0.0, volume_scatter=10.0)


def tank_simulator(sonar: str = "aris-3000", seed: int = 2) -> SonarSimulator:
    """The preset over the dataset's range window (2.9-7.2 m, 430 bins)."""
    spec = replace(preset(sonar), min_range=2.9, max_range=7.2, n_bins=430)
    return SonarSimulator(tank_scene(np.random.default_rng(0)), spec, Mounting((0, 0, 0), (0, np.radians(-14), 0)),
                          AcousticParams(r_ref=3.0, noise_floor=3e-4, psf_beams=0.8, tvg_exponent=3.8), seed=seed)


def display_fan(polar: np.ndarray, g: FanGeometry) -> np.ndarray:
    """Polar intensities -> the 8-bit fan picture (2nd-99.7th percentile stretch over the fan)."""
    f = g.remap(polar.astype(np.float32))
    v = f[g.valid_mask]
    lo, hi = np.percentile(v, 2), np.percentile(v, 99.7)
    out = np.clip((f - lo) / max(hi - lo, 1e-9) * 255, 0, 255).astype(np.uint8)
    out[~g.valid_mask] = 0
    return out


def simulated_tank_fans(n: int, seed: int = 0, sonar: str = "aris-3000", size: tuple[int, int] = (320, 480)) -> list[np.ndarray]:
    """n fan pictures (height x width = 480 x 320, like the dataset) from poses moving over the debris."""
    sim = tank_simulator(sonar, seed + 2)
    g = FanGeometry.fit(sim.bearings, sim.ranges, width=size[0], height=size[1])
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        pose = Pose(0, (rng.uniform(-0.4, 1.0), rng.uniform(-0.4, 0.4), 3.0), (0, 0, rng.uniform(-0.12, 0.12)))
        img, _ = sim.render(0.1 * k, pose)
        out.append(display_fan(img, g))
    return out
