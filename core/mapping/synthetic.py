"""Small synthetic fields for tests and quick checks: CAD models laid on a gently rolling seabed, seen
from straight above as a dense point set (what a perfect multibeam survey would give), plus noise."""

from __future__ import annotations

import numpy as np

from .catalogue import CadModel, top_surface


def pose_matrix(x: float, y: float, z: float, yaw: float, roll: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    from ..sonar.rotation import rpy_to_matrix
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(roll, pitch, yaw)
    T[:3, 3] = (x, y, z)
    return T


def seabed_depth(x, y, depth: float = 15.0, relief: float = 0.15) -> np.ndarray:
    return depth + relief * (np.sin(0.35 * np.asarray(x)) * np.cos(0.27 * np.asarray(y)) + 0.4 * np.sin(0.9 * np.asarray(x) + 0.3))


def synthetic_field(placements: list[tuple[CadModel, float, float, float]], extent=(0.0, 16.0, 0.0, 12.0),
                    spacing: float = 0.04, noise: float = 0.01, seed: int = 0, depth: float = 15.0,
                    relief: float = 0.15) -> tuple[np.ndarray, list[np.ndarray]]:
    """(points (N, 3) NED, true pose matrix per placement). Each model sits on the seabed at its centre."""
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = extent
    nx, ny = int(round((x1 - x0) / spacing)), int(round((y1 - y0) / spacing))
    xs, ys = x0 + (np.arange(nx) + 0.5) * spacing, y0 + (np.arange(ny) + 0.5) * spacing
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    Z = seabed_depth(X, Y, depth, relief)
    poses = []
    for model, x, y, yaw in placements:
        T = pose_matrix(x, y, float(seabed_depth(x, y, depth, relief)), yaw)
        poses.append(T)
        h = top_surface(model.transformed(T), model.faces, spacing, x0, y0, nx, ny)   # heights = -z
        top = np.isfinite(h) & (-h < Z)
        Z = np.where(top, -h, Z)
    pts = np.stack([X.ravel() + rng.uniform(-spacing / 2, spacing / 2, X.size) * 0,
                    Y.ravel(), Z.ravel() + rng.normal(0, noise, X.size)], 1)
    return pts, poses
