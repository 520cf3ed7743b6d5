"""The view-aware proposal policy (core/proposal/view_policy.py): among the queue's candidates it proposes
the view that triangulates what was clicked, not the highest score, and falls back to the score."""

import numpy as np

from sonardesk.core.proposal.policy import InformationGreedy, make_policy
from sonardesk.core.proposal.view_policy import FanLimits, SessionViews, ViewAwareGreedy
from sonardesk.core.recon.pipeline import sonar_poses
from sonardesk.core.sonar.rotation import rpy_to_matrix

FAN = FanLimits(0.5, 20.0, np.radians(60), np.radians(16))
CLICKS = [(7.0, -0.2), (7.5, -0.05), (8.0, 0.1), (8.2, 0.2)]     # (r, theta) of four corners


class FixedViews:
    def __init__(self, poses):
        self.poses, self.fan = poses, FAN

    def pose(self, frame):
        return self.poses.get(frame)

    def clicks(self, frame):
        return CLICKS

    def nav_cov(self, frame):
        return None


def pose(xyz, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def _queue(policy, views):
    """Frame 0 annotated; then candidates 50 (0.5 m ahead, the better score) and 51 (1 m up, pitched down)."""
    policy.offer(0, 0, 0.95)
    assert policy.propose().frame == 0
    policy.result(True, [(k, r, th) for k, (r, th) in enumerate(CLICKS)])
    policy.offer(50, int(2.5e9), 0.99)
    policy.offer(51, int(2.6e9), 0.90)
    policy.offer(52, int(2.7e9), 0.97)
    return policy.propose()


def test_the_view_that_changes_elevation_is_proposed_over_a_better_score():
    views = FixedViews({0: pose([0, 0, 0]), 50: pose([0.5, 0, 0]), 51: pose([0, 0, -1.0], (0, np.radians(-8), 0)),
                        52: pose([0, 0, 0], (0, 0, np.radians(90)))})      # 52: turned away, sees none of them
    assert _queue(InformationGreedy(t_info=0.5, t_motion_s=2.0), views).frame == 50
    assert _queue(ViewAwareGreedy(t_info=0.5, t_motion_s=2.0, views=views), views).frame == 51


def test_without_views_or_anything_to_triangulate_the_pick_is_the_score():
    far = FixedViews({0: pose([0, 0, 0]), 50: pose([0, 0, 0], (0, 0, np.pi)), 51: pose([0, 0, 0], (0, 0, np.pi / 2)),
                      52: pose([0, 0, 0], (0, 0, -np.pi / 2))})           # none sees the clicked points
    assert _queue(ViewAwareGreedy(t_info=0.5, t_motion_s=2.0, views=far), far).frame == 50
    assert _queue(ViewAwareGreedy(t_info=0.5, t_motion_s=2.0), far).frame == 50     # no views given
    assert make_policy("atrous-views", t_info=0.5, views=far).views is far


def test_session_views_give_the_reconstruction_s_sonar_poses_and_the_stored_clicks(tmp_path):
    from sonardesk.core.session.operator_commands import SetFrameFeatures
    from sonardesk.core.sim import simulate
    s = simulate("bay-cinder", str(tmp_path / "d.sonardesk"), seed=3, frames=12, beams=32, bins=60)
    try:
        v = SessionViews(s)
        np.testing.assert_allclose(v.pose(5), sonar_poses(s, [5])[5])
        s.commands.push(SetFrameFeatures(5, [(1, 4.0, 0.1), (2, 4.5, -0.1), (3, 5.0, 0.0)]))
        assert v.clicks(5) == [(4.0, 0.1), (4.5, -0.1), (5.0, 0.0)]
        assert v.fan.max_range == s.spec.max_range and 0 < v.fan.half_elevation < np.pi / 4
    finally:
        s.close()


class DriftingViews(FixedViews):
    def __init__(self, poses, sd):
        super().__init__(poses)
        self.sd = sd

    def nav_cov(self, frame):
        return np.diag([self.sd[frame] ** 2] * 3 + [1e-6] * 3)


def test_of_two_equal_views_the_one_the_navigation_drifted_less_from_is_proposed():
    up = pose([0, 0, -1.0], (0, np.radians(-8), 0))
    poses = {0: pose([0, 0, 0]), 50: pose([0.5, 0, 0]), 51: up, 52: up}
    still = FixedViews(poses)                                     # no covariance: the same bound, the better score
    assert _queue(ViewAwareGreedy(t_info=0.5, t_motion_s=2.0, views=still), still).frame == 52
    drifting = DriftingViews(poses, {0: 0.02, 50: 0.03, 51: 0.03, 52: 0.30})   # 30 cm of drift at frame 52
    assert _queue(ViewAwareGreedy(t_info=0.5, t_motion_s=2.0, views=drifting), drifting).frame == 51
