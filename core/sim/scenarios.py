"""The named scenarios of the CLI: the scenes of all three papers plus the demo dive."""

from __future__ import annotations

from ..errors import NotFound

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from ..sonar.frame import Mounting, SonarSpec
from ..sonar.presets import MOUNTINGS, preset
from . import structures as S
from .acoustics import AcousticParams
from .scene import Scene, SceneObject, Seabed
from .trajectories import Hover, Lawnmower, NavNoise, Orbit, Trajectory, Transect


@dataclass
class Scenario:
    name: str
    description: str
    spec: SonarSpec
    mounting: Mounting
    build: Callable[[np.random.Generator], tuple[Scene, Trajectory]]
    frames: int | None = 400         # None: as many as the trajectory lasts
    params: AcousticParams = field(default_factory=AcousticParams)
    nav_noise: NavNoise = field(default_factory=NavNoise)


def _obj(name, cls, mf, pos, yaw=0.0, **kw) -> SceneObject:
    mesh, feats = mf
    return SceneObject(name, cls, mesh, tuple(map(float, pos)), float(yaw), features=feats, **kw)


POOL_DEPTH = 3.0


def _pool_seabed() -> Seabed:
    # smooth concrete floor: weak diffuse backscatter
    return Seabed.flat(POOL_DEPTH, (-30, 30, -30, 30), 1.0, reflectivity=0.35, roughness=0.6)


def build_pool_x(rng):
    scene = Scene(_pool_seabed(), name="pool-x")
    scene.objects.append(_obj("X", "x", S.x_target(), (0, 0, POOL_DEPTH), rng.uniform(0, np.pi), reflectivity=2.0,
                              specular=True))
    traj = Orbit((0.0, 0.0), radius=7.0, depth=0.8, speed=0.35, radius_wobble=4.5, wobble_period=14.0,
                 heading_sweep=np.radians(70), sweep_period=9.0, phase0=rng.uniform(0, 2 * np.pi))
    return scene, traj


def build_pool_multi(rng):
    scene = Scene(_pool_seabed(), name="pool-multi")
    kinds = [("X", "x", S.x_target()), ("square", "square", S.square_target()),
             ("triangle", "triangle", S.triangle_target()), ("T", "t", S.t_target())]
    spots = [(-3.0, -3.0), (3.0, -3.0), (3.0, 3.0), (-3.0, 3.0)]
    for (name, cls, mf), (x, y) in zip(kinds, spots):
        scene.objects.append(_obj(name, cls, mf, (x, y, POOL_DEPTH), rng.uniform(0, np.pi), reflectivity=2.0, specular=True))
    # passes that see one or several targets
    traj = Orbit((0.0, 0.0), radius=10.0, depth=0.8, speed=0.5, radius_wobble=5.5, wobble_period=15.0,
                 heading_sweep=np.radians(80), sweep_period=9.0, phase0=rng.uniform(0, 2 * np.pi))
    return scene, traj


def build_bay_cinder(rng):
    bed = Seabed.rough(6.0, rng, (-30, 30, -30, 30), 0.5, relief=0.25, reflectivity=0.8)
    scene = Scene(bed, name="bay-cinder", volume_scatter=40.0)
    z = float(bed.height(0.0, 0.0))
    scene.objects.append(_obj("cinder block", "cinder", S.cinder_block(), (0, 0, z + 0.02), rng.uniform(0, np.pi),
                              reflectivity=3.0))
    for k in range(25):   # clutter: rocks, debris
        x, y = rng.uniform(-12, 12, 2)
        if np.hypot(x, y) < 1.5:
            continue
        mf = S.stone(rng, rng.uniform(0.08, 0.3))
        scene.objects.append(_obj(f"rock {k}", "stone", mf, (x, y, float(bed.height(x, y))), rng.uniform(0, np.pi),
                                  reflectivity=rng.uniform(0.8, 2.0), is_target=False))
    traj = Orbit((0.0, 0.0), radius=5.5, depth=3.6, speed=0.3, radius_wobble=3.5, wobble_period=13.0,
                 heading_sweep=np.radians(75), sweep_period=8.0, heave=0.5, phase0=rng.uniform(0, 2 * np.pi))
    return scene, traj


def _swim(speed, period, amp):
    def motion(t):
        return np.array([speed * t, amp * np.sin(2 * np.pi * t / period), 0.0]), 0.3 * np.sin(2 * np.pi * t / period)
    return motion


def build_marina(rng):
    bed = Seabed.rough(5.0, rng, (-20, 80, -30, 30), 0.5, relief=0.4, reflectivity=0.5)
    scene = Scene(bed, name="marina", volume_scatter=20.0)
    objs = scene.objects
    # a wharf along y = 12 with piles every 4 m, and finger piers
    objs.append(_obj("wharf", "wharf", S.pier(60.0, 3.0, 0.2), (30, 13.5, 0.0), reflectivity=1.2, is_target=False))
    for i, x in enumerate(np.arange(2, 60, 4.0)):
        h = float(bed.height(x, 12.0))
        objs.append(_obj(f"pole {i}", "pole", S.pole(h + 0.5), (x, 12.0, h), reflectivity=2.5))
    for i, x in enumerate(np.arange(6, 60, 12.0)):
        h = float(bed.height(x, -10.0))
        objs.append(_obj(f"pole b{i}", "pole", S.pole(h + 0.5), (x, -10.0, h), reflectivity=2.5))
    for i, x in enumerate((10.0, 24.0, 40.0)):
        objs.append(_obj(f"hull {i}", "boat hull", S.boat_hull(rng.uniform(6, 10)), (x, 8.0, 0.0), np.radians(90) + rng.normal(0, 0.1),
                         reflectivity=1.5))
    for i in range(8):
        x, y = rng.uniform(0, 55), rng.uniform(12.8, 14.5) if i % 2 else rng.uniform(-9, -7)
        objs.append(_obj(f"stone {i}", "stone", S.stone(rng, rng.uniform(0.4, 0.9)), (x, y, float(bed.height(x, y))),
                         rng.uniform(0, np.pi), reflectivity=1.0))
    for i in range(6):
        x, y, z = rng.uniform(5, 50), rng.uniform(-6, 6), rng.uniform(1.5, 4.0)
        objs.append(_obj(f"fish {i}", "fish", S.fish(rng.uniform(0.25, 0.5)), (x, y, z), rng.uniform(0, 2 * np.pi),
                         reflectivity=1.2, motion=_swim(rng.uniform(-0.6, 0.6), rng.uniform(3, 8), 0.5)))
    objs.append(_obj("swimmer", "swimmer", S.swimmer(), (20.0, 2.0, 0.6), 0.0, reflectivity=1.3,
                     motion=_swim(0.5, 4.0, 0.3)))
    traj = Transect(np.array([[0.0, 0.0], [55.0, 2.0], [55.0, -3.0], [0.0, -2.0]]), speed=0.8, depth=0.5)
    return scene, traj


FIELD = (0.0, 50.0, 0.0, 34.0)


OILFIELD_PLACES = {"manifold": (12.0, 9.0), "template": (35.0, 24.0), "wellhead": (22.0, 28.0)}
# pipelines run between structures (the world model's graph): (name, radius, from, to)
OILFIELD_PIPES = (("pipeline 25cm", 0.25, "manifold", "template"), ("pipeline 10cm", 0.10, "template", "wellhead"))


def build_oilfield(rng, field=FIELD):
    bed = Seabed.rough(15.0, rng, (field[0] - 10, field[1] + 10, field[2] - 10, field[3] + 10), 0.25, relief=0.35,
                       reflectivity=0.7).with_texture(rng, 0.03, 0.6)
    scene = Scene(bed, name="oilfield")
    radius = {}
    for name, (x, y) in OILFIELD_PLACES.items():
        m = S.CATALOGUE[name]()
        radius[name] = float(np.hypot(m.vertices[:, 0], m.vertices[:, 1]).max())
        scene.objects.append(SceneObject(name, "structure", m, (x, y, float(bed.height(x, y))), float(rng.uniform(0, 2 * np.pi)),
                                         reflectivity=2.0, features=np.unique(m.vertices, axis=0)[:8]))
    for name, r, a_name, b_name in OILFIELD_PIPES:
        a, b = np.array(OILFIELD_PLACES[a_name], float), np.array(OILFIELD_PLACES[b_name], float)
        u = (b - a) / np.linalg.norm(b - a)
        a, b = a + u * (radius[a_name] + 0.4), b - u * (radius[b_name] + 0.4)     # from flange to flange
        pts = [a + (b - a) * f for f in np.linspace(0, 1, 9)]                      # laid on the bed, following it
        segs = [S.segment_pipe((*p, float(bed.height(*p)) - r), (*q, float(bed.height(*q)) - r), r, 12)
                for p, q in zip(pts[:-1], pts[1:])]
        scene.objects.append(SceneObject(name, "pipeline", S.Mesh.merge(segs), (0, 0, 0), 0.0, reflectivity=1.5,
                                         is_target=False))
    traj = Lawnmower(field[0], field[1], field[2], field[3], spacing=4.0, speed=0.8, depth=15.0 - 5.0)
    return scene, traj


MINI_FIELD = (0.0, 12.0, 1.0, 7.0)


def build_oilfield_mini(rng):
    """One manifold on a 12 x 6 m patch of seabed, three survey legs: a field small enough for tests."""
    bed = Seabed.rough(15.0, rng, (-8, 20, -8, 16), 0.25, relief=0.25, reflectivity=0.7).with_texture(rng, 0.03, 0.6)
    scene = Scene(bed, name="oilfield-mini")
    m = S.CATALOGUE["manifold"]()
    x, y = 6.0, 4.0
    scene.objects.append(SceneObject("manifold", "structure", m, (x, y, float(bed.height(x, y))),
                                     float(rng.uniform(0, 2 * np.pi)), reflectivity=2.0))
    traj = Lawnmower(*MINI_FIELD, spacing=3.0, speed=1.0, depth=10.0)
    return scene, traj


SCENARIOS: dict[str, Scenario] = {
    "pool-x": Scenario("pool-x", "The X target in a pool (the paper's X_1/X_2), Gemini 720i circling it",
                       preset("gemini-720i", 256, 400, 14.0), MOUNTINGS["fls-tilt-20"], build_pool_x, 400),
    "pool-multi": Scenario("pool-multi", "X, square, triangle and T targets in a pool (the paper's Multi)",
                           preset("gemini-720i", 256, 400, 16.0), MOUNTINGS["fls-tilt-20"], build_pool_multi, 400),
    "bay-cinder": Scenario("bay-cinder", "A cinder block on a cluttered bay floor (the paper's Cinder)",
                           preset("gemini-720i", 256, 400, 12.0), MOUNTINGS["fls-tilt-25"], build_bay_cinder, 400,
                           AcousticParams(noise_floor=2.5e-4)),
    "marina": Scenario("marina", "Poles, wharf, hulls, stones, fish and a swimmer seen by a P900-130 near the surface",
                       preset("p900-130", 384, 600, 30.0), MOUNTINGS["fls-tilt-10"], build_marina, 300,
                       AcousticParams(r_ref=10.0)),
    "oilfield": Scenario("oilfield", "A 50 x 34 m field with three structures and two pipelines, mapped by a downward "
                         "multibeam in a lawnmower at 5 m altitude", preset("mb2250", 256, 300, 8.0),
                         MOUNTINGS["profiler-down"], build_oilfield, None,
                         AcousticParams(r_ref=5.0, elevation_samples=24, gain=2.0e4),
                         # an INS is smooth from ping to ping; its error is the slow drift (worse through turns)
                         NavNoise(white_xyz=0.003, white_rpy=np.radians(0.02), drift_xyz=0.012, turn_drift=0.08)),
    "oilfield-mini": Scenario("oilfield-mini", "One manifold on a 12 x 6 m patch, three legs of a downward multibeam "
                              "(quick checks of field mapping)", preset("mb2250", 128, 200, 8.0),
                              MOUNTINGS["profiler-down"], build_oilfield_mini, None,
                              AcousticParams(r_ref=5.0, elevation_samples=16, gain=2.0e4),
                              NavNoise(white_xyz=0.003, white_rpy=np.radians(0.02), drift_xyz=0.012, turn_drift=0.08)),
}


def scenario(name: str, n_beams: int | None = None, n_bins: int | None = None) -> Scenario:
    try:
        sc = SCENARIOS[name]
    except KeyError:
        raise NotFound(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None
    if n_beams or n_bins:
        sc = replace(sc, spec=replace(sc.spec, n_beams=int(n_beams or sc.spec.n_beams), n_bins=int(n_bins or sc.spec.n_bins)))
    return sc
