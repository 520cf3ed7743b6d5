"""The pilot's measurements on a ping, in the sonar's imaging plane (elevation unknown, phi = 0):
distance and bearing between two points, a polygon's area, an object's height from its shadow.

Height from a shadow (similar triangles, flat seabed): with the sonar at altitude `a` above the seabed,
a shadow that starts at slant range r1 (the object's far edge) and ends at r2 casts from an object of
height h = a * (r2 - r1) / r2 (ground ranges; for a small grazing angle the slant ranges serve)."""

from __future__ import annotations

import math

import numpy as np

from .geometry import polar_to_sonar


def plane_xy(r, theta) -> np.ndarray:
    """(r, theta) -> (..., 2) forward/starboard metres in the imaging plane."""
    return polar_to_sonar(r, theta, 0.0)[..., :2]


def distance_bearing(p: tuple[float, float], q: tuple[float, float]) -> tuple[float, float]:
    """Distance (m) from p to q, and the bearing of q seen from p relative to the sonar's boresight
    (radians, positive to starboard), both given as (r, theta)."""
    a, b = plane_xy(*p), plane_xy(*q)
    d = b - a
    return float(np.hypot(*d)), float(math.atan2(d[1], d[0]))


def polygon_area(points: list[tuple[float, float]]) -> float:
    """Area (m^2) of the polygon through (r, theta) vertices (shoelace formula in the imaging plane)."""
    if len(points) < 3:
        return 0.0
    xy = plane_xy(np.array([p[0] for p in points]), np.array([p[1] for p in points]))
    x, y = xy[:, 0], xy[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2)


def height_from_shadow(shadow_start_r: float, shadow_end_r: float, altitude: float) -> float:
    """Object height (m) from its acoustic shadow along one beam and the sonar's altitude above the bed."""
    if altitude <= 0 or shadow_end_r <= 0:
        raise ValueError("altitude and shadow range must be positive")
    if shadow_end_r <= shadow_start_r:
        raise ValueError("the shadow must end farther than it starts")
    ground = lambda r: math.sqrt(max(r * r - altitude * altitude, 0.0))   # noqa: E731
    g1, g2 = ground(shadow_start_r), ground(shadow_end_r)
    if g2 <= 0:
        raise ValueError("the shadow ends inside the altitude: no ground range")
    return altitude * (g2 - g1) / g2
