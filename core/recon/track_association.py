"""Association of a frame's clicks with the features clicked a moment before: a click's own track.

JCBB against the landmarks (association.py) predicts a click from the landmark's estimate and its
marginal covariance. With a few views far apart that is all there is. Over a long run of frames close
in time (every informative frame: 20 Hz) it is the weak link: a landmark seen from nearby views is still
an arc, its marginal is linearised at one point of it, and the corners of a cinder block are a beam or
two apart, so a gate wide enough for the arc takes in the neighbouring corner too (on bay-cinder, seed
51, every informative frame: 82 % of clicks on the right landmark, two of them holding two corners each).

A click made 50 ms earlier predicts far better. Its point lies somewhere on its elevation arc; moved
into the new sonar pose by the navigation's relative motion, the arc shrinks to a short curve in
(r, theta), so the prediction is the previous click itself, moved, with
- the click noise of both frames (2R),
- the spread of the arc's projection over the elevation it may have (the landmark's elevation in that
  view where the estimate knows it, else uniform over the aperture),
- and the pose errors, each shared by the pairs it moves together, so JCBB's joint test still sees a
  common shift as one: the new frame's white error (nav_jitter.py) and the drift since the latest
  earlier view, shared by all; each earlier view's own white error (and its drift to the latest),
  shared by the landmarks predicted from that view.
Each landmark is predicted from its latest click within `ReconParams.track_gap_s`; the clicks left are
then paired by JCBB against the landmarks' estimates (pipeline.associate).
"""

from __future__ import annotations

import numpy as np

from .association import Prediction
from .graph import Click, ReconParams, drift_growth, ray_point, white_tangent
from .sonar_factor import skew


def _z(q: np.ndarray) -> np.ndarray:
    return np.array([np.linalg.norm(q), np.arctan2(q[1], q[0])])


def _J(q: np.ndarray) -> np.ndarray:
    x, y, _ = q
    r = max(float(np.linalg.norm(q)), 1e-12)
    rho2 = max(x * x + y * y, 1e-18)
    return np.vstack([q / r, [-y / rho2, x / rho2, 0.0]])


def relative_pose_cov(Tg: np.ndarray, cov_g, cov_f, params: ReconParams) -> np.ndarray:
    """The pose error one side of a pair of frames brings: the drift between them and one frame's white
    error (white_tangent holds two)."""
    C = white_tangent(Tg, params) / 2 + np.diag([params.odom_sigma_rpy ** 2] * 3 + [params.odom_sigma_xyz ** 2] * 3) * 1e-2
    if cov_g is not None and cov_f is not None:
        C = C + drift_growth(Tg, cov_g, cov_f)
    return C


def track_predictions(Tf: np.ndarray, last: dict[int, tuple[Click, np.ndarray]], params: ReconParams,
                      elevation: dict[int, tuple[float, float]]) -> list[Prediction]:
    """Predicted (r, theta) in the pose Tf of each landmark from its latest click (click, pose of its frame).
    elevation: landmark -> (phi, sigma_phi) in that click's view where the estimate knows it."""
    R = np.diag([params.sigma_r ** 2, params.sigma_theta ** 2])
    half = params.aperture_v / 2
    out = []
    for lid, (c, Tg) in last.items():
        phi, s_phi = elevation.get(lid, (0.0, params.aperture_v / np.sqrt(12)))
        phi = float(np.clip(phi, -half, half))
        w = ray_point(Tg, c.r, c.theta, phi)
        q = Tf[:3, :3].T @ (w - Tf[:3, 3])
        d = 1e-4
        qa = Tf[:3, :3].T @ (ray_point(Tg, c.r, c.theta, phi + d) - Tf[:3, 3])
        qb = Tf[:3, :3].T @ (ray_point(Tg, c.r, c.theta, phi - d) - Tf[:3, 3])
        dz = _z(qa) - _z(qb)
        dz[1] = (dz[1] + np.pi) % (2 * np.pi) - np.pi
        Jphi = dz / (2 * d)
        J = _J(q)
        own = 2 * R + np.outer(Jphi, Jphi) * s_phi ** 2
        Hb = np.hstack([J @ skew(q), -J])
        ps = Tg[:3, :3].T @ (w - Tg[:3, 3])                    # the point in the earlier view
        Hg = J @ Tf[:3, :3].T @ np.hstack([-Tg[:3, :3] @ skew(ps), Tg[:3, :3]])
        out.append(Prediction(lid, _z(q), own, J @ Tf[:3, :3].T, Hb, own, group=c.frame, Hg=Hg))
    return out


def elevation_in_view(Tg: np.ndarray, point: np.ndarray, cov: np.ndarray, params: ReconParams) -> tuple[float, float]:
    """The landmark's elevation in the view Tg and its sigma (from the marginal, at most the aperture's)."""
    q = Tg[:3, :3].T @ (point - Tg[:3, 3])
    r = max(float(np.linalg.norm(q)), 1e-9)
    phi = float(np.arcsin(np.clip(q[2] / r, -1, 1)))
    rho = np.hypot(q[0], q[1])
    e = np.array([-q[0] * q[2] / (r * max(rho, 1e-9)), -q[1] * q[2] / (r * max(rho, 1e-9)), rho / r])   # d q / d phi / r
    C = Tg[:3, :3].T @ cov @ Tg[:3, :3]
    s = float(np.sqrt(max(e @ C @ e, 0.0))) / r
    return phi, min(s, params.aperture_v / np.sqrt(12))
