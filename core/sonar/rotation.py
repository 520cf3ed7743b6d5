"""Roll/pitch/yaw rotations in the aerospace ZYX convention used by NED navigation."""

from __future__ import annotations

import numpy as np


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) @ Ry(pitch) @ Rx(roll): body -> parent frame."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def rpy_to_matrices(rpy: np.ndarray) -> np.ndarray:
    """Vectorised rpy_to_matrix for an (N, 3) array; returns (N, 3, 3)."""
    rpy = np.atleast_2d(np.asarray(rpy, dtype=np.float64))
    r, p, y = rpy[:, 0], rpy[:, 1], rpy[:, 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    R = np.empty((len(rpy), 3, 3))
    R[:, 0, 0] = cy * cp
    R[:, 0, 1] = cy * sp * sr - sy * cr
    R[:, 0, 2] = cy * sp * cr + sy * sr
    R[:, 1, 0] = sy * cp
    R[:, 1, 1] = sy * sp * sr + cy * cr
    R[:, 1, 2] = sy * sp * cr - cy * sr
    R[:, 2, 0] = -sp
    R[:, 2, 1] = cp * sr
    R[:, 2, 2] = cp * cr
    return R


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Inverse of rpy_to_matrix (pitch in [-pi/2, pi/2])."""
    pitch = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def rpy_to_quaternions(rpy: np.ndarray) -> np.ndarray:
    """(N, 3) roll/pitch/yaw -> (N, 4) unit quaternions (w, x, y, z) of Rz(yaw) Ry(pitch) Rx(roll)."""
    h = 0.5 * np.atleast_2d(np.asarray(rpy, np.float64))
    cr, sr, cp, sp, cy, sy = np.cos(h[:, 0]), np.sin(h[:, 0]), np.cos(h[:, 1]), np.sin(h[:, 1]), np.cos(h[:, 2]), np.sin(h[:, 2])
    return np.stack([cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
                     cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr], axis=-1)


def quaternions_to_rpy(q: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (w, x, y, z) -> (N, 3) roll/pitch/yaw (pitch in [-pi/2, pi/2])."""
    w, x, y, z = np.atleast_2d(q).T
    return np.stack([np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                     np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0)),
                     np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))], axis=-1)


def slerp_rpy(rpy0: np.ndarray, rpy1: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """Attitudes a fraction `frac` of the shortest rotation from rpy0 to rpy1 (rows pair up): what
    scipy's Slerp gives between two samples, without building its objects (a live HUD asks per ping)."""
    q0, q1 = rpy_to_quaternions(rpy0), rpy_to_quaternions(rpy1)
    d = np.sum(q0 * q1, axis=-1)
    q1 = np.where(d[:, None] < 0, -q1, q1)            # the short way round
    d = np.abs(d)
    f = np.asarray(frac, np.float64)[:, None]
    ang = np.arccos(np.clip(d, -1.0, 1.0))[:, None]
    s = np.sin(ang)
    small = s < 1e-9
    w0 = np.where(small, 1 - f, np.sin((1 - f) * ang) / np.where(small, 1, s))
    w1 = np.where(small, f, np.sin(f * ang) / np.where(small, 1, s))
    q = w0 * q0 + w1 * q1
    return quaternions_to_rpy(q / np.linalg.norm(q, axis=-1, keepdims=True))
