"""Long runs of nearby frames (every informative frame at 20 Hz): the navigation's white error measured on
its own track, and clicks associated with the features clicked a moment before."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sonardesk.core.recon.graph import Click, ReconParams, pose3
from sonardesk.core.recon.nav_jitter import track_jitter
from sonardesk.core.recon.pipeline import associate
from sonardesk.core.recon.sonar_factor import range_bearing
from sonardesk.core.sonar.rotation import rpy_to_matrix

RATE = 20.0
BLOCK = np.array([[0.195, 0.095, 0.0], [0.195, -0.095, 0.0], [-0.195, -0.095, 0.0], [-0.195, 0.095, 0.0]])


def sweeping_track(n: int, seed: int, white_xyz=0.02, white_rpy=np.radians(0.2), drift=0.01):
    """A vehicle circling at 6 m and sweeping its heading 2 degrees a ping (true and navigated poses)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    ang = 0.05 * t
    xyz = np.stack([-6 * np.cos(ang), -6 * np.sin(ang), np.full(n, -1.5) + 0.2 * np.sin(0.7 * t)], 1)
    yaw = ang + np.radians(25) * np.sin(2 * np.pi * t / 4.0)
    rpy = np.stack([np.zeros(n), np.full(n, np.radians(-12)) + np.radians(2) * np.sin(t), yaw], 1)   # block at +-5 deg elevation
    walk = np.cumsum(rng.normal(0, drift / np.sqrt(RATE), (n, 3)), 0)
    nav_xyz = xyz + walk + rng.normal(0, white_xyz, (n, 3))
    nav_rpy = rpy + rng.normal(0, white_rpy, (n, 3))
    return (t * 1e9).astype(np.int64), xyz, rpy, nav_xyz, nav_rpy


def _T(xyz, rpy):
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def test_the_white_error_is_measured_on_the_track_apart_from_its_drift():
    t, xyz, rpy, nxyz, nrpy = sweeping_track(1200, seed=3)
    j = track_jitter(t, nxyz, nrpy)
    assert np.allclose(j.xyz, 0.02, rtol=0.15) and np.allclose(j.rpy, np.radians(0.2), rtol=0.15)
    # the drift alone (1 cm/sqrt(s)) and the heading sweep's own curvature hardly register
    t, xyz, rpy, nxyz, nrpy = sweeping_track(1200, seed=3, white_xyz=0.0, white_rpy=0.0)
    j = track_jitter(t, nxyz, nrpy)
    assert max(j.xyz) < 0.002 and max(j.rpy) < np.radians(0.1)
    assert track_jitter(t[:5], nxyz[:5], nrpy[:5]) is None


def test_a_long_run_of_nearby_frames_keeps_a_block_s_close_corners_apart():
    """A cinder block's corners 1-2 degrees apart, the heading sweeping 2 degrees a ping, navigation
    jittering 2 cm and 0.2 degrees a ping, corners dropping in and out of view: every click of a corner
    ends on one landmark of its own."""
    n = 120
    t, xyz, rpy, nxyz, nrpy = sweeping_track(n, seed=8)
    rng = np.random.default_rng(108)
    poses, clicks, times = {}, [], {}
    for k in range(n):
        T_true = _T(xyz[k], rpy[k])
        poses[k], times[k] = _T(nxyz[k], nrpy[k]), t[k] * 1e-9
        seen = [j for j in range(4) if rng.random() > 0.3]
        if len(seen) < 3:
            seen = [0, 1, 2]
        for j in seen:
            z, _, _ = range_bearing(pose3(T_true), BLOCK[j])
            clicks.append(Click(k, z[0] + rng.normal(0, 0.015), z[1] + rng.normal(0, 0.015 / z[0]), truth=j))
    params = ReconParams(nav_white=(0.02, 0.02, 0.02, *[np.radians(0.2)] * 3))
    associate(poses, clicks, params, times=times)
    by_truth = {}
    for c in clicks:
        by_truth.setdefault(c.truth, []).append(c.landmark)
    owners = {j: max(set(v), key=v.count) for j, v in by_truth.items()}
    right = sum(v.count(owners[j]) for j, v in by_truth.items()) / len(clicks)
    assert len(set(owners.values())) == 4 and right >= 0.98


def test_a_track_prediction_s_jacobians_match_numerical_ones():
    """d(r, theta)/d(pose) of a click moved from an earlier view into a new one, for both poses (GTSAM's
    right perturbation), against central differences."""
    import gtsam
    from sonardesk.core.recon.track_association import track_predictions
    params = ReconParams()
    Tg, Tf = _T([0.1, -0.2, -1.4], [0.02, -0.2, 0.3]), _T([0.2, 0.1, -1.5], [-0.01, -0.18, 0.36])
    c = Click(0, 6.1, np.radians(-12.0))
    elev = {0: (np.radians(3.0), np.radians(1.0))}

    def z(Tg_, Tf_):
        return track_predictions(Tf_, {0: (c, Tg_)}, params, elev)[0].z

    p = track_predictions(Tf, {0: (c, Tg)}, params, elev)[0]
    for which, H in (("g", p.Hg), ("f", p.Hb)):
        num = np.zeros((2, 6))
        for k in range(6):
            d = np.zeros(6)
            d[k] = 1e-6
            base = pose3(Tg if which == "g" else Tf)
            plus, minus = base.retract(d).matrix(), base.retract(-d).matrix()
            zp = z(plus, Tf) if which == "g" else z(Tg, plus)
            zm = z(minus, Tf) if which == "g" else z(Tg, minus)
            num[:, k] = (zp - zm) / 2e-6
        assert np.allclose(H, num, atol=1e-5), which


def test_pairs_already_made_in_a_frame_carry_its_shift_to_the_rest():
    """Three clicks paired by the track stage show the frame's common shift (the drift since the landmarks
    were estimated, here larger than the pose term allows for one click alone); JCBB conditional on them
    pairs the fourth, which alone it would call new."""
    from sonardesk.core.recon.association import jcbb, predict
    T = _T([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    pts = {j: np.array([6.0, -0.6 + 0.4 * j, 0.0]) for j in range(4)}
    R = np.diag([0.02 ** 2, np.radians(0.2) ** 2])
    pose_cov = np.diag([np.radians(0.2) ** 2] * 3 + [0.03 ** 2] * 3)
    preds = {p.landmark: p for p in predict(T, pts, {j: np.eye(3) * 1e-4 for j in pts}, R, pose_cov)}
    shift = np.array([0.0, np.radians(1.5)])                 # every click 1.5 degrees off, as a yaw error would put it
    Z = np.array([preds[j].z + shift for j in range(4)])
    alone, _ = jcbb(Z[3:], [preds[3]], pose_cov=pose_cov)
    assert alone == [None]
    given, _ = jcbb(Z[3:], [preds[3]], pose_cov=pose_cov, fixed=(Z[:3], [preds[j] for j in range(3)]))
    assert given == [3]


@settings(max_examples=40, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(-1.0, 1.0), st.floats(-0.3, 0.3), st.floats(2.0, 20.0), st.floats(-0.25, 0.25))
def test_the_error_split_sums_to_the_error_and_puts_an_arc_slide_in_elevation(roll, yaw, bearing, r, dphi):
    """Range, bearing and elevation parts of a landmark's error are orthogonal (their squares sum to the
    squared error), and a landmark slid along its elevation arc is all elevation error."""
    from sonardesk.core.recon.graph import ray_point
    from sonardesk.core.recon.pipeline import error_in_view
    T = _T([1.0, -2.0, 0.5], [roll, -0.3, yaw])
    truth = ray_point(T, r, bearing, 0.05)
    slid = ray_point(T, r, bearing, 0.05 + dphi)
    e = error_in_view(T, slid, truth)
    assert np.isclose(np.sum(e ** 2), np.sum((slid - truth) ** 2), rtol=1e-9, atol=1e-12)
    assert abs(e[1]) < 1e-9 and abs(e[2]) >= abs(e[0]) - 1e-12
    other = truth + np.array([0.03, -0.02, 0.05])
    assert np.isclose(np.sum(error_in_view(T, other, truth) ** 2), 0.03 ** 2 + 0.02 ** 2 + 0.05 ** 2)
