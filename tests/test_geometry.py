"""Geometry round trips (hypothesis), non-uniform bearings, fan remap placement, sonar -> world."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sonardesk.core.sonar import FanGeometry, Mounting, Pose, polar_to_sonar, sonar_to_polar, sonar_to_world
from sonardesk.core.sonar.geometry import world_to_sonar
from sonardesk.core.sonar.rotation import matrix_to_rpy, rpy_to_matrix

finite = dict(allow_nan=False, allow_infinity=False)


@given(st.floats(0.1, 200, **finite), st.floats(-1.5, 1.5, **finite), st.floats(-1.2, 1.2, **finite))
def test_polar_round_trip(r, theta, phi):
    p = polar_to_sonar(r, theta, phi)
    r2, th2, ph2 = sonar_to_polar(p)
    assert np.allclose([r2, th2, ph2], [r, theta, phi], atol=1e-9)


def test_elevation_is_lost_in_the_image():
    """Points differing only in elevation image to the same (r, theta) (Fig. 3 of the paper)."""
    pts = polar_to_sonar(10.0, 0.3, np.radians([-10, 0, 10]))
    r, th, _ = sonar_to_polar(pts)
    assert np.allclose(r, 10.0) and np.allclose(th, 0.3)


@given(st.floats(-3, 3, **finite), st.floats(-1.4, 1.4, **finite), st.floats(-3, 3, **finite))
def test_rpy_round_trip(r, p, y):
    R = rpy_to_matrix(r, p, y)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.allclose(rpy_to_matrix(*matrix_to_rpy(R)), R, atol=1e-9)


@given(st.lists(st.floats(-20, 20, **finite), min_size=3, max_size=3),
       st.lists(st.floats(-0.5, 0.5, **finite), min_size=3, max_size=3),
       st.lists(st.floats(-1, 1, **finite), min_size=3, max_size=3))
def test_sonar_world_round_trip(xyz, rpy, mount_rpy):
    pose = Pose(0, tuple(xyz), tuple(rpy))
    m = Mounting((0.5, 0.0, 0.2), tuple(mount_rpy))
    pts = np.array([[3.0, 1.0, 0.5], [10.0, -2.0, 1.0]])
    assert np.allclose(world_to_sonar(sonar_to_world(pts, pose, m), pose, m), pts, atol=1e-9)


def test_tilted_sonar_points_down():
    """A sonar pitched down 20 deg sees its boresight go deeper (z down) in the world."""
    m = Mounting((0, 0, 0), (0, np.radians(-20), 0))
    w = sonar_to_world(np.array([10.0, 0, 0]), Pose(0), m)
    assert w[2] == pytest.approx(10 * np.sin(np.radians(20)))
    assert w[0] == pytest.approx(10 * np.cos(np.radians(20)))


def _nonuniform_bearings(n=96, half=np.radians(60)):
    u = np.linspace(-1, 1, n)
    return half * np.sign(u) * np.abs(u) ** 1.3   # denser in the centre, like Oculus/ARIS lenses


@settings(max_examples=60, deadline=None)
@given(st.floats(0, 1, **finite), st.floats(0, 1, **finite))
def test_pixel_polar_round_trip(a, b):
    bearings = _nonuniform_bearings()
    ranges = np.linspace(1.0, 30.0, 200)
    g = FanGeometry.fit(bearings, ranges, 200_000)
    r = 1.0 + a * 29.0
    th = bearings[0] + b * (bearings[-1] - bearings[0])
    u, v = g.polar_to_pixel(r, th)
    r2, th2 = g.pixel_to_polar(u, v)
    assert r2 == pytest.approx(r, abs=1e-9) and th2 == pytest.approx(th, abs=1e-9)


def test_remap_places_a_bright_cell_where_geometry_says():
    """A single bright (bin, beam) lands at the fan pixel of its (r, theta), with non-uniform bearings."""
    bearings = _nonuniform_bearings(128)
    ranges = np.linspace(0.5, 20.0, 300)
    g = FanGeometry.fit(bearings, ranges, 400_000)
    for bi, be in [(150, 20), (250, 64), (60, 110)]:
        img = np.zeros((300, 128), np.uint16)
        img[bi - 1:bi + 2, be - 1:be + 2] = 60000
        fan = g.remap(img)
        vv, uu = np.nonzero(fan > 30000)
        eu, ev = g.polar_to_pixel(ranges[bi], bearings[be])
        assert abs(uu.mean() - eu) <= 1.0 and abs(vv.mean() - ev) <= 1.0
        assert fan.dtype == np.uint16


def test_remap_respects_pixel_budget_and_outside_is_zero():
    b = np.linspace(-np.radians(65), np.radians(65), 512)
    r = np.linspace(1, 40, 1500)
    g = FanGeometry.fit(b, r, 1_500_000)
    assert g.width * g.height <= 1_500_000
    fan = g.remap(np.full((1500, 512), 200, np.uint8))
    assert fan[~g.valid_mask].max() == 0
    assert np.median(fan[g.valid_mask]) == 200
    small = FanGeometry.fit(b, r, width=300, height=200)
    assert small.width <= 300 and small.height <= 200


def test_polar_to_index_uses_the_real_axes():
    bearings = _nonuniform_bearings(64)
    ranges = np.linspace(2.0, 12.0, 100)  # does not start at 0
    g = FanGeometry.fit(bearings, ranges, 100_000)
    bi, be = g.polar_to_index(ranges[37], bearings[11])
    assert bi[0] == pytest.approx(37) and be[0] == pytest.approx(11)
    out_bi, _ = g.polar_to_index(1.0, 0.0)
    assert np.isnan(out_bi[0])


def test_banded_remap_equals_one_full_remap():
    import cv2
    b = np.linspace(-np.radians(65), np.radians(65), 200)
    r = np.linspace(1, 30, 400)
    g = FanGeometry.fit(b, r, 300_000)
    m1, m2 = g.maps()
    polar = np.random.default_rng(0).integers(0, 60000, (400, 200)).astype(np.uint16)
    full = cv2.remap(polar, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    assert np.array_equal(g.remap(polar), full)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(1, 40), min_size=1, max_size=12), st.booleans(), st.integers(0, 11))
def test_appending_navigation_equals_building_it_whole(chunks, with_cov, fork_at):
    """NavTrack.appended (a live dive's track, grown in place) gives the same track as building it from
    all samples; an older view keeps its samples, and appending to it again never touches a newer one."""
    from sonardesk.core.sonar.nav import NavTrack
    rng = np.random.default_rng(len(chunks))
    n = sum(chunks)
    t = np.cumsum(rng.integers(1, 10**8, n)).astype(np.int64)
    xyz, rpy = rng.normal(size=(n, 3)), rng.uniform(-3, 3, (n, 3))
    cov = rng.normal(size=(n, 6, 6)) if with_cov else None
    track, views, k = NavTrack(t[:0], xyz[:0], rpy[:0], None if cov is None else cov[:0]), [], 0
    for c in chunks:
        track = track.appended(t[k:k + c], xyz[k:k + c], rpy[k:k + c], None if cov is None else cov[k:k + c])
        k += c
        views.append((track, k))
    whole = NavTrack(t, xyz, rpy, cov)
    assert np.array_equal(track.t_ns, whole.t_ns) and np.array_equal(track.xyz, whole.xyz)
    assert np.array_equal(track.rpy, whole.rpy) and (cov is None) == (track.cov is None)
    if cov is not None:
        assert np.array_equal(track.cov, whole.cov)
        sym = 0.5 * (cov + cov.transpose(0, 2, 1))          # kept as float32 upper triangles, 84 B a sample
        assert np.allclose(whole.cov, sym, rtol=1e-6, atol=1e-6) and whole._cov.nbytes == 84 * n
        assert np.array_equal(track.cov_at(n // 3), whole.cov[n // 3]) and np.array_equal(track.cov_at(-1), whole.cov[-1])
    old, m = views[min(fork_at, len(views) - 1)]
    forked = old.appended(t[-1:] + 10**9 + np.arange(3), np.ones((3, 3)), np.zeros((3, 3)),
                          None if cov is None else np.zeros((3, 6, 6)))
    assert np.array_equal(forked.t_ns[:m], t[:m]) and len(forked) == m + 3
    assert np.array_equal(track.t_ns, t) and np.array_equal(track.xyz, xyz)        # the newest view untouched
    assert np.array_equal(old.t_ns, t[:m])
    p = track.pose_at(int(t[n // 2]))
    assert np.allclose(p.xyz, xyz[n // 2])
    with pytest.raises(ValueError):
        track.appended(t[:1], xyz[:1], rpy[:1], None if cov is None else cov[:1])     # not later than the last


angle = st.floats(-3.1, 3.1)


@given(st.tuples(angle, st.floats(-1.4, 1.4), angle), st.tuples(angle, st.floats(-1.4, 1.4), angle), st.floats(0, 1))
@settings(max_examples=200, deadline=None)
def test_the_live_attitude_slerp_equals_scipys(a, b, f):
    """The per-ping HUD path interpolates attitude without scipy's objects; it must give scipy's answer."""
    from scipy.spatial.transform import Rotation, Slerp
    from sonardesk.core.sonar.rotation import slerp_rpy
    want = Slerp([0.0, 1.0], Rotation.from_euler("ZYX", [a[::-1], b[::-1]]))([f])
    got = slerp_rpy(np.array([a]), np.array([b]), np.array([f]))
    assert np.allclose(rpy_to_matrix(*got[0]), want.as_matrix()[0], atol=1e-9)


def test_a_pose_between_two_samples_of_a_long_track_is_slerped_as_the_whole_track_does():
    from sonardesk.core.sonar.nav import NavTrack
    rng = np.random.default_rng(3)
    n = 200
    t = np.arange(n, dtype=np.int64) * 50_000_000
    rpy = np.cumsum(rng.normal(0, 0.05, (n, 3)), axis=0)
    rpy[:, 1] = np.clip(rpy[:, 1], -1.2, 1.2)
    track = NavTrack(t, rng.normal(size=(n, 3)), rpy)
    times = (int(t[5]) + 12_345_678, int(t[-2]) + 49_000_000, int(t[-1]) + 10**9, int(t[0]) - 10**9, int(t[7]))
    fast = [track.pose_at(ti) for ti in times]           # two-sample path (no interpolator built yet)
    assert track._slerp is None
    for ti, p in zip(times, fast):
        whole = track._rotations()([np.clip(float(ti), t[0], t[-1])]).as_matrix()[0]    # the whole track's Slerp
        assert np.allclose(rpy_to_matrix(*p.rpy), whole, atol=1e-9)
