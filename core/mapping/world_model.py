"""The light world model of Sec. III-D: the structures replaced by their CAD models at their fitted poses,
the pipelines found as lines on the seabed, and the remaining points as a seabed surface interpolated on
a grid and decimated to the chosen level of detail (VTK's decimation, through pyvista). Also the graph of
the field: structures as nodes, the pipelines that join them as edges (the paper's "connectivity
information"). Pipelines are found as the paper suggests for them: line detection on the elevation map
(heights above a local seabed reference, probabilistic Hough transform)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .elevation import ElevationMap


@dataclass(frozen=True)
class WorldModelParams:
    seabed_cell: float = 0.5          # m: the seabed grid before decimation (the level of detail)
    decimate: float = 0.75            # share of the seabed triangles VTK's decimation removes
    structure_clearance: float = 0.15  # m: points this close to a fitted model belong to it
    pipe_min_height: float = 0.08     # m above the local seabed for a cell to be part of a pipe
    pipe_min_length: float = 3.0      # m
    pipe_join: float = 3.5            # m: a pipe end this far from a structure's footprint joins it


@dataclass
class Pipeline:
    a: tuple[float, float, float]
    b: tuple[float, float, float]
    radius: float
    ends: tuple[str | None, str | None] = (None, None)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.subtract(self.b, self.a)))

    def to_dict(self) -> dict:
        return {"from": list(self.a), "to": list(self.b), "radius_m": self.radius, "length_m": self.length,
                "joins": list(self.ends)}


@dataclass
class WorldModel:
    seabed_points: np.ndarray          # (V, 3) float32 NED
    seabed_faces: np.ndarray           # (F, 3) int32
    structures: list[dict]             # name, model, matrix
    pipelines: list[Pipeline]
    stats: dict = field(default_factory=dict)

    def graph(self) -> dict:
        nodes = [{"id": s["name"], "model": s["model"], "position": list(np.asarray(s["matrix"])[:3, 3])}
                 for s in self.structures]
        edges = [{"from": p.ends[0], "to": p.ends[1], "pipeline": i, "radius_m": p.radius, "length_m": p.length}
                 for i, p in enumerate(self.pipelines) if p.ends[0] and p.ends[1]]
        return {"nodes": nodes, "edges": edges, "pipelines": [p.to_dict() for p in self.pipelines]}

    def seabed_polydata(self):
        import pyvista as pv
        return pv.PolyData(self.seabed_points.astype(float),
                           np.hstack([np.full((len(self.seabed_faces), 1), 3), self.seabed_faces]).ravel())

    @property
    def nbytes(self) -> int:
        """Seabed vertices and faces, plus a pose (16 float32) and a catalogue name per structure and two
        ends and a radius per pipeline: the meshes themselves are the catalogue's, shared by every map."""
        return int(self.seabed_points.size * 4 + self.seabed_faces.size * 4 + len(self.structures) * (64 + 32)
                   + len(self.pipelines) * 28)


def seabed_surface(points: np.ndarray, p: WorldModelParams, max_gap: float = 2.0):
    """Seabed points -> a decimated triangle surface (pyvista PolyData, NED coordinates). Cells without
    points (under a structure taken out, between pings) are interpolated linearly from their neighbours
    when data lies within `max_gap` m; the surface stops where the survey did (no invented margins)."""
    import pyvista as pv
    from scipy import ndimage
    from scipy.interpolate import griddata
    m = ElevationMap.from_points(points, p.seabed_cell)
    z = m.depth.astype(np.float64)
    v = np.isfinite(z)
    xs, ys = m.centres()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    near = ndimage.distance_transform_edt(~v) * p.seabed_cell <= max_gap
    holes = near & ~v
    if holes.any() and v.sum() >= 3:
        z[holes] = griddata(np.c_[X[v], Y[v]], z[v], (X[holes], Y[holes]), method="linear")
    keep = np.isfinite(z)
    nx, ny = z.shape
    ids = np.arange(nx * ny).reshape(nx, ny)
    quads = [ids[:-1, :-1], ids[1:, :-1], ids[1:, 1:], ids[:-1, 1:]]
    a, b, c, d = (q.ravel() for q in quads)
    k = keep.ravel()
    tri = np.concatenate([np.stack([a, b, c], 1)[k[a] & k[b] & k[c]], np.stack([a, c, d], 1)[k[a] & k[c] & k[d]]])
    surf = pv.PolyData(np.stack([X.ravel(), Y.ravel(), np.nan_to_num(z.ravel())], 1),
                       np.hstack([np.full((len(tri), 1), 3), tri]).ravel()).clean()
    if p.decimate > 0 and surf.n_cells:
        surf = surf.decimate_pro(p.decimate, preserve_topology=True)
    return surf


def find_pipelines(field_map: ElevationMap, reference: np.ndarray, exclude: np.ndarray,
                   structures: list[dict], radii: dict[str, float], p: WorldModelParams) -> list[Pipeline]:
    """Lines of raised cells (heights above `reference`, outside `exclude`), joined to the structures
    whose footprint their ends reach."""
    import cv2
    H = -field_map.depth.astype(np.float64)
    rel = H - reference
    mask = np.isfinite(rel) & (rel > p.pipe_min_height) & ~exclude
    mask = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    res = field_map.res
    lines = cv2.HoughLinesP(mask * 255, 1, np.pi / 180, threshold=int(1.0 / res),
                            minLineLength=int(p.pipe_min_length / res), maxLineGap=int(1.0 / res))
    if lines is None:
        return []
    segs = _merge_segments([l.astype(float) for l in np.asarray(lines).reshape(-1, 4)], res)
    out = []
    for (j0, i0, j1, i1) in segs:                # cv2 gives (x=col, y=row)
        n0, e0 = field_map.x0 + (i0 + 0.5) * res, field_map.y0 + (j0 + 0.5) * res
        n1, e1 = field_map.x0 + (i1 + 0.5) * res, field_map.y0 + (j1 + 0.5) * res
        t = np.linspace(0, 1, 50)
        ii = np.clip((i0 + t * (i1 - i0)).astype(int), 0, H.shape[0] - 1)
        jj = np.clip((j0 + t * (j1 - j0)).astype(int), 0, H.shape[1] - 1)
        hv = rel[ii, jj]
        radius = float(np.nanpercentile(hv, 75) / 2) if np.isfinite(hv).any() else 0.0
        za = float(-np.nan_to_num(reference[ii[0], jj[0]]) - radius)
        zb = float(-np.nan_to_num(reference[ii[-1], jj[-1]]) - radius)
        ends = tuple(_nearest_structure((n, e), structures, radii, p.pipe_join) for n, e in ((n0, e0), (n1, e1)))
        out.append(Pipeline((n0, e0, za), (n1, e1, zb), radius, ends))
    return out


def _merge_segments(segs: list[np.ndarray], res: float, angle_tol: float = np.radians(4), offset_tol: float = 0.6):
    """Hough gives many overlapping pieces of one pipe: group them by direction and offset, one segment
    per group spanning its pieces."""
    groups: list[list[np.ndarray]] = []
    for s in sorted(segs, key=lambda s: -np.hypot(s[2] - s[0], s[3] - s[1])):
        d = np.array([s[2] - s[0], s[3] - s[1]])
        d /= np.linalg.norm(d) + 1e-12
        for g in groups:
            g0 = g[0]
            gd = np.array([g0[2] - g0[0], g0[3] - g0[1]])
            gd /= np.linalg.norm(gd) + 1e-12
            nrm = np.array([-gd[1], gd[0]])
            off = abs(np.dot(np.array([s[0] - g0[0], s[1] - g0[1]]), nrm)) * res
            if abs(np.dot(d, gd)) > np.cos(angle_tol) and off < offset_tol:
                g.append(s)
                break
        else:
            groups.append([s])
    out = []
    for g in groups:
        g0 = g[0]
        gd = np.array([g0[2] - g0[0], g0[3] - g0[1]])
        gd /= np.linalg.norm(gd) + 1e-12
        pts = np.array([[s[0], s[1]] for s in g] + [[s[2], s[3]] for s in g])
        t = (pts - g0[:2]) @ gd
        a, b = g0[:2] + t.min() * gd, g0[:2] + t.max() * gd
        out.append((a[0], a[1], b[0], b[1]))
    return out


def _nearest_structure(ne, structures, radii, join) -> str | None:
    best, name = np.inf, None
    for s in structures:
        c = np.asarray(s["matrix"])[:2, 3]
        d = np.hypot(*(np.asarray(ne) - c)) - radii.get(s["model"], 0.0)
        if d < best:
            best, name = d, s["name"]
    return name if best <= join else None


def seabed_rms(points: np.ndarray, surface, n: int = 200_000, seed: int = 0) -> float:
    """RMS of the unsigned distance from (a random subset of) seabed points to the seabed surface."""
    import pyvista as pv
    if not len(points):
        return float("nan")
    rng = np.random.default_rng(seed)
    sub = points[rng.choice(len(points), min(n, len(points)), replace=False)]
    d = pv.PolyData(sub.astype(float)).compute_implicit_distance(surface)["implicit_distance"]
    return float(np.sqrt(np.mean(np.square(d))))
