"""Synthetic view sets for tests and benchmarks: landmarks seen by a sonar that circles them, looking at
them while changing height (a well-conditioned acoustic SfM problem), with click noise."""

from __future__ import annotations

import numpy as np

from ..sonar.rotation import rpy_to_matrix
from .graph import Click, pose3
from .sonar_factor import range_bearing

TARGET = np.array([[8, -0.5, 3], [8, 0.5, 3], [8.5, 0, 3.2], [7.5, 0, 2.8], [8, 0.3, 3.4], [8.2, -0.3, 2.9]], float)


def look_at(pos: np.ndarray, target: np.ndarray) -> np.ndarray:
    d = target - pos
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(0.0, -np.arctan2(d[2], np.hypot(d[0], d[1])), np.arctan2(d[1], d[0]))
    T[:3, 3] = pos
    return T


def orbit(points: np.ndarray = TARGET, n: int = 5, noise_r: float = 0.02, noise_theta: float = np.radians(0.2),
          seed: int = 0, radius: float = 8.0, arc: float = 1.0):
    """(poses {frame: 4x4}, clicks with truth ids, points) for n views over `arc` radians around the points."""
    rng = np.random.default_rng(seed)
    c = points.mean(0)
    poses = {}
    for k in range(n):
        ang = -arc / 2 + arc * k / max(n - 1, 1)
        pos = c + np.array([-radius * np.cos(ang), -radius * np.sin(ang), -3.0 + 2.0 * k / max(n - 1, 1)])
        poses[k * 10] = look_at(pos, c)
    clicks = []
    for f, T in poses.items():
        for j, p in enumerate(points):
            z, _, _ = range_bearing(pose3(T), p)
            clicks.append(Click(f, z[0] + rng.normal(0, noise_r), z[1] + rng.normal(0, noise_theta), landmark=j, truth=j))
    return poses, clicks, points
