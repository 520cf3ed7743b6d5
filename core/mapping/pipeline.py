"""The semantic-landmarks paper end to end over a profiling-multibeam session: field cloud, swaths,
swath registration, field elevation map, recognition against the catalogue, fine registration of each
structure found, world model. One call, with progress by stage and cancel (a cancelled run returns
nothing and stores nothing); `store` keeps the result in the session through its command."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from ..errors import Cancelled, InputError
from .catalogue import CadModel
from .cloud import FieldCloud, check_profiler, field_cloud
from .elevation import ElevationMap
from .fine_registration import FineParams, StructureFit, distances_to_model, fit_structure
from .recognition import Detection, RecognitionParams, recognise, seabed_map, seabed_reference
from .swath_registration import SwathRegistrationParams, SwathShift, register_swaths
from .swaths import Swath, swaths_of_session
from .world_model import WorldModel, WorldModelParams, find_pipelines, seabed_rms, seabed_surface

StageProgress = Callable[[str, int, int], bool | None]     # (stage, done, total) -> False to cancel
STAGES = ("cloud", "registration", "recognition", "fitting", "world model")
MAP_FORMAT = 1


@dataclass(frozen=True)
class MapParams:
    resolution: float = 0.05                 # m: elevation maps (registration, display)
    min_snr_db: float = 15.0
    below_bed: float = 0.3                   # m: detections this far under the local seabed are dropped
    registration: SwathRegistrationParams = field(default_factory=SwathRegistrationParams)
    recognition: RecognitionParams = field(default_factory=RecognitionParams)
    fine: FineParams = field(default_factory=FineParams)
    world: WorldModelParams = field(default_factory=WorldModelParams)
    frames: tuple[int, int] | None = None    # [first, last] frame range; None = all

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def with_grid(cls, resolution: float | None = None, delta_ne: float | None = None, **kw) -> "MapParams":
        from dataclasses import replace
        p = cls(**kw)
        if resolution:
            p = replace(p, resolution=resolution, registration=replace(p.registration, resolution=resolution))
        if delta_ne:
            p = replace(p, recognition=replace(p.recognition, delta_ne=delta_ne))
        return p


@dataclass
class FieldMapReport:
    params: MapParams
    swaths: list[Swath]
    shifts: list[SwathShift]
    cloud: FieldCloud                        # registered
    swath_of_point: np.ndarray               # (N,) int16, -1 = not in a swath (turns)
    field_map: ElevationMap                  # registered, at params.resolution
    detections: list[Detection]
    fits: list[StructureFit]
    world: WorldModel
    seconds: dict
    models: list[CadModel]

    def result(self) -> dict:
        return {"format": MAP_FORMAT, "swaths": [s.to_dict() for s in self.swaths],
                "shifts": [s.to_dict() for s in self.shifts], "detections": [d.to_dict() for d in self.detections],
                "fits": [f.to_dict() for f in self.fits], "graph": self.world.graph(), "world": self.world.stats,
                "seconds": self.seconds, "points": len(self.cloud),
                "map": {"x0": self.field_map.x0, "y0": self.field_map.y0, "res": self.field_map.res,
                        "shape": list(self.field_map.shape)}}

    def arrays(self, max_points: int = 400_000) -> dict[str, np.ndarray]:
        """What the 3D pane needs again after reopening: a display subsample of the registered cloud with
        its swath, the registered map, the seabed surface, and each structure's points with their
        distance to the fitted model."""
        rng = np.random.default_rng(0)
        n = len(self.cloud)
        pick = np.sort(rng.choice(n, max_points, replace=False)) if n > max_points else np.arange(n)
        out = {"cloud": self.cloud.xyz[pick].astype(np.float32), "cloud_swath": self.swath_of_point[pick],
               "cloud_correction": self.correction[pick].astype(np.float16),
               "map_depth": self.field_map.depth.astype(np.float16),
               "seabed_points": self.world.seabed_points.astype(np.float32),
               "seabed_faces": self.world.seabed_faces.astype(np.int32)}
        for k, (f, pts, d) in enumerate(self._structure_points):
            out[f"fit{k}_points"] = pts.astype(np.float32)
            out[f"fit{k}_distance"] = d.astype(np.float32)
        return out

    _structure_points: list = field(default_factory=list)
    correction: np.ndarray | None = None     # (N, 3) the registration's shift of each point


def _stage(progress: StageProgress | None, name: str):
    def cb(done: int, total: int):
        if progress is not None and progress(name, done, total) is False:
            return False
        return None
    return cb


def build_field_map(session, catalogue: list[CadModel], params: MapParams | None = None,
                    progress: StageProgress | None = None) -> FieldMapReport:
    """The whole pipeline. Raises InputError with one line for sessions it cannot map."""
    p = params or MapParams()
    check_profiler(session)
    if not catalogue:
        raise InputError("the catalogue holds no models")
    name = session.store.path.name
    secs: dict[str, float] = {}
    t0 = time.perf_counter()
    frames = None if p.frames is None else np.arange(p.frames[0], min(p.frames[1], len(session) - 1) + 1)
    swaths = swaths_of_session(session, frames)
    if len(swaths) < 2:
        raise InputError(f"{name}: {len(swaths)} survey leg found; a field map registers swaths to each other and "
                         "needs at least two overlapping legs")
    in_swath = np.concatenate([np.arange(s.first, s.last + 1) for s in swaths])
    cloud = field_cloud(session, in_swath, p.min_snr_db, _stage(progress, "cloud"))
    secs["cloud"] = time.perf_counter() - t0

    t = time.perf_counter()
    first = np.array([s.first for s in swaths])
    sw = (np.searchsorted(first, cloud.frame, side="right") - 1).astype(np.int16)
    per = [cloud.xyz[sw == k] for k in range(len(swaths))]
    shifts = register_swaths(per, p.registration, _stage(progress, "registration"))
    corr = np.zeros_like(cloud.xyz)
    for k, sh in enumerate(shifts):
        corr[sw == k] = sh.correction(cloud.xyz[sw == k])
    xyz = cloud.xyz + corr
    rp = p.recognition
    below = _below_the_bed(xyz, rp, p.below_bed)
    reg = FieldCloud(xyz[~below], cloud.frame[~below], cloud.beam[~below])
    xyz, sw, corr = reg.xyz, sw[~below], corr[~below]
    fmap = ElevationMap.from_points(xyz, p.resolution)
    secs["registration"] = time.perf_counter() - t

    t = time.perf_counter()
    rmap = ElevationMap.from_points(xyz, rp.delta_ne, _snap(fmap.bounds, rp.delta_ne))
    detections = recognise(fmap, catalogue, rp, _stage(progress, "recognition"))
    secs["recognition"] = time.perf_counter() - t

    t = time.perf_counter()
    bed = seabed_map(rmap, rp.seabed_window)
    by_name = {m.name: m for m in catalogue}
    fits = []
    found = [d for d in detections if d.found]
    for k, d in enumerate(found):
        f = fit_structure(xyz, rmap, d.xy, by_name[d.model], p.fine, seabed=bed)
        fits.append(f)
        if _stage(progress, "fitting")(k + 1, len(found)) is False:
            raise Cancelled(f"fitting cancelled after {k + 1} of {len(found)} structures")
    secs["fitting"] = time.perf_counter() - t

    t = time.perf_counter()
    world, structure_pts = world_model(reg, rmap, bed, fits, by_name, p.world, session)
    secs["world model"] = time.perf_counter() - t
    _stage(progress, "world model")(1, 1)
    secs["total"] = time.perf_counter() - t0
    world.stats["below_bed_points"] = int(below.sum())
    rep = FieldMapReport(p, swaths, shifts, reg, sw, fmap, detections, fits, world, secs, list(catalogue))
    rep._structure_points = structure_pts
    rep.correction = corr
    return rep


def _below_the_bed(xyz: np.ndarray, rp: RecognitionParams, margin: float) -> np.ndarray:
    """Detections deeper than the local seabed by more than `margin`: nothing lies under the bed, so these
    are multipath echoes (a structure's echo via the surface, in its own shadow) or noise at the fan's edge."""
    b = _snap((xyz[:, 0].min(), xyz[:, 0].max() + rp.delta_ne, xyz[:, 1].min(), xyz[:, 1].max() + rp.delta_ne),
              rp.delta_ne)
    m = ElevationMap.from_points(xyz, rp.delta_ne, b)
    bed = seabed_map(m, rp.seabed_window).sample(xyz[:, 0], xyz[:, 1])
    return np.nan_to_num(xyz[:, 2] - bed, nan=0.0) > margin


def _snap(b, res):
    return (np.floor(b[0] / res) * res, np.ceil(b[1] / res) * res, np.floor(b[2] / res) * res, np.ceil(b[3] / res) * res)


def world_model(cloud: FieldCloud, rmap: ElevationMap, ref_map: ElevationMap, fits: list[StructureFit],
                models: dict[str, CadModel], p: WorldModelParams, session=None):
    """Structures out of the cloud (points near their fitted model), pipelines found, seabed surface of
    the rest; sizes and the seabed error. -> (WorldModel, [(fit, its points, their distances)])."""
    xyz = cloud.xyz
    is_structure = np.zeros(len(xyz), bool)
    structure_pts = []
    structures = []
    counts: dict[str, int] = {}
    for f in fits:
        m = models[f.model]
        T = f.matrix
        near = np.hypot(xyz[:, 0] - T[0, 3], xyz[:, 1] - T[1, 3]) < m.r_model + 0.5
        idx = np.nonzero(near)[0]
        d = distances_to_model(xyz[idx], m, T)
        # the structure's: near its surface, or over its footprint and off the seabed (walls the sonar smears)
        local = (xyz[idx] - T[:3, 3]) @ T[:3, :3]
        lo, hi = m.vertices.min(0), m.vertices.max(0)
        over = ((local[:, 0] > lo[0] - 0.3) & (local[:, 0] < hi[0] + 0.3) & (local[:, 1] > lo[1] - 0.3)
                & (local[:, 1] < hi[1] + 0.3))
        bed = ref_map.sample(xyz[idx, 0], xyz[idx, 1])
        mine = (d < p.structure_clearance) | (over & (xyz[idx, 2] < np.nan_to_num(bed, nan=np.inf) - 0.08))
        is_structure[idx[mine]] = True
        structure_pts.append((f, xyz[idx[mine]], d[mine]))
        counts[m.name] = counts.get(m.name, 0) + 1
        structures.append({"name": m.name if counts[m.name] == 1 else f"{m.name} {counts[m.name]}", "model": m.name,
                           "matrix": T.tolist()})
    # pipelines: on the recognition map, away from the structures' footprints
    exclude = np.zeros(rmap.shape, bool)
    xs, ys = rmap.centres()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    for f in fits:
        r = models[f.model].r_model + 0.3
        exclude |= np.hypot(X - f.matrix[0, 3], Y - f.matrix[1, 3]) < r
    local = seabed_reference(-rmap.depth.astype(np.float64), rmap.res, 2.0, coarse=0.25)
    pipes = find_pipelines(rmap, local, exclude, structures, {k: m.r_model for k, m in models.items()}, p)
    on_pipe = np.zeros(len(xyz), bool)
    for pp in pipes:
        a, b = np.array(pp.a[:2]), np.array(pp.b[:2])
        u = (b - a) / max(np.linalg.norm(b - a), 1e-9)
        q = xyz[:, :2] - a
        along = q @ u
        across = np.abs(q @ np.array([-u[1], u[0]]))
        on_pipe |= (along > -0.3) & (along < np.linalg.norm(b - a) + 0.3) & (across < pp.radius + 0.25)
    seabed = xyz[~is_structure & ~on_pipe]
    surf = seabed_surface(seabed, p)
    faces = surf.faces.reshape(-1, 4)[:, 1:]
    wm = WorldModel(np.asarray(surf.points, np.float32), faces.astype(np.int32), structures, pipes)
    stats = {"raw_points": len(xyz), "raw_bytes": int(len(xyz) * 12), "seabed_points": int(len(seabed)),
             "structure_points": int(is_structure.sum()), "pipeline_points": int(on_pipe.sum()),
             "seabed_vertices": int(len(wm.seabed_points)), "seabed_triangles": int(len(faces)),
             "world_bytes": wm.nbytes, "catalogue_bytes": int(sum(m.vertices.size * 4 + m.faces.size * 4
                                                                   for m in models.values()))}
    stats["compression"] = stats["raw_bytes"] / max(stats["world_bytes"], 1)
    stats["seabed_rms_m"] = seabed_rms(seabed, surf)
    truth = _true_seabed(session)
    if truth is not None:
        gx, gy, gd = truth
        from scipy.interpolate import RegularGridInterpolator
        f = RegularGridInterpolator((gx, gy), gd, bounds_error=False)
        v = np.asarray(surf.points)
        err = v[:, 2] - f(v[:, :2])
        stats["seabed_vs_truth_rms_m"] = float(np.sqrt(np.nanmean(err**2)))
        # of which a constant: the depth error of the anchor swath's navigation, which no registration sees
        stats["seabed_vs_truth_offset_m"] = float(np.nanmedian(err))
        stats["seabed_vs_truth_rms_without_offset_m"] = float(np.sqrt(np.nanmean((err - np.nanmedian(err)) ** 2)))
    wm.stats = stats
    return wm, structure_pts


def _true_seabed(session):
    if session is None:
        return None
    from ..session.ground_truth import GroundTruth
    from ..sim.runner import load_npz
    gt = GroundTruth(session)
    blob = gt.scene("seabed") if gt else None
    if blob is None:
        return None
    d = load_npz(blob)
    return d["x"], d["y"], d["depth"]


def store(session, report: FieldMapReport) -> int:
    """Keep the run in the session (undoable): one row with its arrays, its models and fits."""
    from ..session.field_maps import StoreFieldMap
    cmd = session.commands.push(StoreFieldMap(_plain(report.params.to_dict()), _plain(report.result()),
                                              report.arrays(), report.models))
    return int(cmd.run_id)


def _plain(o):
    """JSON-ready: numpy scalars and arrays to Python, NaN kept as None."""
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if isinstance(o, np.ndarray):
        return _plain(o.tolist())
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not np.isfinite(o):
        return None
    return o
