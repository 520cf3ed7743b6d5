"""First-hit ray casting against triangle meshes (Moller-Trumbore), culled by bounding spheres."""

from __future__ import annotations

import numpy as np


class MeshIndex:
    """Triangles of the scene objects, grouped per object with a bounding sphere for culling."""

    def __init__(self, tris: list[np.ndarray]):
        self.tris = tris                                     # per object (F, 3, 3)
        self.centers = np.array([t.reshape(-1, 3).mean(0) for t in tris]) if tris else np.zeros((0, 3))
        self.radii = np.array([np.linalg.norm(t.reshape(-1, 3) - c, axis=1).max()
                               for t, c in zip(tris, self.centers)]) if tris else np.zeros(0)
        self._edges = [(t[:, 0], t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]) for t in tris]
        self._normals = []
        for _, e1, e2 in self._edges:
            n = np.cross(e1, e2)
            self._normals.append(n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12))

    def first_hit(self, origin: np.ndarray, dirs: np.ndarray, t_max: float = np.inf):
        """For rays from one origin along unit dirs (N, 3): distance, object index (-1 none), unit normal."""
        n = len(dirs)
        t_best = np.full(n, np.inf)
        obj = np.full(n, -1, dtype=np.int64)
        normal = np.zeros((n, 3))
        if n == 0 or not self.tris:
            return t_best, obj, normal
        oc = self.centers - origin                           # (O, 3)
        proj = dirs @ oc.T                                   # (N, O)
        d2 = (oc**2).sum(1)[None, :] - proj**2
        cand = (d2 <= self.radii[None, :] ** 2) & (proj + self.radii[None, :] > 0) & (proj - self.radii[None, :] < t_max)
        for k in np.flatnonzero(cand.any(0)):
            rays = np.flatnonzero(cand[:, k])
            v0, e1, e2 = self._edges[k]
            D = dirs[rays]                                   # (R, 3)
            for s in range(0, len(rays), 4096):
                rr = rays[s:s + 4096]
                Dc = D[s:s + 4096]
                p = np.cross(Dc[:, None, :], e2[None, :, :])  # (R, F, 3)
                det = (e1[None] * p).sum(-1)
                ok = np.abs(det) > 1e-12
                inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
                tv = origin - v0                              # (F, 3)
                u = (tv[None] * p).sum(-1) * inv
                q = np.cross(tv, e1)                          # (F, 3)
                v = (Dc @ q.T) * inv
                t = (q * e2).sum(-1)[None, :] * inv
                hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
                t = np.where(hit, t, np.inf)
                j = t.argmin(1)
                tj = t[np.arange(len(rr)), j]
                better = tj < t_best[rr]
                idx = rr[better]
                t_best[idx] = tj[better]
                obj[idx] = k
                normal[idx] = self._normals[k][j[better]]
        return t_best, obj, normal
