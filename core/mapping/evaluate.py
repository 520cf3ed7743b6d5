"""A field map against the simulator's truth (what the paper could not measure): per structure the pose
error, per swath the registration shift against the true navigation drift, recognition right or wrong.
Table I's figures (median and mean point-to-model distances after each step) come with the report."""

from __future__ import annotations

import numpy as np

from .pipeline import FieldMapReport

PAPER_TABLE1 = {"small": {"step1_median_m": 0.083, "step2_median_m": 0.024},
                "medium": {"step1_median_m": 0.052, "step2_median_m": 0.041},
                "large": {"step1_median_m": 0.027, "step2_median_m": 0.018}}
SIZE_OF = {"manifold": "small", "template": "medium", "wellhead": "large"}


def _yaw(T) -> float:
    T = np.asarray(T)
    return float(np.arctan2(T[1, 0], T[0, 0]))


def true_drift(session, swaths) -> np.ndarray:
    """Mean navigation error (nav - truth) over each swath's pings, (n, 3) m."""
    truth = session.nav_truth()
    t = session.frames.timestamps
    out = []
    for s in swaths:
        i = np.arange(s.first, s.last + 1)
        a, _ = session.nav.interpolate(t[i])
        b, _ = truth.interpolate(t[i])
        out.append((a - b).mean(0))
    return np.array(out)


def _per_point(session, report: FieldMapReport, anchor: np.ndarray, n: int = 20000) -> dict:
    """Per swath, over its points: RMS North/East error of the map before registration (the navigation's
    drift relative to swath 0's) and after (that minus the correction applied to each point), cm."""
    if report.correction is None:
        return {}
    truth, t = session.nav_truth(), session.frames.timestamps
    rng = np.random.default_rng(0)
    out = {}
    for k in range(len(report.swaths)):
        idx = np.nonzero(report.swath_of_point == k)[0]
        if not idx.size:
            continue
        idx = rng.choice(idx, min(n, idx.size), replace=False)
        fr = report.cloud.frame[idx]
        a, _ = session.nav.interpolate(t[fr])
        b, _ = truth.interpolate(t[fr])
        err = (a - b) - anchor                      # where the navigation put the point, relative to the anchor
        res = err + report.correction[idx]
        out[k] = {"rms_before_cm": float(100 * np.sqrt(np.mean(np.sum(err[:, :2] ** 2, 1)))),
                  "rms_after_cm": float(100 * np.sqrt(np.mean(np.sum(res[:, :2] ** 2, 1)))),
                  "rms_depth_after_cm": float(100 * np.sqrt(np.mean(res[:, 2] ** 2)))}
    return out


def evaluate(session, report: FieldMapReport, place_tolerance: float = 0.5) -> dict:
    from ..session.ground_truth import GroundTruth
    gt = GroundTruth(session)
    objs = {o["name"]: o for o in gt.objects()} if gt else {}
    out: dict = {"structures": [], "swaths": [], "recognition": []}
    if len(session.nav_truth()):
        d = true_drift(session, report.swaths)
        # the map is anchored on swath 0: the shift that undoes swath k's drift relative to it
        want = -(d - d[0])
        per_point = _per_point(session, report, d[0])
        for s, w, dk in zip(report.shifts, want, d):
            est = np.array([s.north, s.east, s.depth])
            out["swaths"].append({"swath": s.index, "shift_m": est.tolist(), "true_correction_m": w.tolist(),
                                  "residual_cm": (100 * (est - w)).tolist(),
                                  "residual_ne_cm": float(100 * np.hypot(*(est - w)[:2])),
                                  "nav_drift_m": dk.tolist(), **per_point.get(s.index, {})})
    anchor = -true_drift(session, report.swaths[:1])[0] if len(session.nav_truth()) else np.zeros(3)
    by_model = {f.model: f for f in report.fits}
    models = {m.name: m for m in report.models}
    for det in report.detections:
        truth = objs.get(det.model)
        row = {"model": det.model, "found": det.found, "in_field": truth is not None, "score": det.score,
               "ratio": det.score / det.flat_score if det.flat_score else None, "seconds": det.seconds}
        if truth is not None:
            # the map lives in swath 0's navigation frame: compare in it (truth moved by swath 0's drift)
            pos = np.asarray(truth["position"]) - anchor
            row["place_error_m"] = float(np.hypot(*(np.asarray(det.xy) - pos[:2])))
            row["right_place"] = bool(det.found and row["place_error_m"] < place_tolerance)
        row["correct"] = bool(row.get("right_place", False)) if truth is not None else not det.found
        out["recognition"].append(row)
        f = by_model.get(det.model)
        if f is None or truth is None:
            continue
        pos = np.asarray(truth["position"]) - anchor
        sym = models[det.model].symmetry_deg if det.model in models else 360.0
        yaw_err = (np.degrees(_yaw(f.matrix) - truth["yaw"]) + sym / 2) % sym - sym / 2
        yaw4 = (np.degrees(_yaw(f.matrix_4d) - truth["yaw"]) + sym / 2) % sym - sym / 2
        size = SIZE_OF.get(det.model)
        out["structures"].append({
            "model": det.model, "size": size, "points": f.n_points,
            "step1_median_m": f.distances_4d[0], "step1_mean_m": f.distances_4d[1],
            "step2_median_m": f.distances[0], "step2_mean_m": f.distances[1],
            "paper": PAPER_TABLE1.get(size), "seconds_4d": f.seconds_4d, "seconds_icp": f.seconds_icp,
            "position_error_cm": float(100 * np.linalg.norm(f.matrix[:3, 3] - pos)),
            "position_error_4d_cm": float(100 * np.linalg.norm(f.matrix_4d[:3, 3] - pos)),
            "yaw_error_deg": float(yaw_err), "yaw_error_4d_deg": float(yaw4),
            "tilt_deg": float(np.degrees(np.arccos(np.clip(f.matrix[2, 2], -1, 1))))})
    out["all_correct"] = all(r["correct"] for r in out["recognition"])
    return out
