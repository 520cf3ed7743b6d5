"""The CAD catalogue of the semantic-landmarks paper (Sec. III-B): coarse models of the structures that
may be on the field, read from STL (binary or ASCII), OBJ or PLY by VTK's readers (through pyvista).

Convention: metres, origin at the centre of the footprint, z down (NED, like the rest of SonarDesk), the
base on z = 0 so the structure rises to negative z. A model drawn z-up is read with `z_up=True`.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, NotFound

MESH_SUFFIXES = (".stl", ".obj", ".ply")


@dataclass
class CadModel:
    """One catalogue entry: a triangle mesh in its object frame plus what recognition needs of it."""

    name: str
    vertices: np.ndarray          # (V, 3) float64, object frame (z down, base at 0)
    faces: np.ndarray             # (F, 3) int64
    source: str = ""
    symmetry_deg: float = 360.0   # yaw period: 180 for a model that looks the same turned half way round
    meta: dict = field(default_factory=dict)

    @property
    def r_model(self) -> float:
        """The largest horizontal distance from the centre to a point of the model (Sec. III-B2)."""
        return float(np.hypot(self.vertices[:, 0], self.vertices[:, 1]).max())

    @property
    def height(self) -> float:
        return float(-self.vertices[:, 2].min())

    @property
    def sha256(self) -> str:
        h = hashlib.sha256(np.ascontiguousarray(self.vertices, np.float64).tobytes())
        h.update(np.ascontiguousarray(self.faces, np.int64).tobytes())
        return h.hexdigest()

    def transformed(self, T: np.ndarray) -> np.ndarray:
        return self.vertices @ T[:3, :3].T + T[:3, 3]

    def polydata(self, T: np.ndarray | None = None):
        import pyvista as pv
        v = self.vertices if T is None else self.transformed(T)
        return pv.PolyData(v, np.hstack([np.full((len(self.faces), 1), 3), self.faces]).ravel())


def read_mesh(path: str | Path, name: str | None = None, z_up: bool = False) -> CadModel:
    """A mesh file -> CadModel, centred on its footprint with its base on z = 0. InputError names the file."""
    import pyvista as pv
    path = Path(path)
    if not path.exists():
        raise NotFound(f"{path}: no such file")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(f"{path}: not a mesh file SonarDesk reads (give .stl, .obj or .ply)")
    import logging
    import warnings
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")       # VTK's own complaints (warnings, root-logger errors): ours
            logging.disable(logging.ERROR)        # below names the file in one line
            try:
                data = pv.read(str(path))
            finally:
                logging.disable(logging.NOTSET)
    except Exception as e:       # VTK's readers raise many kinds; the user needs one line
        raise InputError(f"{path}: not a readable mesh ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})") from None
    if not isinstance(data, pv.PolyData):
        data = data.extract_surface()
    if data.n_points == 0 or data.n_cells == 0:
        raise InputError(f"{path}: holds no triangles (empty, or not a mesh)")
    tri = data.triangulate().clean()
    faces = tri.faces.reshape(-1, 4)
    if len(faces) == 0 or not np.all(faces[:, 0] == 3):
        raise InputError(f"{path}: holds no surface triangles")
    v = np.asarray(tri.points, float)
    if not np.all(np.isfinite(v)):
        raise InputError(f"{path}: has vertices that are not numbers")
    if z_up:
        v = v * np.array([1.0, -1.0, -1.0])       # z up (x, y, z) -> NED-like (x, -y, -z): a proper rotation
    lo, hi = v.min(0), v.max(0)
    v = v - np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])
    model = CadModel(name or path.stem, v, faces[:, 1:].astype(np.int64), str(path))
    model.symmetry_deg = yaw_symmetry(model)
    return model


def load_catalogue(folder: str | Path | None = None) -> list[CadModel]:
    """Every mesh in `folder` (default: the bundled structures), largest first (the order recognition takes)."""
    from ...resources import path as resource
    folder = Path(folder) if folder is not None else resource("cad", "structures")
    if not folder.is_dir():
        raise NotFound(f"{folder}: no such catalogue folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    if not files:
        raise InputError(f"{folder}: no .stl, .obj or .ply models in this catalogue folder")
    return sorted((read_mesh(p) for p in files), key=lambda m: -m.r_model)


def top_surface(vertices: np.ndarray, faces: np.ndarray, res: float, x0: float, y0: float, nx: int, ny: int) -> np.ndarray:
    """Heights (-z) of the highest surface over each cell centre of a (nx north, ny east) grid: what a
    downward sonar sees of a mesh. NaN where no triangle covers a cell. A z-buffer over triangles."""
    out = np.full((nx, ny), -np.inf)
    tri = vertices[faces]                                        # (F, 3, 3)
    for a, b, c in tri:
        xs, ys = (a[0], b[0], c[0]), (a[1], b[1], c[1])
        i0, i1 = int(np.floor((min(xs) - x0) / res)), int(np.ceil((max(xs) - x0) / res))
        j0, j1 = int(np.floor((min(ys) - y0) / res)), int(np.ceil((max(ys) - y0) / res))
        i0, j0, i1, j1 = max(i0, 0), max(j0, 0), min(i1, nx - 1), min(j1, ny - 1)
        if i1 < i0 or j1 < j0:
            continue
        det = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1])
        if abs(det) < 1e-12:
            continue                                             # a vertical face: its top edge is another face's
        X, Y = np.meshgrid(x0 + (np.arange(i0, i1 + 1) + 0.5) * res, y0 + (np.arange(j0, j1 + 1) + 0.5) * res, indexing="ij")
        l1 = ((b[1] - c[1]) * (X - c[0]) + (c[0] - b[0]) * (Y - c[1])) / det
        l2 = ((c[1] - a[1]) * (X - c[0]) + (a[0] - c[0]) * (Y - c[1])) / det
        l3 = 1 - l1 - l2
        inside = (l1 >= -1e-9) & (l2 >= -1e-9) & (l3 >= -1e-9)
        h = -(l1 * a[2] + l2 * b[2] + l3 * c[2])
        sub = out[i0:i1 + 1, j0:j1 + 1]
        np.maximum(sub, np.where(inside, h, -np.inf), out=sub)
    out[~np.isfinite(out)] = np.nan
    return out


def model_heights(model: CadModel, res: float, radius: float, yaw: float = 0.0,
                  offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """The model's elevation map on a square grid of half-width `radius` centred on the model (cells
    outside its footprint are seabed: height 0), turned by `yaw` and shifted by `offset` (m)."""
    n = 2 * int(np.ceil(radius / res)) + 1
    half = n * res / 2
    c, s = np.cos(yaw), np.sin(yaw)
    v = model.vertices @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + np.array([offset[0], offset[1], 0.0])
    h = top_surface(v, model.faces, res, -half, -half, n, n)
    return np.where(np.isnan(h), 0.0, np.maximum(h, 0.0))


def yaw_symmetry(model: CadModel, res: float = 0.05) -> float:
    """180 when the model's elevation map turned half way round matches itself within 5 % of its
    height RMS (a box, a frame), else 360 (Sec. III-C searches [0, 180) or [0, 360) accordingly)."""
    r = model.r_model
    a, b = model_heights(model, res, r), model_heights(model, res, r, np.pi)
    rms = np.sqrt(np.mean(a**2)) + 1e-9
    return 180.0 if np.sqrt(np.mean((a - b) ** 2)) < 0.05 * rms else 360.0


def session_catalogue(session, bundled: list[CadModel] | None = None) -> list[CadModel]:
    """The bundled structures plus the models the operator added to this session, largest first."""
    models = {m.name: m for m in (bundled if bundled is not None else load_catalogue())}
    for st in session.cad_models():
        if st.meta.get("added") and st.name not in models:
            models[st.name] = CadModel(st.name, st.vertices.astype(float), st.faces.astype(np.int64),
                                       st.meta.get("source", ""), float(st.meta.get("symmetry_deg", 360.0)), st.meta)
    return sorted(models.values(), key=lambda m: -m.r_model)


def add_to_session(session, path: str | Path, z_up: bool = False) -> CadModel:
    """Read a mesh file and keep it in the session's catalogue (undoable)."""
    from ..session.field_maps import AddCadModel
    m = read_mesh(path, z_up=z_up)
    session.commands.push(AddCadModel(m))
    return m
