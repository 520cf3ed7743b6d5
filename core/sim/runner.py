"""Simulate a scenario into a complete session: frames, navigation, and ground truth kept apart."""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from typing import Callable

import lz4.frame
import numpy as np

from ..session.session import Session
from ..sonar.frame import PolarFrame
from ..sonar.nav import NavTrack, Pose
from .acoustics import SonarSimulator
from .fitted import acoustics_for
from .recording import recording_for
from .scenarios import scenario

EPOCH_NS = 1_767_225_600_000_000_000   # 2026-01-01T00:00:00Z: simulated dives start here
Progress = Callable[[int, int], bool | None]   # (done, total) -> False to cancel


from ..errors import Cancelled  # noqa: E402  (re-exported: the simulator's cancel is the common one)


from ..session.blobs import load_npz, npz_bytes as _npz_bytes  # noqa: E402,F401  (load_npz: re-exported)


def simulate(name: str, out: str | os.PathLike, seed: int = 0, frames: int | None = None, beams: int | None = None,
             bins: int | None = None, progress: Progress | None = None, batch: int = 20,
             recording: str = "native", acoustics: str = "fitted") -> Session:
    """Render `frames` pings of scenario `name` into a new session at `out` and return it (open).
    `recording`: "native" stores the samples as the sonar's software writes them (8-bit compressed for ARIS and
    Gemini, recording.py), "full-scale" through stop 27's chain, "linear16" the 16-bit linear counts of the
    simulator before that chain. `acoustics`: "fitted" gives the sonar the acoustics fitted to its real
    pictures (fitted.py; ARIS and Gemini), "plain" the scenario's own (the dives before stop 38: with
    recording "full-scale", stops 27-37's)."""
    sc = scenario(name, beams, bins)
    rng = np.random.default_rng(seed)
    scene, traj = sc.build(rng)
    n = int(frames or sc.frames or np.ceil(traj.duration() * sc.spec.frame_rate))
    chain = recording_for(sc.spec, recording)
    params = acoustics_for(sc.spec, sc.params, acoustics)
    sim = SonarSimulator(scene, sc.spec, sc.mounting, params, seed=seed + 1, recording=chain)
    t_s = np.arange(n) / sc.spec.frame_rate
    t_ns = EPOCH_NS + np.rint(t_s * 1e9).astype(np.int64)
    xyz, rpy = traj.sample(t_s)
    nav_xyz, nav_rpy, nav_cov = sc.nav_noise.apply(t_s, xyz, rpy, np.random.default_rng(seed + 2))

    tmp = f"{os.fspath(out)}.partial"
    for p in (tmp, tmp + "-wal", tmp + "-shm"):
        if os.path.exists(p):
            os.remove(p)
    session = Session.create(tmp, sc.spec, sc.mounting, name=f"{name} (simulated, seed {seed})")
    try:
        st = session.store
        st.set_json("scenario", {"name": name, "seed": seed, "frames": n, "description": sc.description,
                                 "simulated": True, "recording": None if chain is None else
                                 {"kind": type(chain).__name__, **asdict(chain)}, "acoustics": acoustics,
                                 "params": asdict(params)})
        session.set_nav(NavTrack(t_ns, nav_xyz, nav_rpy, nav_cov))
        session.set_nav(NavTrack(t_ns, xyz, rpy), table="nav_truth")
        _write_scene(session, scene)
        buf, gts = [], []
        for i in range(n):
            img, gt = sim.render(float(t_s[i]), Pose(int(t_ns[i]), tuple(xyz[i]), tuple(rpy[i])))
            buf.append(PolarFrame(img, sim.bearings, sim.ranges, int(t_ns[i]), sc.spec, sc.mounting))
            gts.append((i, json.dumps({"xyz": xyz[i].tolist(), "rpy": rpy[i].tolist()}), int(gt.informative),
                        json.dumps(gt.features), json.dumps(gt.objects),
                        lz4.frame.compress(gt.object_mask.astype(np.int16).tobytes())))
            if len(buf) == batch or i == n - 1:
                with session.atomic():
                    session.frames.append(buf)
                    session.add_ground_truth(gts)
                buf, gts = [], []
                if progress is not None and progress(i + 1, n) is False:
                    raise Cancelled(f"simulation of {name} cancelled at frame {i + 1} of {n}")
        session.close()
    except BaseException:
        session.close()
        for p in (tmp, tmp + "-wal", tmp + "-shm"):
            if os.path.exists(p):
                os.remove(p)
        raise
    os.replace(tmp, out)
    return Session.open(out)


def _write_scene(session: Session, scene) -> None:
    """The true world (seabed grid, object meshes and classes) for the 3D pane and evaluation."""
    gx, gy, depth = scene.seabed.grid()
    objs = {}
    meta = []
    for k, o in enumerate(scene.objects):
        R, p = o.pose_at(0.0)
        m = o.mesh.transformed(R, p)
        objs[f"v{k}"] = m.vertices.astype(np.float32)
        objs[f"f{k}"] = m.faces.astype(np.int32)
        meta.append({"index": k, "name": o.name, "class": o.class_name, "position": list(p), "yaw": o.yaw,
                     "moving": o.motion is not None, "target": o.is_target,
                     "features": o.world_features(0.0).tolist()})
    with session.atomic():
        session.set_ground_truth_scene("seabed", _npz_bytes(x=gx, y=gy, depth=depth))
        session.set_ground_truth_scene("meshes", _npz_bytes(**objs))
        session.set_ground_truth_scene("objects", json.dumps(meta).encode())
