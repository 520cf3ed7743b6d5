"""The imaging sonar's measurement model as GTSAM factors (active-labelling paper, Sec. III-B; Huang and
Kaess's acoustic structure from motion, its reference [4]).

A landmark l (world, NED) seen from the sonar pose b (Pose3, sonar frame -> world) is at
p = R^T (l - t) in the sonar frame; the sonar measures only

    r = |p|,   theta = atan2(p_y, p_x)                     (elevation phi = atan2(p_z, |p_xy|) is lost)

Jacobians are analytic. GTSAM perturbs a Pose3 on the right, b' = b * Exp([w; v]) (rotation first),
so dp/dw = [p]_x, dp/dv = -I, and dp/dl = R^T. The elevation is free within the vertical aperture:
a one-sided (hinge) factor pushes |phi| back inside +-aperture/2 when a solution leaves it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import gtsam
import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def sonar_point(pose: gtsam.Pose3, point: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """p in the sonar frame, dp/dpose (3x6), dp/dpoint (3x3)."""
    R = pose.rotation().matrix()
    p = R.T @ (np.asarray(point, float) - pose.translation())
    return p, np.hstack([skew(p), -np.eye(3)]), R.T


def range_bearing(pose: gtsam.Pose3, point: np.ndarray):
    """(r, theta), d(r, theta)/dpose (2x6), d(r, theta)/dpoint (2x3)."""
    p, Hb, Hl = sonar_point(pose, point)
    x, y, _ = p
    r = float(np.linalg.norm(p))
    rho2 = max(x * x + y * y, 1e-18)
    J = np.vstack([p / max(r, 1e-12), [-y / rho2, x / rho2, 0.0]])
    return np.array([r, np.arctan2(y, x)]), J @ Hb, J @ Hl


def elevation(pose: gtsam.Pose3, point: np.ndarray):
    """phi, dphi/dpose (1x6), dphi/dpoint (1x3)."""
    p, Hb, Hl = sonar_point(pose, point)
    x, y, z = p
    rho = max(np.hypot(x, y), 1e-12)
    n2 = rho * rho + z * z
    J = np.array([[-x * z / (rho * n2), -y * z / (rho * n2), rho / n2]])
    return float(np.arctan2(z, rho)), J @ Hb, J @ Hl


def wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _rb_error(measured: np.ndarray, this: gtsam.CustomFactor, values: gtsam.Values, H) -> np.ndarray:
    """range_bearing, inlined: this runs hundreds of times per solve (the Python callback is the cost)."""
    k = this.keys()
    T = values.atPose3(k[0]).matrix()
    R = T[:3, :3]
    p = (values.atPoint3(k[1]) - T[:3, 3]) @ R
    x, y, z = p
    rho2 = x * x + y * y
    r = np.sqrt(rho2 + z * z)
    if H is not None:
        J = np.array([[x / r, y / r, z / r], [-y / rho2, x / rho2, 0.0]])
        Hb = np.empty((2, 6))
        Hb[:, :3] = J @ skew(p)
        Hb[:, 3:] = -J
        H[0], H[1] = Hb, J @ R.T
    return np.array([r - measured[0], (np.arctan2(y, x) - measured[1] + np.pi) % (2 * np.pi) - np.pi])


def _aperture_error(half: float, this: gtsam.CustomFactor, values: gtsam.Values, H) -> np.ndarray:
    pose = values.atPose3(this.keys()[0])
    point = values.atPoint3(this.keys()[1])
    phi, Hb, Hl = elevation(pose, point)
    over = abs(phi) - half
    s = np.sign(phi) if over > 0 else 0.0
    if H is not None:
        H[0], H[1] = s * Hb, s * Hl
    return np.array([max(over, 0.0)])


@dataclass(frozen=True)
class SonarNoise:
    """Measurement noise of a click: sigma_r (m) and sigma_theta (rad)."""

    sigma_r: float
    sigma_theta: float

    def model(self):
        return gtsam.noiseModel.Diagonal.Sigmas(np.array([self.sigma_r, self.sigma_theta]))


def range_bearing_factor(pose_key: int, point_key: int, r: float, theta: float, noise: SonarNoise) -> gtsam.CustomFactor:
    return gtsam.CustomFactor(noise.model(), [pose_key, point_key], partial(_rb_error, np.array([r, theta])))


def aperture_factor(pose_key: int, point_key: int, aperture_v: float, sigma: float = np.radians(0.5)) -> gtsam.CustomFactor:
    """Zero while the landmark is inside the vertical beam; grows as it leaves it."""
    return gtsam.CustomFactor(gtsam.noiseModel.Isotropic.Sigma(1, sigma), [pose_key, point_key],
                              partial(_aperture_error, aperture_v / 2))
