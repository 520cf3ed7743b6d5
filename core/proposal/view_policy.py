"""A proposal policy that chooses views for triangulation: InformationGreedy's candidates (the same T_info,
T_motion and N_thresh), but once a frame is annotated, the candidate proposed at a Ready is the one whose
view most lowers the Cramer-Rao bound of what the operator has clicked so far (an A-optimal choice:
core/recon/view_bound.py). The paper's Sec. VI names "a formal treatment of image diversity" as the way
past its score-only queue; a sonar's missing elevation is what views differ in.

No truth is used: each click of an annotated frame is a point on its elevation arc, placed at phi = 0 as
the paper initialises landmarks, with the elevation a priori uniform over the aperture. A view adds the
information of a click at every such point that falls inside its fan (range, bearing and elevation
limits), less what the navigation may have drifted at that view since the first annotated frame (the
growth of the track's covariance, carried into the click as more noise: a view far away in time is
worth less); the bound is summed over the points. Where no candidate would see a clicked point, or before
any frame is annotated, the pick is InformationGreedy's (the highest n_info).

The policy needs each frame's sonar pose, the fan's limits and the clicks of the frames it proposed:
`SessionViews` reads them from a session (clicks written by the operator), and `result(accepted, clicks)`
takes them directly where a scripted operator's clicks are not stored (Table III).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..recon.view_bound import click_information
from ..sonar.geometry import polar_to_sonar, sonar_to_polar
from .policy import Candidate, InformationGreedy


@dataclass(frozen=True)
class FanLimits:
    """Where a point shows in a view: range, half the horizontal field of view, half the elevation extent."""
    min_range: float
    max_range: float
    half_fov: float
    half_elevation: float

    def sees(self, p_sonar: np.ndarray) -> np.ndarray:
        r, th, ph = sonar_to_polar(p_sonar)
        return (r >= self.min_range) & (r <= self.max_range) & (np.abs(th) <= self.half_fov) & (np.abs(ph) <= self.half_elevation)


class SessionViews:
    """Poses, fan limits and stored clicks of a session's frames, as the view policy needs them."""

    def __init__(self, session):
        from ..recon.graph import elevation_extent
        self.session = session
        spec = session.spec
        self.fan = FanLimits(float(spec.min_range), float(spec.max_range), float(spec.fov_h) / 2, elevation_extent(spec) / 2)
        self._M = session.mounting.matrix()

    def pose(self, frame: int) -> np.ndarray | None:
        p = self.session.pose_of_frame(int(frame))
        if p is None:
            return None
        T = p.matrix() @ self._M
        return T if np.all(np.isfinite(T)) else None

    def nav_cov(self, frame: int) -> np.ndarray | None:
        """The track's (absolute, drifting) covariance at the frame: x, y, z, roll, pitch, yaw; None without one."""
        p = self.session.pose_of_frame(int(frame))
        c = None if p is None else p.cov
        return np.asarray(c, float) if c is not None and np.all(np.isfinite(c)) else None

    def clicks(self, frame: int) -> list[tuple[float, float]]:
        return [(float(r), float(th)) for _, r, th in self.session.features(int(frame))]


@dataclass
class ViewAwareGreedy(InformationGreedy):
    """InformationGreedy whose pick, once a frame is annotated, is the candidate of least views' bound."""

    name: str = "atrous-views"
    views: SessionViews | None = None
    sigma_r: float = 0.015            # a click's range error, m (0.5 display px at 3 cm; the bearing's is sigma_r / r)
    # the clicked points so far: world position, the elevation axis of the view that clicked it, its range
    points: list[tuple[np.ndarray, np.ndarray, float]] = field(default_factory=list)
    annotated_poses: list[tuple[np.ndarray, np.ndarray | None]] = field(default_factory=list)   # (T, drift)
    anchor_cov: np.ndarray | None = None     # the track's covariance at the first annotated frame

    def _pick(self) -> Candidate:
        if self.views is None or not self.points or len(self.candidates) < 2:
            return super()._pick()
        base = self._information()
        best, best_bound = None, _bound(base)
        for c in self.candidates:
            T = self.views.pose(c.frame)
            if T is None:
                continue
            b = _bound(base + self._view_information(T, self._drift(c.frame, T)))
            if b < best_bound - 1e-12 or (best is not None and b == best_bound and c.score > best.score):
                best, best_bound = c, b
        return best if best is not None else super()._pick()

    def result(self, accepted: bool, clicks=None) -> None:
        """As the base; an annotated frame's clicks ((id, r, theta) or (r, theta); else the session's) join the points."""
        if accepted and self.views is not None and self.proposed:
            f = self.proposed[-1].frame
            T = self.views.pose(f)
            rt = [c[-2:] for c in clicks] if clicks is not None else self.views.clicks(f)
            if T is not None and rt:
                if not self.annotated_poses:
                    self.anchor_cov = self.views.nav_cov(f)
                self._add_view(T, rt, self._drift(f, T))
        super().result(accepted)

    def _drift(self, frame: int, T: np.ndarray) -> np.ndarray | None:
        """How far the navigation may have drifted at this frame since the first annotated one (Pose3's
        tangent order): the growth of the track's covariance between them (graph.drift_growth)."""
        if self.anchor_cov is None:
            return None
        from ..recon.graph import drift_growth          # gtsam: only once a drift is there to measure
        cov = self.views.nav_cov(frame)
        return None if cov is None else drift_growth(T, self.anchor_cov, cov)

    def _add_view(self, T: np.ndarray, rt, drift: np.ndarray | None = None) -> None:
        for r, th in rt:
            p = polar_to_sonar(r, th, 0.0).ravel()
            axis = T[:3, :3] @ np.array([0.0, 0.0, 1.0])          # d/dphi at phi = 0
            self.points.append((T[:3, :3] @ p + T[:3, 3], axis, float(r)))
        self.annotated_poses.append((T, drift))

    def _information(self) -> np.ndarray:
        """(P, 3, 3): each point's elevation prior plus what every annotated view adds where it sees it."""
        ap = 2 * self.views.fan.half_elevation
        F = np.stack([np.outer(a, a) / ((r * ap) ** 2 / 12.0) for _, a, r in self.points])
        for T, drift in self.annotated_poses:
            F += self._view_information(T, drift)
        return F

    def _view_information(self, T: np.ndarray, drift: np.ndarray | None = None) -> np.ndarray:
        pw = np.stack([p for p, _, _ in self.points])
        inside = self.views.fan.sees((pw - T[:3, 3]) @ T[:3, :3])
        return np.stack([click_information(T, p, self.sigma_r, drift) if k else np.zeros((3, 3)) for p, k in zip(pw, inside)])


def _bound(F: np.ndarray) -> float:
    """Sum of trace(F^-1) over the points (m^2)."""
    return float(np.trace(np.linalg.inv(F), axis1=1, axis2=2).sum())
