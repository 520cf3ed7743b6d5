"""Simulated worlds: a seabed height field plus triangle-mesh objects, in local NED.

Objects carry what the acoustics need (reflectivity, whether their faces are smooth enough
to reflect specularly) and what ground truth needs (class, feature points: corners and ends
an operator would click).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..sonar.rotation import rpy_to_matrix
from .mesh import Mesh

Motion = Callable[[float], tuple[np.ndarray, float]]   # t (s) -> (position offset, yaw offset)


@dataclass
class SceneObject:
    name: str
    class_name: str
    mesh: Mesh                      # in the object frame
    position: tuple[float, float, float]
    yaw: float = 0.0
    reflectivity: float = 1.0
    specular: bool = False          # smooth flat faces: returns only near normal incidence and at corners
    features: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # object-frame points
    motion: Motion | None = None    # fish, swimmer
    is_target: bool = True          # counts for the informative rule

    def pose_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        p = np.asarray(self.position, float)
        yaw = self.yaw
        if self.motion is not None:
            dp, dyaw = self.motion(t)
            p = p + dp
            yaw = yaw + dyaw
        return rpy_to_matrix(0.0, 0.0, yaw), p

    def world_mesh(self, t: float) -> Mesh:
        R, p = self.pose_at(t)
        return self.mesh.transformed(R, p)

    def world_features(self, t: float) -> np.ndarray:
        R, p = self.pose_at(t)
        return self.features @ R.T + p if len(self.features) else np.zeros((0, 3))


@dataclass
class Seabed:
    """Depth z(x, y) (positive down) on a regular grid, bilinear; reflectivity varies with texture."""

    x0: float
    y0: float
    cell: float
    depth: np.ndarray               # (nx, ny)
    reflectivity: np.ndarray        # (nx, ny) in ~[0.2, 1.5]
    roughness: float = 1.0          # scales Lambertian backscatter (smooth pool floor < rough bay mud)

    @classmethod
    def flat(cls, depth: float, extent=(-50.0, 50.0, -50.0, 50.0), cell: float = 1.0, reflectivity: float = 0.5,
             roughness: float = 1.0) -> "Seabed":
        nx = int((extent[1] - extent[0]) / cell) + 1
        ny = int((extent[3] - extent[2]) / cell) + 1
        return cls(extent[0], extent[2], cell, np.full((nx, ny), depth), np.full((nx, ny), reflectivity), roughness)

    @classmethod
    def rough(cls, depth: float, rng: np.random.Generator, extent=(-50.0, 50.0, -50.0, 50.0), cell: float = 0.5,
              relief: float = 0.3, reflectivity: float = 0.6, patchiness: float = 0.5) -> "Seabed":
        """Smooth random relief and reflectivity patches (sand ripples, mud, gravel)."""
        from scipy.ndimage import gaussian_filter
        nx = int((extent[1] - extent[0]) / cell) + 1
        ny = int((extent[3] - extent[2]) / cell) + 1
        h = gaussian_filter(rng.standard_normal((nx, ny)), 6.0 / cell)
        h = h / (np.abs(h).max() + 1e-9) * relief
        refl = gaussian_filter(rng.standard_normal((nx, ny)), 2.0 / cell)
        refl = reflectivity * np.exp(patchiness * refl / (refl.std() + 1e-9))
        return cls(extent[0], extent[2], cell, depth + h, refl)

    def with_texture(self, rng: np.random.Generator, std: float = 0.02, scale: float = 0.8) -> "Seabed":
        """Small-scale relief (sand waves, scour, debris: `std` m at `scale` m) on top of the large-scale
        shape: what lets overlapping swaths be registered in North/East, as on a real bed."""
        from scipy.ndimage import gaussian_filter
        t = gaussian_filter(rng.standard_normal(self.depth.shape), scale / self.cell)
        return Seabed(self.x0, self.y0, self.cell, self.depth + t / (t.std() + 1e-12) * std, self.reflectivity,
                      self.roughness)

    def _lookup(self, grid: np.ndarray, x, y) -> np.ndarray:
        fx = np.clip((np.asarray(x) - self.x0) / self.cell, 0, grid.shape[0] - 1.001)
        fy = np.clip((np.asarray(y) - self.y0) / self.cell, 0, grid.shape[1] - 1.001)
        i, j = fx.astype(np.int64), fy.astype(np.int64)
        a, b = fx - i, fy - j
        return ((1 - a) * (1 - b) * grid[i, j] + a * (1 - b) * grid[i + 1, j]
                + (1 - a) * b * grid[i, j + 1] + a * b * grid[i + 1, j + 1])

    def height(self, x, y) -> np.ndarray:
        return self._lookup(self.depth, x, y)

    def albedo(self, x, y) -> np.ndarray:
        return self._lookup(self.reflectivity, x, y)

    def normal(self, x, y) -> np.ndarray:
        """Unit normal pointing up (towards -z) at (x, y)."""
        e = self.cell * 0.5
        dzdx = (self.height(x + e, y) - self.height(x - e, y)) / (2 * e)
        dzdy = (self.height(x, y + e) - self.height(x, y - e)) / (2 * e)
        n = np.stack([dzdx, dzdy, -np.ones_like(dzdx)], -1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def add_mound(self, x: float, y: float, radius: float, height: float) -> None:
        gx = self.x0 + self.cell * np.arange(self.depth.shape[0])
        gy = self.y0 + self.cell * np.arange(self.depth.shape[1])
        X, Y = np.meshgrid(gx, gy, indexing="ij")
        self.depth -= height * np.exp(-((X - x) ** 2 + (Y - y) ** 2) / (2 * radius**2))

    def grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        gx = self.x0 + self.cell * np.arange(self.depth.shape[0])
        gy = self.y0 + self.cell * np.arange(self.depth.shape[1])
        return gx, gy, self.depth


@dataclass
class Scene:
    seabed: Seabed
    objects: list[SceneObject] = field(default_factory=list)
    surface_z: float = 0.0          # the water surface (multipath mirror)
    volume_scatter: float = 0.0     # water-column particles per frame (suspended sediment, bubbles)
    name: str = "scene"

    def targets(self) -> list[SceneObject]:
        return [o for o in self.objects if o.is_target]
