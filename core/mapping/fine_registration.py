"""Fine matching of a recognised structure (Sec. III-C of the semantic-landmarks paper), in two steps.

1. Exhaustive 4D search (North, East on the Delta_NE grid, yaw in 5 deg steps over [0, 180) or [0, 360)
   by the model's symmetry; depth from the signed median of the height difference), the optimum being the
   smallest Euclidean (RMS) distance between the model's elevation map and the patch.
2. A robust ICP, 6 DOF: the structure's points against the model's surface, point-to-plane, the farthest
   points (outliers: seabed, the pipeline's flange, noise) discarded at each round (trimmed ICP). The
   registration itself runs in small_gicp (a maintained C++ library); `backend="scipy"` is the same
   trimmed loop written over scipy's KD-tree, kept to measure against (benchmarks/bench_mapping.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from .catalogue import CadModel, model_heights, top_surface
from .elevation import ElevationMap


@dataclass(frozen=True)
class FineParams:
    yaw_step_deg: float = 5.0
    search_cells: int = 4            # +- cells of N/E searched around the recognised patch centre
    trim: float = 0.2                # share of farthest points discarded at each ICP round
    rounds: int = 5
    max_corr: float = 0.25           # m
    sample_spacing: float = 0.02     # m between model surface samples (the ICP target)
    backend: str = "small_gicp"


@dataclass
class StructureFit:
    model: str
    matrix_4d: np.ndarray            # object -> world after step 1
    matrix: np.ndarray               # after step 2 (ICP)
    cost_4d: float
    n_points: int
    seconds_4d: float
    seconds_icp: float
    distances_4d: tuple[float, float] = (np.nan, np.nan)    # median, mean unsigned distance (m)
    distances: tuple[float, float] = (np.nan, np.nan)

    def to_dict(self) -> dict:
        return {"model": self.model, "matrix_4d": self.matrix_4d.tolist(), "matrix": self.matrix.tolist(),
                "cost_4d": self.cost_4d, "points": self.n_points, "seconds_4d": self.seconds_4d,
                "seconds_icp": self.seconds_icp, "median_4d_m": self.distances_4d[0], "mean_4d_m": self.distances_4d[1],
                "median_m": self.distances[0], "mean_m": self.distances[1], "pose": pose_summary(self.matrix)}


def pose_summary(T: np.ndarray) -> dict:
    from scipy.spatial.transform import Rotation
    yaw, pitch, roll = Rotation.from_matrix(T[:3, :3]).as_euler("ZYX", degrees=True)
    return {"north": float(T[0, 3]), "east": float(T[1, 3]), "depth": float(T[2, 3]), "roll_deg": float(roll),
            "pitch_deg": float(pitch), "yaw_deg": float(yaw)}


def _rz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def match_4d(field_map: ElevationMap, centre: tuple[float, float], model: CadModel,
             params: FineParams | None = None) -> tuple[np.ndarray, float]:
    """Step 1. field_map at Delta_NE cells; centre (N, E) of the recognised patch. -> (object->world, RMS)."""
    p = params or FineParams()
    res = field_map.res
    H = -field_map.depth.astype(np.float64)
    r = model.r_model + res
    n = int(np.ceil(r / res))
    m = 2 * n + 1
    ci, cj = (int(v) for v in field_map.cell_of(*centre))
    s = p.search_cells
    lo_i, lo_j = ci - s - n, cj - s - n
    win = np.full((m + 2 * s, m + 2 * s), np.nan)
    i0, j0 = max(lo_i, 0), max(lo_j, 0)
    i1, j1 = min(lo_i + m + 2 * s, H.shape[0]), min(lo_j + m + 2 * s, H.shape[1])
    if i1 > i0 and j1 > j0:
        win[i0 - lo_i:i1 - lo_i, j0 - lo_j:j1 - lo_j] = H[i0:i1, j0:j1]
    views = sliding_window_view(win, (m, m)).reshape(-1, m, m)           # every (di, dj) shift
    di, dj = np.meshgrid(np.arange(-s, s + 1), np.arange(-s, s + 1), indexing="ij")
    yy, xx = np.meshgrid(np.arange(m) - n, np.arange(m) - n, indexing="ij")
    disk = (np.hypot(xx, yy) * res <= r).ravel()
    V = views.reshape(views.shape[0], -1)[:, disk].astype(np.float32)
    # missing cells are the patch's, the same for every yaw: made -inf/+inf in turn once, so each yaw's
    # median is a plain partition (the middle rank stays that of the finite cells, to within one)
    F = np.isfinite(V)
    k_nan = np.cumsum(~F, axis=1)
    V = np.where(F, V, np.where(k_nan % 2 == 1, np.inf, -np.inf)).astype(np.float32)
    n_ok = F.sum(1)
    enough = n_ok >= 0.5 * V.shape[1]
    best = (np.inf, 0.0, 0, 0.0)
    for yaw in np.radians(np.arange(0.0, model.symmetry_deg, p.yaw_step_deg)):
        M = model_heights(model, res, n * res, yaw)
        M = M[:m, :m].ravel()[disk] if M.shape[0] >= m else np.pad(M, (0, m - M.shape[0])).ravel()[disk]
        D = V - M.astype(np.float32)[None, :]
        off = np.median(D, axis=1)                                        # signed median: the depth
        with np.errstate(invalid="ignore"):
            R = np.where(F, D - off[:, None], 0.0)
        rms = np.sqrt((R * R).sum(1) / np.maximum(n_ok, 1))
        rms = np.where(enough, rms, np.inf)
        k = int(np.argmin(rms))
        if rms[k] < best[0]:
            best = (float(rms[k]), float(yaw), k, float(off[k]))
    cost, yaw, k, off = best
    x = field_map.x0 + (ci + di.ravel()[k] + 0.5) * res
    y = field_map.y0 + (cj + dj.ravel()[k] + 0.5) * res
    T = np.eye(4)
    T[:3, :3] = _rz(yaw)
    T[:3, 3] = (x, y, -off)                   # model base height = median(patch - model); depth = -height
    return T, cost


def surface_samples(model: CadModel, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points and normals on the faces a downward sonar can see (not facing down), about `spacing` apart."""
    v, f = model.vertices, model.faces
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    nrm = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(nrm, axis=1)
    nrm = nrm / np.maximum(2 * area, 1e-12)[:, None]
    pts, nrms = [], []
    rng = np.random.default_rng(0)
    for fa, fb, fc, fn, ar in zip(a, b, c, nrm, area):
        if ar < 1e-9:
            continue
        k = max(int(np.ceil(ar / spacing**2)), 1)
        u, w = rng.random(k), rng.random(k)
        flip = u + w > 1
        u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
        pts.append(fa + u[:, None] * (fb - fa) + w[:, None] * (fc - fa))
        nrms.append(np.repeat(fn[None], k, 0))
    P, N = np.vstack(pts), np.vstack(nrms)
    # what a downward sonar sees: walls, and of the other faces those on top (not the underside of a beam,
    # not a base plate's bottom), whatever the file's winding
    lo = v.min(0)
    nx, ny = int(np.ceil((v[:, 0].max() - lo[0]) / spacing)) + 1, int(np.ceil((v[:, 1].max() - lo[1]) / spacing)) + 1
    top = top_surface(v, f, spacing, lo[0], lo[1], nx, ny)
    i = np.clip(((P[:, 0] - lo[0]) / spacing).astype(int), 0, nx - 1)
    j = np.clip(((P[:, 1] - lo[1]) / spacing).astype(int), 0, ny - 1)
    seen = (np.abs(N[:, 2]) < 0.5) | (-P[:, 2] >= np.nan_to_num(top[i, j], nan=np.inf) - 0.03)
    seen &= P[:, 2] < -1e-3                            # the base's underside lies on the seabed
    return P[seen], N[seen]


def structure_points(xyz: np.ndarray, model: CadModel, T: np.ndarray, margin: float = 0.3,
                     above_base: float = 0.08, seabed: ElevationMap | None = None) -> np.ndarray:
    """The cloud's points of the structure: within its footprint (turned by the pose) plus a margin, and
    higher than its base, or than the local seabed where one is given, by `above_base` (the seabed
    around and under it is not part of the model)."""
    local = (xyz - T[:3, 3]) @ T[:3, :3]
    lo, hi = model.vertices.min(0), model.vertices.max(0)
    ok = ((local[:, 0] > lo[0] - margin) & (local[:, 0] < hi[0] + margin) & (local[:, 1] > lo[1] - margin)
          & (local[:, 1] < hi[1] + margin) & (local[:, 2] < -above_base) & (local[:, 2] > lo[2] - margin))
    if seabed is not None:
        bed = seabed.sample(xyz[:, 0], xyz[:, 1])
        ok &= ~(xyz[:, 2] > np.nan_to_num(bed, nan=np.inf) - above_base)
    return xyz[ok]


def distances_to_model(points: np.ndarray, model: CadModel, T: np.ndarray) -> np.ndarray:
    """Unsigned distance of each point to the model's surface at pose T (VTK's exact point-triangle)."""
    if not len(points):
        return np.zeros(0)
    import pyvista as pv
    surf = model.polydata(T)
    d = pv.PolyData(np.asarray(points, float)).compute_implicit_distance(surf)["implicit_distance"]
    return np.abs(np.asarray(d))


def refine_icp(points: np.ndarray, model: CadModel, T0: np.ndarray, params: FineParams | None = None) -> np.ndarray:
    """Step 2: trimmed point-to-plane ICP of the structure's points onto the model, 6 DOF. -> object->world."""
    p = params or FineParams()
    if len(points) < 20:
        return T0
    target, normals = surface_samples(model, p.sample_spacing)
    # register in the object frame: source = the points taken into the object frame by the current pose
    T = T0.copy()
    src_all = np.asarray(points, float)
    corr = p.max_corr
    from scipy.spatial import cKDTree
    tree = cKDTree(target)
    if p.backend == "small_gicp":
        import small_gicp
        # the model's samples, downsampled with normals and a KD-tree, once for every round
        tgt_cloud, tgt_tree = small_gicp.preprocess_points(target, p.sample_spacing, 10, 2)
    for _ in range(p.rounds):
        local = (src_all - T[:3, 3]) @ T[:3, :3]
        d, _ = tree.query(local, distance_upper_bound=corr * 2)
        keep = np.isfinite(d)
        if keep.sum() < 20:
            break
        cut = np.quantile(d[keep], 1 - p.trim)
        keep &= d <= cut
        if p.backend == "small_gicp":
            src = small_gicp.voxelgrid_sampling(small_gicp.PointCloud(local[keep]), p.sample_spacing / 2, 2)
            res = small_gicp.align(tgt_cloud, src, tgt_tree, np.eye(4), registration_type="PLANE_ICP",
                                   max_correspondence_distance=corr, num_threads=2, max_iterations=30)
            D = np.asarray(res.T_target_source)            # local -> target (object frame)
        else:
            D = _point_to_plane(local[keep], target, normals, tree, corr)
        # world = T * object, object = D * local, local = T^-1 * world  =>  new T = T * D^-1
        T = T @ np.linalg.inv(D)
        corr = max(corr * 0.6, 3 * p.sample_spacing)
    return T


def _point_to_plane(src: np.ndarray, tgt: np.ndarray, nrm: np.ndarray, tree, max_corr: float, iters: int = 20) -> np.ndarray:
    """Point-to-plane ICP (linearised, Gauss-Newton) over scipy's KD-tree: the hand-written comparison."""
    D = np.eye(4)
    for _ in range(iters):
        q = src @ D[:3, :3].T + D[:3, 3]
        d, j = tree.query(q, distance_upper_bound=max_corr)
        ok = np.isfinite(d)
        if ok.sum() < 6:
            break
        qq, tt, nn = q[ok], tgt[j[ok]], nrm[j[ok]]
        A = np.hstack([np.cross(qq, nn), nn])
        b = ((tt - qq) * nn).sum(1)
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
        from scipy.spatial.transform import Rotation
        step = np.eye(4)
        step[:3, :3] = Rotation.from_rotvec(x[:3]).as_matrix()
        step[:3, 3] = x[3:]
        D = step @ D
        if np.linalg.norm(x) < 1e-6:
            break
    return D


def fit_structure(cloud_xyz: np.ndarray, field_map: ElevationMap, centre: tuple[float, float], model: CadModel,
                  params: FineParams | None = None, seabed: ElevationMap | None = None) -> StructureFit:
    """Both steps for one recognised structure, with their distances (median, mean) and times."""
    p = params or FineParams()
    t0 = time.perf_counter()
    T4, cost = match_4d(field_map, centre, model, p)
    t1 = time.perf_counter()
    near = cloud_xyz[np.hypot(cloud_xyz[:, 0] - T4[0, 3], cloud_xyz[:, 1] - T4[1, 3]) < model.r_model + 0.6]
    pts = structure_points(near, model, T4, seabed=seabed)
    T = refine_icp(pts, model, T4, p)
    t2 = time.perf_counter()
    pts_final = structure_points(near, model, T, seabed=seabed)
    d4 = distances_to_model(pts, model, T4)
    d = distances_to_model(pts_final, model, T)
    return StructureFit(model.name, T4, T, cost, len(pts_final), t1 - t0, t2 - t1,
                        (float(np.median(d4)), float(np.mean(d4))) if d4.size else (np.nan, np.nan),
                        (float(np.median(d)), float(np.mean(d))) if d.size else (np.nan, np.nan))
