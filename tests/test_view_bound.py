"""The views' Cramer-Rao bound (core/recon/view_bound.py): its information is that of the (r, theta) model,
and it says what a sonar cannot see from one view and what a change of elevation viewpoint adds."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sonardesk.core.recon.view_bound import click_information, views_bound_cm2
from sonardesk.core.sonar.geometry import polar_to_sonar, sonar_to_polar
from sonardesk.core.sonar.rotation import rpy_to_matrix


def pose(xyz, rpy) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(*rpy)
    T[:3, 3] = xyz
    return T


@settings(max_examples=40, deadline=None)
@given(st.floats(2.0, 20.0), st.floats(-0.6, 0.6), st.floats(-0.25, 0.25),
       st.lists(st.floats(-0.5, 0.5), min_size=6, max_size=6))
def test_click_information_is_that_of_the_range_bearing_model(r, theta, phi, m):
    """J^T W J with J the central-difference Jacobian of (r, theta) of the world point in the sonar frame."""
    T = pose([10 * m[0], 10 * m[1], m[2]], m[3:])
    pw = T[:3, :3] @ polar_to_sonar(r, theta, phi).ravel() + T[:3, 3]

    def rb(p):
        s = T[:3, :3].T @ (p - T[:3, 3])
        rr, th, _ = sonar_to_polar(s[None])
        return np.array([float(np.ravel(rr)[0]), float(np.ravel(th)[0])])
    h = 1e-6
    J = np.stack([(rb(pw + h * e) - rb(pw - h * e)) / (2 * h) for e in np.eye(3)], 1)
    sigma = 0.015
    W = np.diag([sigma ** -2, (sigma / r) ** -2])
    np.testing.assert_allclose(click_information(T, pw, sigma), J.T @ W @ J, rtol=1e-4, atol=1e-3)


def test_one_view_leaves_elevation_to_the_aperture_and_a_pitched_view_pins_it():
    sigma, aperture = 0.015, np.radians(20)
    T0 = pose([0, 0, 0], [0, 0, 0])
    seen = {0: {"a": (8.0, 0.1, 0.05)}}
    assert views_bound_cm2({0: T0}, seen, [0], sigma) == np.inf          # an arc, not a point
    one = views_bound_cm2({0: T0}, seen, [0], sigma, aperture)
    prior = 1e4 * (8.0 * aperture) ** 2 / 12                          # uniform elevation over the aperture
    assert prior < one < 1.01 * prior                                 # plus the clicks' small range and bearing
    # the same view again (a vehicle that did not move) adds range and bearing, never elevation
    pw = T0[:3, :3] @ polar_to_sonar(8.0, 0.1, 0.05).ravel()
    s1 = T0[:3, :3].T @ pw
    r1, t1, p1 = (float(np.ravel(v)[0]) for v in sonar_to_polar(s1[None]))
    seen[1] = {"a": (r1, t1, p1)}
    same = views_bound_cm2({0: T0, 1: T0}, seen, [0, 1], sigma, aperture)
    assert same > 0.9 * one
    # a view from 1 m higher and pitched down sees the point's elevation as range and bearing change
    T2 = pose([0, 0, 1.0], [0, np.radians(7), 0])
    s2 = T2[:3, :3].T @ (pw - T2[:3, 3])
    r2, t2, p2 = (float(np.ravel(v)[0]) for v in sonar_to_polar(s2[None]))
    seen[2] = {"a": (r2, t2, p2)}
    pitched = views_bound_cm2({0: T0, 2: T2}, seen, [0, 2], sigma, aperture)
    assert pitched < 0.05 * one
