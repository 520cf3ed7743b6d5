"""Measurements on the imaging plane and the mount and marks commands: what the operator measures and marks
during a dive, checked without a live link."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from sonardesk.core.session import Session


def test_measurements_on_the_imaging_plane():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from sonardesk.core.sonar.measure import distance_bearing, height_from_shadow, polygon_area
    d, b = distance_bearing((10.0, 0.0), (10.0, np.pi / 2))
    assert abs(d - np.sqrt(200)) < 1e-9 and abs(np.degrees(b) - 135) < 1e-9
    # a 2 m square in front of the sonar, its corners given as (r, theta)
    sq = [(np.hypot(x, y), np.arctan2(y, x)) for x, y in ((4, -1), (6, -1), (6, 1), (4, 1))]
    assert abs(polygon_area(sq) - 4.0) < 1e-9
    # a 1 m object seen from 5 m altitude: its shadow on flat ground ends at ground range g2 = g1 * 5 / 4
    a, g1 = 5.0, 20.0
    g2 = g1 * a / (a - 1.0)
    assert abs(height_from_shadow(np.hypot(g1, a), np.hypot(g2, a), a) - 1.0) < 1e-9
    with pytest.raises(ValueError):
        height_from_shadow(10.0, 9.0, 2.0)

    @settings(max_examples=60, deadline=None)
    @given(st.floats(1, 50), st.floats(-1, 1), st.floats(1, 50), st.floats(-1, 1))
    def symmetric(r1, t1, r2, t2):
        d1, _ = distance_bearing((r1, t1), (r2, t2))
        d2, _ = distance_bearing((r2, t2), (r1, t1))
        assert abs(d1 - d2) < 1e-9 and d1 >= 0
    symmetric()


def test_mount_and_marks_from_the_command_line(sim_pool_x, tmp_path):
    import json
    import shutil
    p = tmp_path / "s.sonardesk"
    shutil.copy(sim_pool_x, p)

    def cli(*a):
        return subprocess.run([sys.executable, "-m", "sonardesk.app", *map(str, a)], capture_output=True, text=True,
                              timeout=120)
    r = cli("mount", p, "--tilt", "25", "--offset", "0.4,0,0.2")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)["mounting"]
    assert np.allclose(m["xyz"], [0.4, 0, 0.2]) and abs(m["rpy"][1] + np.radians(25)) < 1e-9
    bad = cli("mount", p, "--offset", "1,2")
    assert bad.returncode == 2 and "--offset '1,2': expected forward,starboard,down" in bad.stderr
    from sonardesk.core.session import AddMark
    with Session.open(p) as s:
        s.commands.push(AddMark(3, 5.0, 0.2, name="anchor", note="chain, 2 m"))
    r = cli("marks", p, "--export", tmp_path / "m.geojson", "--origin", "43.1,5.9")
    assert r.returncode == 0, r.stderr
    gj = json.loads((tmp_path / "m.geojson").read_text())
    lon, lat, up = gj["features"][0]["geometry"]["coordinates"]
    assert abs(lat - 43.1) < 0.01 and abs(lon - 5.9) < 0.01 and "sonardesk_crs" not in gj
    assert gj["features"][0]["properties"]["name"] == "anchor"
    assert cli("marks", p, "--export", tmp_path / "m.txt").returncode == 2
