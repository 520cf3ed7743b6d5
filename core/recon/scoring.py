"""A reconstruction against the simulator's truth: SSE (absolute and shape), the association's
correctness, and each landmark's error split along what its first view sees (range, bearing) and what
it cannot (elevation). The truth ids are used only here."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..session.ground_truth import GroundTruth
from ..session.session import Session

if TYPE_CHECKING:
    from .pipeline import ReconReport


def score_against_truth(session: Session, report: ReconReport) -> dict:
    """SSE (cm^2): the sum over landmarks of the squared 3D error against the simulator's true feature
    positions, each landmark matched to the true feature most of its clicks were on; and the fraction
    of clicks associated correctly (the truth ids are used only here)."""
    objs = GroundTruth(session).objects()
    if not objs:
        return {}
    by_lm: dict[int, list[int]] = {}
    for c in report.clicks:
        if c.truth is not None:
            by_lm.setdefault(c.landmark, []).append(int(c.truth))
    sse, correct, total, per, split = 0.0, 0, 0, {}, np.zeros(3)
    for lid, ids in by_lm.items():
        tid = max(set(ids), key=ids.count)
        correct += ids.count(tid)
        total += len(ids)
        o, k = divmod(tid, 100)
        feats = objs[o]["features"] if o < len(objs) else []
        if k < len(feats) and lid in report.result.landmarks:
            e = float(np.linalg.norm(report.result.landmarks[lid] - np.asarray(feats[k])))
            per[str(lid)] = round(e * 100, 2)
            sse += (e * 100) ** 2
            first = min(c.frame for c in report.clicks if c.landmark == lid)
            if first in report.result.poses:
                split += np.square(100 * error_in_view(report.result.poses[first], report.result.landmarks[lid],
                                                       np.asarray(feats[k])))
    out = {"sse_cm2": round(sse, 3), "error_cm": per, "association_correct": correct / total if total else None,
           # the SSE split along the first view's range, bearing and elevation directions (they sum to it)
           "sse_split_cm2": {"range": round(float(split[0]), 3), "bearing": round(float(split[1]), 3),
                             "elevation": round(float(split[2]), 3)}}
    pairs = [(report.result.landmarks[int(k)], np.asarray(objs[divmod(max(set(v), key=v.count), 100)[0]]["features"]
                                                           [divmod(max(set(v), key=v.count), 100)[1]]))
             for k, v in by_lm.items() if str(k) in per]
    if len(pairs) >= 3:               # the shape alone: after the best rigid fit, navigation's absolute error removed
        A, B = np.array([a for a, _ in pairs]), np.array([b for _, b in pairs])
        A0, B0 = A - A.mean(0), B - B.mean(0)
        U, _, Vt = np.linalg.svd(A0.T @ B0)
        D = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
        Rk = (U @ D @ Vt).T
        out["sse_shape_cm2"] = round(float(np.sum(np.square((A0 @ Rk.T - B0) * 100))), 3)
    return out


def error_in_view(T: np.ndarray, estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """A landmark's error (m) along the range, bearing and elevation directions at its true point, as the
    view T sees it: an orthonormal split, so the squares sum to the squared error. The elevation part is
    what a sonar cannot see from one view."""
    q = T[:3, :3].T @ (truth - T[:3, 3])
    d = T[:3, :3].T @ (estimate - truth)
    r = max(float(np.linalg.norm(q)), 1e-12)
    th, ph = np.arctan2(q[1], q[0]), np.arcsin(np.clip(q[2] / r, -1, 1))
    e_r = q / r
    e_t = np.array([-np.sin(th), np.cos(th), 0.0])
    e_p = np.array([-np.cos(th) * np.sin(ph), -np.sin(th) * np.sin(ph), np.cos(ph)])
    return np.array([d @ e_r, d @ e_t, d @ e_p])
