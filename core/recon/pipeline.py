"""A reconstruction from a session's annotated frames: clicks and navigation in, landmarks out.

Frames are taken in time order. The first frame's clicks start the landmarks; every later frame's
clicks are associated by JCBB against the landmarks as iSAM2 estimates them so far (with their
covariances), then added to iSAM2. A frame none of whose clicks can be associated adds nothing but
noise (Huang and Kaess reject it; so do we) and is reported. The final answer is a batch
Levenberg-Marquardt solve over the associated clicks, from the iSAM2 estimate.

Bad input is refused with a reason before anything is solved: a frame without a pose, NaN in the
navigation, a click outside the fan, fewer than 3 clicks, too few frames for the unknowns (the
paper's count 6(n-1) + 3m <= 2mn), or no motion that changes the viewpoint (elevation unobservable).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..session.session import Session
from .association import gate, jcbb, predict
from .association_search import refine_association
from .nav_jitter import track_jitter
from .scoring import error_in_view, score_against_truth  # noqa: F401 (error_in_view: re-exported)
from .track_association import elevation_in_view, relative_pose_cov, track_predictions
from .graph import Click, IncrementalRecon, ReconParams, ReconResult, elevation_extent, solve_batch

MIN_CLICKS = 3
# the track stage's gates: at 20 Hz a 1 % tail is a frame every few seconds, and a true pairing cut there
# leaves a wrong one with fewer pairs that fits (a block's corners turned half round); the predictions are
# tight enough that the 0.01 % tail takes in no neighbouring corner
TRACK_CONFIDENCE = 0.9999


@dataclass
class ReconReport:
    result: ReconResult
    frames_used: list[int]
    frames_rejected: dict[int, str] = field(default_factory=dict)
    clicks: list[Click] = field(default_factory=list)
    association_ms: list[float] = field(default_factory=list)
    single_view: int = 0                                  # clicks on landmarks no other frame saw (left out)
    outlier_clicks: int = 0                               # clicks the batch solve could not explain (left out)
    merged_landmarks: int = 0                             # fragments of one feature joined after the solve
    association_search: dict = field(default_factory=dict)  # JCBB's pairings revised by the batch solve
    isam_ms: list[float] = field(default_factory=list)
    total_ms: float = 0.0
    truth: dict = field(default_factory=dict)             # against ground truth, when the session has it
    nav_white: tuple | None = None                        # the track's white error per sample, as measured

    def to_dict(self) -> dict:
        return {"frames_used": self.frames_used, "frames_rejected": {str(k): v for k, v in self.frames_rejected.items()},
                "landmarks": len(self.result.landmarks), "sigma_m": {str(k): round(self.result.sigma(k), 4)
                                                                      for k in self.result.landmarks},
                "unconstrained": self.result.unconstrained, "single_view_clicks_left_out": self.single_view,
                "outlier_clicks_left_out": self.outlier_clicks, "merged_landmarks": self.merged_landmarks,
                "association_search": self.association_search,
                "solve_ms": round(self.result.solve_ms, 2),
                "total_ms": round(self.total_ms, 2), "iterations": self.result.iterations,
                "association_ms_median": float(np.median(self.association_ms)) if self.association_ms else None,
                "isam_ms_median": float(np.median(self.isam_ms)) if self.isam_ms else None, "truth": self.truth,
                "nav_white": None if self.nav_white is None else
                {"xyz_cm": [round(100 * v, 2) for v in self.nav_white[:3]],
                 "rpy_deg": [round(float(np.degrees(v)), 3) for v in self.nav_white[3:]]}}


def sonar_poses(session: Session, frames: list[int], covs: dict | None = None) -> dict[int, np.ndarray]:
    """Sonar pose (4x4, sonar -> world) of each frame: the vehicle's navigation composed with the mounting.
    covs (when given) receives each frame's navigation covariance, where the track has one."""
    if len(session.nav) == 0:
        raise InputError(f"{session.path}: no navigation in this session; a reconstruction needs a pose per frame")
    M = session.mounting.matrix()
    out = {}
    for f in frames:
        pose = session.pose_of_frame(f)
        if pose is None:
            raise InputError(f"{session.path}: frame {f + 1} has no pose")
        T = pose.matrix() @ M
        if not np.all(np.isfinite(T)):
            raise InputError(f"{session.path}: the navigation of frame {f + 1} contains NaN")
        out[f] = T
        if covs is not None and pose.cov is not None and np.all(np.isfinite(pose.cov)):
            covs[f] = np.asarray(pose.cov)
    return out


def session_clicks(session: Session, frames: list[int]) -> tuple[list[Click], dict[int, str]]:
    """The clicks of the frames (feature ids kept as truth, for scoring only); frames unfit are reported."""
    clicks, rejected = [], {}
    for f in frames:
        feats = session.features(f)
        fr = session.frames[f]
        hb = (fr.bearings[-1] - fr.bearings[0]) / max(fr.n_beams - 1, 1) / 2
        bad = [(r, t) for _, r, t in feats if not (fr.ranges[0] <= r <= fr.ranges[-1] + 1e-9
                                                   and fr.bearings[0] - hb <= t <= fr.bearings[-1] + hb)]
        if bad:
            raise InputError(f"{session.path}: frame {f + 1} has a click outside the fan (r {bad[0][0]:.2f} m, "
                             f"bearing {np.degrees(bad[0][1]):+.1f} deg)")
        if len(feats) < MIN_CLICKS:
            rejected[f] = f"{len(feats)} click(s), at least {MIN_CLICKS} needed"
            continue
        clicks += [Click(f, float(r), float(t), truth=fid) for fid, r, t in feats]
    return clicks, rejected


def observability(poses: dict[int, np.ndarray], clicks: list[Click]) -> str | None:
    """Why these frames cannot determine the landmarks, or None."""
    n = len({c.frame for c in clicks})
    m = len({c.landmark for c in clicks})
    if n < 2:
        return f"{n} annotated frame: at least 2 views are needed (the elevation of a single view is unknown)"
    if 6 * (n - 1) + 3 * m > 2 * m * n:
        need = int(np.ceil((6 - 3 * m) / (6 - 2 * m))) if m > 3 else None
        return (f"{n} frames and {m} landmarks leave the problem underdetermined (6(n-1) + 3m = {6 * (n - 1) + 3 * m} "
                f"unknowns > 2mn = {2 * m * n} measurements)" + (f"; {need} frames are needed" if need else
                                                                "; click more features per frame"))
    Ts = [poses[f] for f in sorted({c.frame for c in clicks})]
    moved = max(np.linalg.norm(T[:3, 3] - Ts[0][:3, 3]) for T in Ts)
    turned = max(np.arccos(np.clip((np.trace(Ts[0][:3, :3].T @ T[:3, :3]) - 1) / 2, -1, 1)) for T in Ts)
    if moved < 0.02 and turned < np.radians(0.5):
        return ("the sonar did not move between the frames (under 2 cm and 0.5 deg): no motion changes the "
                "elevation (pitch, roll, heave or a new viewpoint), so it cannot be recovered")
    return None


def association_pose_cov(prev: np.ndarray, T: np.ndarray, params: ReconParams, cov_prev=None, cov=None) -> np.ndarray:
    """How far the new frame's pose may be off relative to the landmarks (estimated in the previous frames'
    poses): the navigation's drift between the two frames, from its covariance growth when the track has
    one (a long gap between annotated frames is a large drift), else the per-step and per-metre sigmas;
    and the new frame's own white error (params.nav_white, once: the landmarks average the earlier ones')."""
    from .graph import drift_growth, white_tangent
    white = white_tangent(prev, params) / 2
    if cov_prev is not None and cov is not None:
        return drift_growth(prev, cov_prev, cov) + np.diag([params.odom_sigma_rpy ** 2] * 3 + [params.odom_sigma_xyz ** 2] * 3) + white
    d = float(np.linalg.norm(T[:3, 3] - prev[:3, 3]))
    s = params.odom_sigma_xyz + params.odom_per_metre * d
    return np.diag([params.odom_sigma_rpy ** 2] * 3 + [s ** 2] * 3) + white


def associate(poses: dict[int, np.ndarray], clicks: list[Click], params: ReconParams, report: ReconReport | None = None,
              confidence: float = 0.99, covs: dict[int, np.ndarray] | None = None,
              times: dict[int, float] | None = None) -> IncrementalRecon:
    """Give every click a landmark, frame by frame: first by JCBB against the features clicked in the last
    `params.track_gap_s` (their own clicks moved by the relative motion, track_association.py; needs the
    frames' times), then the clicks left by JCBB against the iSAM2 estimate of the other landmarks.
    Frames that pair no click with a landmark are rejected (report.frames_rejected)."""
    inc = IncrementalRecon(params)
    R = np.diag([params.sigma_r ** 2, params.sigma_theta ** 2])
    covs = covs or {}
    next_id = 0
    last: dict[int, Click] = {}                    # each landmark's latest click
    first_seen: dict[int, int] = {}                # and the frame it was first clicked in
    views: dict[int, int] = {}                     # and in how many frames
    for f in sorted({c.frame for c in clicks}):
        cs = [c for c in clicks if c.frame == f]
        t0 = time.perf_counter()
        h: list[int | None] = [None] * len(cs)
        if inc.frames:
            Z = np.array([[c.r, c.theta] for c in cs])
            recent = {j: c for j, c in last.items() if times is not None and params.track_gap_s > 0
                      and times[f] - times[c.frame] <= params.track_gap_s}
            if recent:
                h = _track_stage(Z, f, recent, poses, covs, inc, params, views)
            rest = [k for k, x in enumerate(h) if x is None]
            taken = {x for x in h if x is not None}
            lids = sorted(j for j in inc.known if j not in taken)
            if rest and lids:
                # the landmarks' estimates average the navigation of every view since each was first seen, so
                # the drift that separates them from this frame is the drift since then, not since the last frame
                since = min(first_seen[j] for j in lids)
                pose_cov = association_pose_cov(poses[since], poses[f], params, covs.get(since), covs.get(f))
                k = params.association_inflation
                paired = [kk for kk, x in enumerate(h) if x is not None]
                need = sorted(set(lids) | {h[kk] for kk in paired})
                allp = {p.landmark: p for p in predict(poses[f], {j: inc.landmark(j) for j in need},
                                                       {j: k * inc.covariance(j) for j in need}, k * R, k * pose_cov)}
                fixed = (Z[paired], [allp[h[kk]] for kk in paired]) if paired else None
                h2, _ = jcbb(Z[rest], [allp[j] for j in lids], confidence, pose_cov=k * pose_cov, fixed=fixed)
                for kk, lid in zip(rest, h2):
                    h[kk] = lid
            if not any(x is not None for x in h):
                if report is not None:
                    report.frames_rejected[f] = "no click could be associated with the landmarks so far"
                continue
        for c, lid in zip(cs, h):
            if lid is None:
                lid, next_id = next_id, next_id + 1
            c.landmark = lid
            last[lid] = c
            first_seen.setdefault(lid, f)
            views[lid] = views.get(lid, 0) + 1
        if report is not None:
            report.association_ms.append((time.perf_counter() - t0) * 1e3)
        inc.add_frame(f, poses[f], cs, covs.get(f))
        if report is not None:
            report.isam_ms.append(inc.last_ms)
    return inc


def _track_stage(Z: np.ndarray, f: int, recent: dict[int, Click], poses, covs, inc: IncrementalRecon,
                 params: ReconParams, views: dict[int, int]) -> list[int | None]:
    """JCBB of the clicks Z against the recent clicks of each landmark, moved into frame f. views: frames
    each landmark was clicked in (from two on, its estimate knows its elevation)."""
    elev = {j: elevation_in_view(poses[c.frame], inc.landmark(j), inc.covariance(j), params)
            for j, c in recent.items() if views.get(j, 0) >= 2}
    preds = track_predictions(poses[f], {j: (c, poses[c.frame]) for j, c in recent.items()}, params, elev)
    latest = max(c.frame for c in recent.values())
    shared = relative_pose_cov(poses[latest], covs.get(latest), covs.get(f), params)
    own = {g: relative_pose_cov(poses[g], covs.get(g), covs.get(latest), params)
           for g in {c.frame for c in recent.values()}}
    for p in preds:
        p.S = p.S_own + p.Hb @ shared @ p.Hb.T + p.Hg @ own[p.group] @ p.Hg.T
    h, _ = jcbb(Z, preds, TRACK_CONFIDENCE, pose_cov=shared, group_cov=own)
    return h


def residual_outliers(result, clicks: list[Click], params: ReconParams, confidence: float = 0.999) -> set[int]:
    """ids of the clicks whose whitened (r, theta) residual at the solution exceeds the chi2 gate; only the
    worst click of each landmark, so a landmark is never emptied at once."""
    worst: dict[int, tuple[float, int]] = {}
    g = gate(confidence, 2)
    for c in clicks:
        T = result.poses.get(c.frame)
        p = result.landmarks.get(c.landmark)
        if T is None or p is None:
            continue
        q = (p - T[:3, 3]) @ T[:3, :3]
        dr = (np.linalg.norm(q) - c.r) / params.sigma_r
        dt = ((np.arctan2(q[1], q[0]) - c.theta + np.pi) % (2 * np.pi) - np.pi) / params.sigma_theta
        d2 = float(dr * dr + dt * dt)
        if d2 > g and d2 > worst.get(c.landmark, (0.0, 0))[0]:
            worst[c.landmark] = (d2, id(c))
    return {i for _, i in worst.values()}


def _merge_fragments(poses, used: list[Click], params: ReconParams, report: ReconReport, covs, rounds: int = 12) -> list[Click]:
    """Landmarks no frame saw together whose estimates are compatible (chi2(0.99, 3) on the difference,
    with both marginals inflated as the association's are) are one feature the association split: the
    closest such pair is merged and the whole solved again, until none is left."""
    k = params.association_inflation
    g3 = gate(0.99, 3)
    for _ in range(rounds):
        res = report.result
        seen: dict[int, set[int]] = {}
        for c in used:
            seen.setdefault(c.landmark, set()).add(c.frame)
        ids = sorted(res.landmarks)
        best = None
        for i, a in enumerate(ids):
            for b in ids[i + 1:]:
                if seen.get(a, set()) & seen.get(b, set()):
                    continue
                d = res.landmarks[a] - res.landmarks[b]
                d2 = float(d @ np.linalg.solve(k * (res.covariances[a] + res.covariances[b]), d))
                if d2 <= g3 and (best is None or d2 < best[0]):
                    best = (d2, a, b)
        if best is None:
            break
        _, a, b = best
        for c in used:
            if c.landmark == b:
                c.landmark = a
        report.merged_landmarks += 1
        report.result = solve_batch(poses, used, params, covs=covs)
    return used


def reconstruct(session: Session, frames: list[int] | str = "annotated", params: ReconParams | None = None) -> ReconReport:
    t0 = time.perf_counter()
    if params is None:
        params = ReconParams(aperture_v=elevation_extent(session.spec))
    if isinstance(frames, str):
        if frames == "annotated":
            frames = session.annotated_frames()
        elif frames == "proposed":
            frames = sorted({p.frame_idx for p in session.proposals() if p.status == "annotated"})
        else:
            raise InputError(f"frames {frames!r}: give 'annotated', 'proposed' or frame numbers")
    frames = sorted(set(int(f) for f in frames))
    bad = [f for f in frames if not 0 <= f < len(session)]
    if bad:
        raise InputError(f"{session.path}: no frame {bad[0] + 1} (the session has {len(session)})")
    clicks, rejected = session_clicks(session, frames)
    if not clicks:
        raise InputError(f"{session.path}: no frame with {MIN_CLICKS} or more clicks among the {len(frames)} chosen")
    covs: dict[int, np.ndarray] = {}
    poses = sonar_poses(session, sorted({c.frame for c in clicks}), covs)
    report = ReconReport(None, [], dict(rejected), clicks)  # type: ignore[arg-type]
    if params.nav_white is None:
        jit = track_jitter(session.nav.t_ns, session.nav.xyz, session.nav.rpy)
        if jit is not None:
            params = replace(params, nav_white=(*jit.xyz, *jit.rpy))
    report.nav_white = params.nav_white
    times = {f: float(session.frames.timestamps[f]) * 1e-9 for f in poses}
    associate(poses, clicks, params, report, covs=covs, times=times)
    used = [c for c in clicks if c.landmark is not None and c.frame not in report.frames_rejected]
    if params.association_search:
        report.association_search = refine_association(poses, used, params, covs)
    views = {}
    for c in used:
        views.setdefault(c.landmark, set()).add(c.frame)
    single = [c for c in used if len(views[c.landmark]) < 2]
    if single:        # a landmark seen from one frame is an arc, not a point: not part of the reconstruction
        report.single_view = len(single)
        used = [c for c in used if len(views[c.landmark]) >= 2]
    why = observability(poses, used)
    if why:
        raise InputError(f"{session.path}: cannot reconstruct: {why}")
    report.result = solve_batch(poses, used, params, covs=covs)
    for _ in range(3):
        # a click the joint solution cannot explain (a mis-association JCBB let through, across a long gap
        # of drifting navigation) is left out and the rest solved again, so it cannot drag its landmark
        bad = residual_outliers(report.result, used, params)
        if not bad:
            break
        keep = [c for c in used if id(c) not in bad]
        views = {}
        for c in keep:
            views.setdefault(c.landmark, set()).add(c.frame)
        keep = [c for c in keep if len(views[c.landmark]) >= 2]
        if observability(poses, keep):
            break
        report.outlier_clicks += len(used) - len(keep)
        used = keep
        report.result = solve_batch(poses, used, params, covs=covs)
    if params.merge_landmarks and not report.association_search:     # the search joins fragments itself
        used = _merge_fragments(poses, used, params, report, covs)
    report.frames_used = report.result.frames
    report.clicks = used
    report.total_ms = (time.perf_counter() - t0) * 1e3
    report.truth = score_against_truth(session, report)
    return report


def store(session: Session, report: ReconReport, params: ReconParams, frames_spec: str | list) -> int:
    """Keep the reconstruction in the session (undoable): inputs and outputs in one row."""
    from dataclasses import asdict

    from ..session.operator_commands import StoreReconstruction
    inputs = {"frames": report.frames_used, "frames_requested": frames_spec if isinstance(frames_spec, str)
              else list(frames_spec), "frames_rejected": {str(k): v for k, v in report.frames_rejected.items()},
              "clicks": [{"frame": c.frame, "r": c.r, "theta": c.theta, "landmark": c.landmark} for c in report.clicks],
              "params": {k: (v if not isinstance(v, float) else float(v)) for k, v in asdict(params).items()}}
    out = {**report.result.to_dict(), "report": report.to_dict()}
    cmd = session.commands.push(StoreReconstruction(inputs, out))
    return int(cmd.recon_id)
