"""Which landmark each click is: joint compatibility branch and bound (JCBB; Neira and Tardos), as Huang
and Kaess [13] use it for acoustic structure from motion. Operators click features without naming them.

For a new frame, every click k is paired with an existing landmark j or declared new. A hypothesis is
kept only if it is jointly compatible: the stacked innovation nu = z - h(b, l) of all its pairs, with
covariance S = H_l Sigma_l H_l^T + R + H_b Sigma_b H_b^T (landmarks block-diagonal; the new pose's
uncertainty Sigma_b is shared by every pair, which is what makes the test joint), satisfies nu^T S^-1 nu <= chi2(0.99, 2 x pairs). The search takes clicks in turn
and keeps the hypothesis with most pairs, then the smallest joint distance; a branch is cut when even
pairing every remaining click could not beat the best. Each landmark takes at most one click a frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from functools import lru_cache

from scipy.stats import chi2

from .sonar_factor import skew


@lru_cache(maxsize=256)
def gate(confidence: float, dof: int) -> float:
    """chi2 quantile (scipy's ppf costs tens of microseconds: the search asks it thousands of times)."""
    return float(chi2.ppf(confidence, dof))


@dataclass
class Prediction:
    landmark: int
    z: np.ndarray            # predicted (r, theta)
    S: np.ndarray            # 2x2 innovation covariance (landmark + pose uncertainty + click noise)
    H: np.ndarray            # 2x3 Jacobian w.r.t. the landmark
    Hb: np.ndarray           # 2x6 Jacobian w.r.t. the pose
    S_own: np.ndarray        # 2x2 without the pose term (landmark + click noise)
    group: int | None = None  # predictions sharing an error of their own (made from one earlier view) ...
    Hg: np.ndarray | None = None  # ... 2x6 Jacobian w.r.t. that view's pose (track_association.py)


def predict(T: np.ndarray, landmarks: dict[int, np.ndarray], covs: dict[int, np.ndarray], R: np.ndarray,
            pose_cov: np.ndarray | None = None) -> list[Prediction]:
    """Predicted (r, theta) of each landmark from the sonar pose T, with its innovation covariance
    (the range-bearing model of sonar_factor, evaluated for all landmarks at once)."""
    ids = list(landmarks)
    if not ids:
        return []
    Rw, t = T[:3, :3], T[:3, 3]
    p = (np.array([landmarks[j] for j in ids]) - t) @ Rw               # (m, 3) in the sonar frame
    x, y, z = p.T
    rho2 = np.maximum(x * x + y * y, 1e-18)
    r = np.sqrt(rho2 + z * z)
    J = np.zeros((len(ids), 2, 3))
    J[:, 0] = p / r[:, None]
    J[:, 1, 0], J[:, 1, 1] = -y / rho2, x / rho2
    Hl = J @ Rw.T
    C = np.array([covs[j] for j in ids])
    own = Hl @ C @ np.transpose(Hl, (0, 2, 1)) + R
    out = []
    for k, j in enumerate(ids):
        Hb = np.hstack([J[k] @ skew(p[k]), -J[k]])
        S = own[k] + (Hb @ pose_cov @ Hb.T if pose_cov is not None else 0.0)
        out.append(Prediction(j, np.array([r[k], np.arctan2(y[k], x[k])]), S, Hl[k], Hb, own[k]))
    return out


def _innov(z: np.ndarray, p: Prediction) -> np.ndarray:
    d = z - p.z
    d[1] = (d[1] + np.pi) % (2 * np.pi) - np.pi
    return d


def jcbb(clicks: np.ndarray, preds: list[Prediction], confidence: float = 0.99, max_nodes: int = 20000,
         pose_cov: np.ndarray | None = None, group_cov: dict[int, np.ndarray] | None = None,
         fixed: tuple[np.ndarray, list[Prediction]] | None = None) -> tuple[list[int | None], float]:
    """clicks: (K, 2) of (r, theta). Returns the landmark of each click (None: new) and the joint distance.
    group_cov: the covariance (6x6) of each prediction group's own pose error, shared within the group.
    fixed: (clicks, predictions) already paired in this frame (by the track stage); every test is then
    conditional on them: the distance a hypothesis adds to theirs, so the pose error they show (a shift
    common to the frame) is not counted against the new pairs again."""
    K = len(clicks)
    Pb = np.zeros((6, 6)) if pose_cov is None else pose_cov
    group_cov = group_cov or {}
    base = [] if fixed is None else list(zip(fixed[0], fixed[1]))

    def d2_of(pairs: list) -> float:
        """nu^T S^-1 nu over (click, prediction) pairs, S with the shared pose terms between pairs."""
        if not pairs:
            return 0.0
        nu = np.concatenate([_innov(z, p) for z, p in pairs])
        Hb = np.vstack([p.Hb for _, p in pairs])
        S = Hb @ Pb @ Hb.T
        for n, (_, p) in enumerate(pairs):
            S[2 * n:2 * n + 2, 2 * n:2 * n + 2] += p.S_own
        for g, C in group_cov.items():
            G = np.vstack([p.Hg if p.group == g else np.zeros((2, 6)) for _, p in pairs])
            if G.any():
                S += G @ C @ G.T
        return float(nu @ np.linalg.solve(S, nu))

    d2_base = d2_of(base)
    # individual compatibility first: candidate landmarks per click
    cand: list[list[tuple[int, float]]] = []
    for k in range(K):
        c = []
        for i, p in enumerate(preds):
            if base:
                m = d2_of(base + [(clicks[k], p)]) - d2_base
            else:
                d = _innov(clicks[k], p)
                m = float(d @ np.linalg.solve(p.S, d))
            if m <= gate(confidence, 2):
                c.append((i, m))
        cand.append(sorted(c, key=lambda t: t[1]))
    best = {"pairs": 0, "d2": np.inf, "h": [None] * K}
    nodes = [0]

    def joint_d2(h: list) -> float:
        pairs = [(clicks[k], preds[i]) for k, i in enumerate(h) if i is not None]
        return d2_of(base + pairs) - d2_base if pairs else 0.0

    def search(k: int, h: list, used: set, pairs: int) -> None:
        nodes[0] += 1
        if nodes[0] > max_nodes:
            return
        if k == K:
            d2 = joint_d2(h)
            if pairs > best["pairs"] or (pairs == best["pairs"] and d2 < best["d2"]):
                best.update(pairs=pairs, d2=d2, h=list(h))
            return
        if pairs + (K - k) < best["pairs"]:                       # bound: cannot beat the best any more
            return
        for i, _ in cand[k]:
            if i in used:
                continue
            h.append(i)
            if joint_d2(h) <= gate(confidence, 2 * (pairs + 1)):
                search(k + 1, h, used | {i}, pairs + 1)
            h.pop()
        h.append(None)                                            # click k is a new landmark
        search(k + 1, h, used, pairs)
        h.pop()

    search(0, [], set(), 0)
    return [None if i is None else preds[i].landmark for i in best["h"]], float(best["d2"])
