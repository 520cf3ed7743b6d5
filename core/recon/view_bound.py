"""How well a set of sonar views can triangulate their landmarks, whatever the solver does: the
Cramer-Rao bound of the (r, theta) clicks (Sec. III-B's measurement model) at the true points and poses.

For one landmark seen from views T_k, each click contributes the Fisher information J^T W J, where J is
the Jacobian of (r, theta) in the sonar frame with respect to the world point and W the inverse click
covariance (range sigma_r, bearing sigma_r / r: a click's error is in pixels of the range-resolution
display). The bound of the landmark is trace(F^-1), in m^2; summed over landmarks it is what the SSE
(cm^2) cannot beat on average. One view leaves F singular along the elevation arc: with `aperture` given,
the elevation is a priori uniform over the vertical aperture of the first view (variance (r a)^2 / 12),
so any set of views has a finite bound and the gain of one more view can be compared.

The paper's Sec. VI calls for "a formal treatment of image diversity"; this is the measure the
benchmarks judge view choice by (bench_recon_error_sources.py, bench_view_choice_bound.py).
"""

from __future__ import annotations

import numpy as np

# seen[frame] = {feature key: (r, theta, phi)} of that frame's clicked (true) features
Seen = dict[int, dict[object, tuple[float, float, float]]]


def click_information(T: np.ndarray, p_world: np.ndarray, sigma_r: float, pose_cov: np.ndarray | None = None) -> np.ndarray:
    """(3, 3) Fisher information about a world point of one (r, theta) click from sonar pose T (sonar -> world).
    pose_cov: the view's own pose uncertainty (6 x 6, Pose3's tangent order: rotation, then translation in
    the sonar frame), carried into the click as more noise: a view the navigation has drifted from is
    worth less."""
    R, t = T[:3, :3], T[:3, 3]
    p = R.T @ (np.asarray(p_world, float) - t)
    rn, rho2 = float(np.linalg.norm(p)), float(p[0] ** 2 + p[1] ** 2)
    Js = np.vstack([p / rn, [-p[1] / rho2, p[0] / rho2, 0.0]])          # d(r, theta) / d(sonar point)
    C = np.diag([sigma_r ** 2, (sigma_r / rn) ** 2])
    if pose_cov is not None:      # T exp(w, v) moves the sonar point by p x w - v
        skew = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
        H = Js @ np.hstack([skew, -np.eye(3)])
        C = C + H @ pose_cov @ H.T
    J = Js @ R.T
    return J.T @ np.linalg.solve(C, J)


def _point_and_elevation_axis(T: np.ndarray, r: float, theta: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """The world point at (r, theta, phi) in view T, and the unit direction in which phi moves it."""
    u = np.array([np.cos(phi) * np.cos(theta), np.cos(phi) * np.sin(theta), np.sin(phi)])
    e = np.array([-np.sin(phi) * np.cos(theta), -np.sin(phi) * np.sin(theta), np.cos(phi)])
    return T[:3, :3] @ (r * u) + T[:3, 3], T[:3, :3] @ e


def views_bound_cm2(poses: dict[int, np.ndarray], seen: Seen, frames: list[int], sigma_r: float,
                    aperture: float | None = None) -> float:
    """Sum over the landmarks the frames see of trace(F^-1), in cm^2 (inf where F is singular: a
    landmark seen once, without `aperture`). The point is placed from its first view's (r, theta, phi)."""
    frames = list(frames)
    total = 0.0
    for q in set().union(*[seen[f].keys() for f in frames]):
        views = [f for f in frames if q in seen[f]]
        r, th, ph = seen[views[0]][q]
        pw, axis = _point_and_elevation_axis(poses[views[0]], r, th, ph)
        F = np.zeros((3, 3)) if aperture is None else np.outer(axis, axis) / ((r * aperture) ** 2 / 12.0)
        for f in views:
            F += click_information(poses[f], pw, sigma_r)
        total += float(np.trace(np.linalg.inv(F))) if np.linalg.cond(F) < 1e12 else np.inf
    return total * 1e4
