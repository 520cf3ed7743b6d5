"""Acoustic structure from motion as a factor graph (active-labelling paper, Sec. III-B and IV-B; Huang
and Kaess [4]): a Pose3 per annotated frame (the sonar in the world: vehicle navigation composed with
the mounting), a Point3 per landmark, a range-bearing factor per click, between-pose factors from the
DVL/INS track, a prior on the first pose. Solved in batch by Levenberg-Marquardt, or incrementally by
iSAM2 after each accepted frame; landmark covariances are the marginals.

Landmarks start at elevation phi = 0 along their first click's ray (as the paper does), or, with
init="arc", at the elevation on the arc that best agrees with a second view (see initial_point).
Each landmark also gets a very weak prior at its start (sigma = 10 x its elevation arc, at least 5 m):
a landmark seen from one frame is then determined (its arc, not a point, is what the sonar knows), and
once seen from a second viewpoint the clicks outweigh it by orders of magnitude (bias well under 1 mm).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import gtsam
import numpy as np

from ..sonar.geometry import polar_to_sonar
from .sonar_factor import SonarNoise, aperture_factor, elevation, range_bearing_factor

X = gtsam.symbol_shorthand.X
L = gtsam.symbol_shorthand.L


def elevation_extent(spec) -> float:
    """The full elevation extent within which a feature can still be seen: the vertical beam's -8 dB width,
    1.6 x the -3 dB aperture a spec states (a bright corner 8 dB down the beam pattern still shows; the
    simulator renders to the same +-0.8 x aperture, core/sim/acoustics.py)."""
    return 1.6 * float(spec.aperture_v)


@dataclass(frozen=True)
class ReconParams:
    """Noise and solver settings. Click noise: about one range bin and a fifth of a degree (a careful
    click on a 512-beam, 1500-bin Gemini frame). Odometry: the DVL/INS's drift between annotated frames
    (1 cm and 0.1 degree a step, grown with the distance travelled) unless the track carries covariance."""

    sigma_r: float = 0.02
    sigma_theta: float = np.radians(0.2)
    odom_sigma_xyz: float = 0.01
    odom_sigma_rpy: float = np.radians(0.1)
    odom_per_metre: float = 0.01
    prior_sigma_xyz: float = 0.01
    prior_sigma_rpy: float = np.radians(0.05)
    aperture_v: float = np.radians(32.0)    # the elevation bound's full width: elevation_extent(spec)
    use_aperture: bool = True
    init: str = "arc"                      # or "zero-elevation" (the paper's); see benchmarks/bench_recon.py
    max_iterations: int = 100
    # association gates: the iSAM2 marginals of a landmark seen from a few views are linearised at one point
    # of its curved elevation arc and come out overconfident; JCBB uses every covariance (landmark, pose,
    # click) times this in the individual gates. On bay-cinder (400 frames, every informative frame, seeds 51-53) 4 cuts the true
    # corners' fragmentation from 25-33 landmarks to 10-12 and the SSE 7-50 fold (see issue 13's note); the joint
    # test's shared pose term stays as the navigation says
    association_inflation: float = 4.0
    merge_landmarks: bool = True          # join fragments of one feature after the batch solve (pipeline.py)
    # a click is first associated with the features clicked within this many seconds before
    # (track_association.py); 0 turns it off
    track_gap_s: float = 0.5
    # the navigation's white error per sample (sigmas: x, y, z in m; roll, pitch, yaw in rad; nav_jitter.py).
    # None: unknown (reconstruct() measures it on the session's track). Two frames' relative pose carries
    # it twice however close they are: the track association's gates hold it. The between-pose factors
    # do not: a chain of independent factors each carrying it lets the poses random-walk away from the
    # track (measured under issue 13: 168 frames, true association, absolute SSE 98 -> 3,974 cm²)
    nav_white: tuple[float, float, float, float, float, float] | None = None
    association_search: bool = True       # revise JCBB's pairings of a few frames by the batch solve (association_search.py)

    @property
    def noise(self) -> SonarNoise:
        return SonarNoise(self.sigma_r, self.sigma_theta)


@dataclass
class Click:
    frame: int
    r: float
    theta: float
    landmark: int | None = None             # filled by association
    truth: int | None = None                # the scripted operator's id: for scoring the association only


@dataclass
class ReconResult:
    landmarks: dict[int, np.ndarray]
    covariances: dict[int, np.ndarray]
    poses: dict[int, np.ndarray]            # frame -> 4x4 sonar -> world (optimised)
    frames: list[int]
    error: float
    iterations: int
    solve_ms: float
    method: str
    unconstrained: list[int] = field(default_factory=list)     # landmarks whose largest sigma exceeds 1 m

    def sigma(self, lid: int) -> float:
        """The landmark's largest standard deviation (m)."""
        return float(np.sqrt(np.linalg.eigvalsh(self.covariances[lid]).max()))

    def to_dict(self) -> dict:
        return {"landmarks": {str(k): v.tolist() for k, v in self.landmarks.items()},
                "covariances": {str(k): v.tolist() for k, v in self.covariances.items()},
                "poses": {str(k): v.tolist() for k, v in self.poses.items()}, "frames": self.frames,
                "error": self.error, "iterations": self.iterations, "solve_ms": self.solve_ms,
                "method": self.method, "unconstrained": self.unconstrained}

    @classmethod
    def from_dict(cls, d: dict) -> "ReconResult":
        arr = {k: {int(i): np.array(v) for i, v in d[k].items()} for k in ("landmarks", "covariances", "poses")}
        return cls(arr["landmarks"], arr["covariances"], arr["poses"], list(d["frames"]), d["error"], d["iterations"],
                   d["solve_ms"], d["method"], list(d.get("unconstrained", [])))


def pose3(T: np.ndarray) -> gtsam.Pose3:
    return gtsam.Pose3(gtsam.Rot3(T[:3, :3]), T[:3, 3])


def ray_point(T: np.ndarray, r: float, theta: float, phi: float = 0.0) -> np.ndarray:
    """World point at (r, theta, phi) from the sonar pose T."""
    return T[:3, :3] @ polar_to_sonar(r, theta, phi) + T[:3, 3]


def initial_point(clicks: list[Click], poses: dict[int, np.ndarray], params: ReconParams) -> np.ndarray:
    """phi = 0 on the first click's ray, or with init='arc' the elevation on the first click's arc whose
    point best predicts the other views' (r, theta) (a 1-D search over the aperture)."""
    c0 = clicks[0]
    T0 = poses[c0.frame]
    if params.init != "arc" or len(clicks) < 2:
        return ray_point(T0, c0.r, c0.theta)
    phis = np.linspace(-params.aperture_v / 2, params.aperture_v / 2, 81)
    P = polar_to_sonar(c0.r, c0.theta, phis) @ T0[:3, :3].T + T0[:3, 3]          # (81, 3) on the arc
    cost = np.zeros(phis.size)
    for c in clicks[1:]:
        T = poses[c.frame]
        ps = (P - T[:3, 3]) @ T[:3, :3]
        dth = (np.arctan2(ps[:, 1], ps[:, 0]) - c.theta + np.pi) % (2 * np.pi) - np.pi
        cost += ((np.linalg.norm(ps, axis=1) - c.r) / params.sigma_r) ** 2 + (dth / params.sigma_theta) ** 2
    return P[int(np.argmin(cost))]


def landmark_prior(lid: int, point: np.ndarray, r: float, params: ReconParams):
    return gtsam.PriorFactorPoint3(L(lid), point, gtsam.noiseModel.Isotropic.Sigma(3, max(10 * r * params.aperture_v, 5.0)))


def _tangent(cov_nav: np.ndarray, R: np.ndarray) -> np.ndarray:
    """A navigation covariance over (x, y, z world; roll, pitch, yaw) in Pose3's tangent order
    (rotation, then translation in the body frame of R)."""
    C = np.zeros((6, 6))
    C[:3, :3] = cov_nav[3:, 3:]
    C[3:, 3:] = R.T @ cov_nav[:3, :3] @ R
    return C


def drift_growth(T: np.ndarray, cov_i: np.ndarray, cov_j: np.ndarray) -> np.ndarray:
    """How much the track's (absolute) covariance grew from one frame to another, in Pose3's tangent order
    at T, clipped to be positive semi-definite: the drift between the two frames."""
    grow = _tangent(cov_j, T[:3, :3]) - _tangent(cov_i, T[:3, :3])
    w, V = np.linalg.eigh((grow + grow.T) / 2)
    return V @ np.diag(np.maximum(w, 0)) @ V.T


def white_tangent(T: np.ndarray, params: ReconParams) -> np.ndarray:
    """Twice the track's white error (each of two frames has its own), in Pose3's tangent order."""
    C = np.zeros((6, 6))
    if params.nav_white is not None:
        w = np.square(np.asarray(params.nav_white, float))
        C[:3, :3] = 2 * np.diag(w[3:])
        C[3:, 3:] = 2 * T[:3, :3].T @ np.diag(w[:3]) @ T[:3, :3]
    return C


def odometry_noise(Ti: np.ndarray, Tj: np.ndarray, params: ReconParams, cov_i: np.ndarray | None = None,
                   cov_j: np.ndarray | None = None):
    """Between-pose noise. With the DVL/INS track's covariances (absolute, growing as it drifts): the growth
    between the two frames (the drift; the white error is left out:
    ReconParams.nav_white says why); else the parameters' per-step and per-metre sigmas."""
    d = float(np.linalg.norm(Tj[:3, 3] - Ti[:3, 3]))
    s_xyz = params.odom_sigma_xyz + params.odom_per_metre * d
    floor = np.diag([params.odom_sigma_rpy ** 2] * 3 + [params.odom_sigma_xyz ** 2] * 3) * 1e-2
    if cov_i is not None and cov_j is not None:
        C = drift_growth(Ti, cov_i, cov_j) + floor
        return gtsam.noiseModel.Gaussian.Covariance(C)
    return gtsam.noiseModel.Diagonal.Sigmas(np.r_[[params.odom_sigma_rpy] * 3, [s_xyz] * 3])


def prior_noise(T: np.ndarray, params: ReconParams, cov: np.ndarray | None = None):
    """The first pose: as sure as the track says it is (its covariance), else the parameters' sigmas."""
    if cov is not None:
        C = _tangent(cov, T[:3, :3])
        return gtsam.noiseModel.Gaussian.Covariance((C + C.T) / 2 + np.eye(6) * 1e-10)
    return gtsam.noiseModel.Diagonal.Sigmas(np.r_[[params.prior_sigma_rpy] * 3, [params.prior_sigma_xyz] * 3])


def build_graph(poses: dict[int, np.ndarray], clicks: list[Click], params: ReconParams,
                points: dict[int, np.ndarray] | None = None, frames: list[int] | None = None,
                bounded: set[int] | None = None, covs: dict[int, np.ndarray] | None = None):
    """(graph, initial values) for the frames given (default: every frame with a click). covs: the
    navigation covariance of each frame's pose, when the track has one."""
    frames = sorted(frames if frames is not None else {c.frame for c in clicks})
    g, v = gtsam.NonlinearFactorGraph(), gtsam.Values()
    covs = covs or {}
    for k, f in enumerate(frames):
        v.insert(X(f), pose3(poses[f]))
        if k == 0:
            g.add(gtsam.PriorFactorPose3(X(f), pose3(poses[f]), prior_noise(poses[f], params, covs.get(f))))
        else:
            p = frames[k - 1]
            rel = pose3(poses[p]).between(pose3(poses[f]))
            g.add(gtsam.BetweenFactorPose3(X(p), X(f), rel, odometry_noise(poses[p], poses[f], params, covs.get(p),
                                                                             covs.get(f))))
    by_lm: dict[int, list[Click]] = {}
    for c in clicks:
        if c.landmark is not None and c.frame in poses and c.frame in frames:
            by_lm.setdefault(c.landmark, []).append(c)
    for lid, cs in by_lm.items():
        p0 = initial_point(cs, poses, params)
        v.insert(L(lid), (points or {}).get(lid, p0))
        g.add(landmark_prior(lid, p0, cs[0].r, params))
        for c in cs:
            g.add(range_bearing_factor(X(c.frame), L(lid), c.r, c.theta, params.noise))
            if params.use_aperture and bounded is not None and lid in bounded:
                g.add(aperture_factor(X(c.frame), L(lid), params.aperture_v))
    return g, v, frames, sorted(by_lm)


def outside_aperture(values: gtsam.Values, clicks: list[Click], params: ReconParams, margin: float = np.radians(0.5)) -> set[int]:
    """Landmarks the solution puts outside the vertical beam of a frame that saw them."""
    out = set()
    for c in clicks:
        if c.landmark is None or not values.exists(X(c.frame)) or not values.exists(L(c.landmark)):
            continue
        phi = elevation(values.atPose3(X(c.frame)), values.atPoint3(L(c.landmark)))[0]
        if abs(phi) > params.aperture_v / 2 + margin:
            out.add(c.landmark)
    return out


def _result(g, values, frames, lids, t0, iterations, method) -> ReconResult:
    marg = gtsam.Marginals(g, values)
    lms = {lid: np.asarray(values.atPoint3(L(lid))) for lid in lids}
    cov = {lid: np.asarray(marg.marginalCovariance(L(lid))) for lid in lids}
    poses = {f: values.atPose3(X(f)).matrix() for f in frames}
    res = ReconResult(lms, cov, poses, frames, float(g.error(values)), iterations, (time.perf_counter() - t0) * 1e3,
                      method)
    res.unconstrained = [lid for lid in lids if res.sigma(lid) > 1.0]
    return res


def _optimize(poses, clicks, params: ReconParams, frames, covs):
    g, v, frames, lids = build_graph(poses, clicks, params, frames=frames, covs=covs)
    lm = gtsam.LevenbergMarquardtParams()
    lm.setMaxIterations(params.max_iterations)
    opt = gtsam.LevenbergMarquardtOptimizer(g, v, lm)
    values = opt.optimize()
    iterations = int(opt.iterations())
    bad = outside_aperture(values, clicks, params) if params.use_aperture else set()
    if bad:          # the beam's edge as a constraint, only where a solution crossed it (it costs a callback a click)
        g, _, frames, lids = build_graph(poses, clicks, params, frames=frames, bounded=bad, covs=covs)
        opt = gtsam.LevenbergMarquardtOptimizer(g, values, lm)
        values = opt.optimize()
        iterations += int(opt.iterations())
    return g, values, frames, lids, iterations


def solve_batch(poses: dict[int, np.ndarray], clicks: list[Click], params: ReconParams = ReconParams(),
                frames: list[int] | None = None, covs: dict[int, np.ndarray] | None = None) -> ReconResult:
    """Levenberg-Marquardt over every frame and click at once."""
    t0 = time.perf_counter()
    g, values, frames, lids, iterations = _optimize(poses, clicks, params, frames, covs)
    return _result(g, values, frames, lids, t0, iterations, "batch LM")


def batch_error(poses: dict[int, np.ndarray], clicks: list[Click], params: ReconParams = ReconParams(),
                covs: dict[int, np.ndarray] | None = None) -> float:
    """The graph's error (half the whitened squared residuals) at the batch solution, without its
    marginals: what an association search compares, many times."""
    g, values, *_ = _optimize(poses, clicks, params, None, covs)
    return float(g.error(values))


class IncrementalRecon:
    """iSAM2: each accepted frame adds its pose, odometry and clicks, and updates the estimate (a few ms)."""

    def __init__(self, params: ReconParams = ReconParams()):
        self.params = params
        ip = gtsam.ISAM2Params()
        ip.setRelinearizeThreshold(0.001)          # landmarks move far along their arcs as views arrive:
        ip.relinearizeSkip = 1                     # relinearise at every update, not every 10th
        self.isam = gtsam.ISAM2(ip)
        self.extra_updates = 3
        self.graph = gtsam.NonlinearFactorGraph()         # everything added, for marginals and error
        self.poses: dict[int, np.ndarray] = {}
        self.covs: dict[int, np.ndarray | None] = {}
        self.clicks: list[Click] = []
        self.frames: list[int] = []
        self.known: set[int] = set()
        self.estimate = gtsam.Values()
        self.last_ms = 0.0

    def add_frame(self, frame: int, pose: np.ndarray, clicks: list[Click], cov: np.ndarray | None = None) -> None:
        t0 = time.perf_counter()
        p = self.params
        g, v = gtsam.NonlinearFactorGraph(), gtsam.Values()
        v.insert(X(frame), pose3(pose))
        if not self.frames:
            g.add(gtsam.PriorFactorPose3(X(frame), pose3(pose), prior_noise(pose, p, cov)))
        else:
            prev = self.frames[-1]
            rel = pose3(self.poses[prev]).between(pose3(pose))
            g.add(gtsam.BetweenFactorPose3(X(prev), X(frame), rel,
                                           odometry_noise(self.poses[prev], pose, p, self.covs.get(prev), cov)))
        self.poses[frame] = pose
        self.covs[frame] = cov
        for c in clicks:
            if c.landmark not in self.known:
                same = [c] + [d for d in clicks if d is not c and d.landmark == c.landmark]
                p0 = initial_point(same, self.poses, p)
                v.insert(L(c.landmark), p0)
                g.add(landmark_prior(c.landmark, p0, c.r, p))
                self.known.add(c.landmark)
            g.add(range_bearing_factor(X(frame), L(c.landmark), c.r, c.theta, p.noise))
        self.isam.update(g, v)
        for _ in range(self.extra_updates):                 # more relinearisation steps (Gauss-Newton iterations)
            self.isam.update()
        for k in range(g.size()):
            self.graph.add(g.at(k))
        self.frames.append(frame)
        self.clicks += clicks
        self.estimate = self.isam.calculateEstimate()
        self.last_ms = (time.perf_counter() - t0) * 1e3

    def landmark(self, lid: int) -> np.ndarray:
        return np.asarray(self.estimate.atPoint3(L(lid)))

    def covariance(self, lid: int) -> np.ndarray:
        return np.asarray(self.isam.marginalCovariance(L(lid)))

    def result(self) -> ReconResult:
        t0 = time.perf_counter()
        return _result(self.graph, self.estimate, self.frames, sorted(self.known), t0, 0, "iSAM2")
