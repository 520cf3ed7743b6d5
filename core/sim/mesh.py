"""Triangle meshes for simulated scenes (plain numpy, so the simulator needs no VTK)."""

from __future__ import annotations

from ..errors import InputError

from dataclasses import dataclass

import numpy as np


@dataclass
class Mesh:
    vertices: np.ndarray   # (V, 3) float64
    faces: np.ndarray      # (F, 3) int64

    def transformed(self, R: np.ndarray, t) -> "Mesh":
        return Mesh(self.vertices @ np.asarray(R).T + np.asarray(t, float), self.faces.copy())

    def triangles(self) -> np.ndarray:
        """(F, 3, 3) corner coordinates."""
        return self.vertices[self.faces]

    @staticmethod
    def merge(meshes: list["Mesh"]) -> "Mesh":
        vs, fs, off = [], [], 0
        for m in meshes:
            vs.append(m.vertices)
            fs.append(m.faces + off)
            off += len(m.vertices)
        return Mesh(np.concatenate(vs), np.concatenate(fs))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices.min(0), self.vertices.max(0)


def box(size, center=(0.0, 0.0, 0.0)) -> Mesh:
    """Axis-aligned box of size (sx, sy, sz) about center, outward-wound faces."""
    sx, sy, sz = np.asarray(size, float) / 2
    v = np.array([[x, y, z] for z in (-sz, sz) for y in (-sy, sy) for x in (-sx, sx)]) + np.asarray(center, float)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return Mesh(v, f)


def cylinder(radius: float, length: float, n: int = 10, axis: str = "x", center=(0.0, 0.0, 0.0)) -> Mesh:
    """Closed cylinder along an axis."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([np.zeros(n), radius * np.cos(a), radius * np.sin(a)], 1)
    v = np.concatenate([ring + [-length / 2, 0, 0], ring + [length / 2, 0, 0], [[-length / 2, 0, 0], [length / 2, 0, 0]]])
    f = []
    for i in range(n):
        j = (i + 1) % n
        f += [[i, j, n + j], [i, n + j, n + i], [2 * n, j, i], [2 * n + 1, n + i, n + j]]
    perm = {"x": [0, 1, 2], "y": [1, 0, 2], "z": [2, 1, 0]}[axis]
    return Mesh(v[:, perm] + np.asarray(center, float), np.array(f))


def segment_pipe(p0, p1, radius: float, n: int = 8) -> Mesh:
    """A cylinder from p0 to p1 (a pipe of a PVC target, a pipeline)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    L = float(np.linalg.norm(d))
    m = cylinder(radius, L, n, "x")
    x = d / L
    tmp = np.array([0, 0, 1.0]) if abs(x[2]) < 0.9 else np.array([0, 1.0, 0])
    y = np.cross(tmp, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    return m.transformed(np.stack([x, y, z], 1), (p0 + p1) / 2)


def ellipsoid(radii, n_lat: int = 8, n_lon: int = 12, center=(0.0, 0.0, 0.0), rng: np.random.Generator | None = None,
              roughness: float = 0.0) -> Mesh:
    """UV ellipsoid; roughness > 0 perturbs the radius (stones)."""
    lat = np.linspace(0, np.pi, n_lat + 1)[1:-1]
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    pts = [[0, 0, 1.0]]
    for la in lat:
        for lo in lon:
            pts.append([np.sin(la) * np.cos(lo), np.sin(la) * np.sin(lo), np.cos(la)])
    pts.append([0, 0, -1.0])
    v = np.array(pts)
    if roughness and rng is not None:
        v *= (1 + roughness * rng.standard_normal(len(v)))[:, None]
    v = v * np.asarray(radii, float) + np.asarray(center, float)
    f = []
    for j in range(n_lon):
        f.append([0, 1 + j, 1 + (j + 1) % n_lon])
    for i in range(n_lat - 2):
        for j in range(n_lon):
            a, b = 1 + i * n_lon + j, 1 + i * n_lon + (j + 1) % n_lon
            c, d = a + n_lon, b + n_lon
            f += [[a, c, d], [a, d, b]]
    last = len(v) - 1
    base = 1 + (n_lat - 2) * n_lon
    for j in range(n_lon):
        f.append([last, base + (j + 1) % n_lon, base + j])
    return Mesh(v, np.array(f))


def write_stl(mesh: Mesh, path, name: str = "sonardesk") -> None:
    """Binary STL (the format CAD tools exchange)."""
    tri = mesh.triangles().astype(np.float32)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    rec = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rec["n"], rec["v"] = n, tri
    with open(path, "wb") as f:
        f.write(name.encode()[:80].ljust(80, b"\0"))
        f.write(np.uint32(len(tri)).tobytes())
        f.write(rec.tobytes())


def read_stl(path) -> Mesh:
    """Binary STL -> Mesh (vertices deduplicated)."""
    data = open(path, "rb").read()
    if len(data) < 84:
        raise InputError(f"{path}: too short for a binary STL")
    n = int(np.frombuffer(data[80:84], "<u4")[0])
    if len(data) < 84 + 50 * n:
        raise InputError(f"{path}: truncated STL ({n} triangles announced)")
    rec = np.frombuffer(data[84:84 + 50 * n], dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    v = rec["v"].reshape(-1, 3).astype(np.float64)
    uniq, inv = np.unique(np.round(v, 6), axis=0, return_inverse=True)
    return Mesh(uniq, inv.reshape(-1, 3))
