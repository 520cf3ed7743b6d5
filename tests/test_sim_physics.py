"""The simulator's physics: placement, slant range, shadows, attenuation, speckle law, multipath, determinism."""

from dataclasses import replace

import numpy as np
import pytest

from sonardesk.core.sim.acoustics import AcousticParams, SonarSimulator
from sonardesk.core.sim.mesh import box, ellipsoid
from sonardesk.core.sim.scene import Scene, SceneObject, Seabed
from sonardesk.core.sonar import Mounting, Pose, SonarSpec
from sonardesk.core.sonar.geometry import polar_to_sonar

SPEC = SonarSpec("test-fls", np.radians(60), np.radians(20), 720e3, 1500.0, 15.0, 20.0, 121, 600, 1.0)
CLEAN = AcousticParams(speckle_looks=0, noise_floor=0.0, multipath_gain=0.0, sensitivity_spread=0.0, stave_ripple=0.0,
                       edge_rolloff=0.0, corner_gain=0.0, gain=2000.0)
DEEP = Seabed.flat(500.0, (-100, 100, -100, 100), 10.0)


def _ball(pos, radius=0.06):
    return SceneObject("ball", "target", ellipsoid((radius,) * 3, 6, 8), tuple(pos), reflectivity=5.0)


def _render(objects, seabed=DEEP, params=CLEAN, spec=SPEC, mounting=Mounting(), pose=Pose(0, (0, 0, 5.0))):
    sim = SonarSimulator(Scene(seabed, objects), spec, mounting, params, seed=1)
    img, truth = sim.render(0.0, pose)
    return sim, img.astype(float), truth


@pytest.mark.parametrize("r,theta", [(6.0, 0.0), (9.5, np.radians(17)), (12.0, np.radians(-24))])
def test_point_target_lands_at_its_range_and_bearing(r, theta):
    p = polar_to_sonar(r, theta, 0.0) + [0, 0, 5.0]
    sim, img, _ = _render([_ball(p)])
    bi, be = np.unravel_index(np.argmax(img), img.shape)
    # the front of the ball faces the sonar: its echo is at r - radius
    assert sim.ranges[bi] == pytest.approx(r - 0.06, abs=2 * sim.dr)
    assert sim.bearings[be] == pytest.approx(theta, abs=np.radians(1.0))


def test_target_above_the_plane_is_imaged_at_slant_range():
    r, phi = 10.0, np.radians(-8)           # 8 deg above the imaging plane, inside the 20 deg aperture
    p = polar_to_sonar(r, 0.0, phi) + [0, 0, 5.0]
    sim, img, _ = _render([_ball(p)])
    bi = np.unravel_index(np.argmax(img), img.shape)[0]
    assert sim.ranges[bi] == pytest.approx(r - 0.06, abs=1.5 * sim.dr)
    horizontal = r * np.cos(phi) - 0.06
    assert abs(sim.ranges[bi] - horizontal) > 3 * sim.dr      # not the horizontal distance
    # outside the aperture it fades: the elevation beam pattern
    p_out = polar_to_sonar(r, 0.0, np.radians(-25)) + [0, 0, 5.0]
    _, img_out, _ = _render([_ball(p_out)])
    assert img_out.max() < 0.05 * img.max()


def test_objects_cast_acoustic_shadows_on_the_seabed():
    bed = Seabed.flat(3.0, (-40, 40, -40, 40), 1.0, reflectivity=0.8)
    m = Mounting((0, 0, 0), (0, np.radians(-20), 0))
    block = SceneObject("block", "box", box((0.6, 0.6, 0.6), (0, 0, -0.3)), (5.0, 0.0, 3.0), reflectivity=2.0)
    sim, img, _ = _render([block], bed, mounting=m, pose=Pose(0, (0, 0, 1.0)))
    centre = np.argmin(np.abs(sim.bearings))
    behind = (sim.ranges > 5.6) & (sim.ranges < 6.5)
    aside = np.abs(sim.bearings) > np.radians(15)
    assert img[behind][:, centre - 1:centre + 2].mean() < 0.1 * img[behind][:, aside].mean()
    front = (sim.ranges > 4.2) & (sim.ranges < 4.9)
    assert img[front][:, centre].max() > img[front][:, aside].mean()


def test_attenuation_grows_with_range():
    sim = SonarSimulator(Scene(DEEP, []), SPEC, Mounting(), CLEAN)
    loss = sim.loss(np.array([2.0, 5.0, 10.0, 14.0]))
    assert np.all(np.diff(loss) < 0)
    peaks = []
    for r in (4.0, 8.0, 13.0):
        _, img, _ = _render([_ball(polar_to_sonar(r, 0.0, 0.0) + [0, 0, 5.0])])
        peaks.append(img.max())
    assert peaks[0] > peaks[1] > peaks[2]
    # absorption alone: more dB per metre, weaker far echoes
    far = replace(CLEAN, absorption_db_per_m=1.0)
    _, img_abs, _ = _render([_ball(polar_to_sonar(13.0, 0.0, 0.0) + [0, 0, 5.0])], params=far)
    assert img_abs.max() < peaks[2]


@pytest.mark.parametrize("looks", [1.0, 4.0])
def test_speckle_follows_the_gamma_law(looks):
    bed = Seabed.flat(3.0, (-40, 40, -40, 40), 1.0, reflectivity=0.8)
    m = Mounting((0, 0, 0), (0, np.radians(-20), 0))
    pose = Pose(0, (0, 0, 1.0))
    _, clean, _ = _render([], bed, replace(CLEAN, gain=2e7), mounting=m, pose=pose)
    _, speck, _ = _render([], bed, replace(CLEAN, gain=2e7, speckle_looks=looks), mounting=m, pose=pose)
    ok = (clean > 200) & (clean < 4000)
    ratio = speck[ok] / clean[ok]
    assert ok.sum() > 5000
    assert ratio.mean() == pytest.approx(1.0, abs=0.05)
    assert ratio.var() == pytest.approx(1.0 / looks, rel=0.12)


@pytest.mark.parametrize("sigma", [0.0, 1.0, 1.5])
def test_coherent_speckle_has_the_grain_of_its_point_spread(sigma):
    """Intensity of a Gaussian-smoothed circular complex Gaussian field: unit mean, exponential (variance 1
    per look), lag-k correlation exp(-k^2 / (2 sigma^2)) along the smoothed axis, none across the other."""
    from sonardesk.core.sim.receiver import coherent_speckle
    S = coherent_speckle(np.random.default_rng(5), (600, 400), 1.0, sigma, 0.0)
    z = (S - S.mean()) / S.std()
    lag_r = float((z[1:] * z[:-1]).mean())
    lag_b = float((z[:, 1:] * z[:, :-1]).mean())
    assert S.mean() == pytest.approx(1.0, abs=1e-4) and S.var() == pytest.approx(1.0, rel=0.1)
    assert lag_r == pytest.approx(np.exp(-1 / (2 * sigma ** 2)) if sigma else 0.0, abs=0.03)
    assert abs(lag_b) < 0.03
    S4 = coherent_speckle(np.random.default_rng(6), (300, 300), 4.0, sigma, sigma)
    assert S4.var() == pytest.approx(0.25, rel=0.15)


def test_rician_speckle_is_smoother_where_the_echo_is_strong():
    """With a coherent share k, a cell of level L is a constant phasor plus the random sum, coherent-to-
    diffuse ratio K = k L: unit mean at every level, intensity variance (1 + 2K) / (1 + K)^2 (Goodman's
    Rician law), and k = 0 is the fully developed law draw for draw."""
    from sonardesk.core.sim.receiver import coherent_speckle
    level = np.repeat([[0.0], [1.0], [4.0]], 400, axis=0) * np.ones((1, 300))
    S = coherent_speckle(np.random.default_rng(7), level.shape, 1.0, 0.8, 0.5, level, 0.5)
    for rows, L in ((slice(0, 400), 0.0), (slice(400, 800), 1.0), (slice(800, 1200), 4.0)):
        K = 0.5 * L
        assert S[rows].mean() == pytest.approx(1.0, abs=0.03)
        assert S[rows].var() == pytest.approx((1 + 2 * K) / (1 + K) ** 2, rel=0.12)
    same = coherent_speckle(np.random.default_rng(8), (50, 40), 1.0, 0.8, 0.5)
    assert np.array_equal(same, coherent_speckle(np.random.default_rng(8), (50, 40), 1.0, 0.8, 0.5, np.ones((50, 40)), 0.0))


@pytest.mark.parametrize("level_db", [-30.0, -20.0])
def test_crosstalk_leaks_a_return_into_the_other_beams_at_its_range(level_db):
    """A point return leaks 10**(L/10) / d of its energy into the beam d away at its own range, on both
    sides; other ranges get nothing; through the simulator, a ball's range row rises in far beams."""
    from sonardesk.core.sim.receiver import add_crosstalk
    E = np.zeros((5, 90), np.float32)
    E[2, 30] = 1.0
    out = add_crosstalk(E, level_db)
    a = 10 ** (level_db / 10)
    assert out[2, 30] == pytest.approx(1.0, abs=1e-5)
    for d in (1, 2, 7, 29):
        assert out[2, 30 + d] == pytest.approx(a / d, rel=1e-3) and out[2, 30 - d] == pytest.approx(a / d, rel=1e-3)
    assert out[2, 89] == pytest.approx(a / 59, rel=1e-3)
    assert np.abs(np.delete(out, 2, axis=0)).max() < 1e-6
    p = polar_to_sonar(8.0, 0.0, 0.0) + [0, 0, 5.0]           # through the simulator, at a level 16-bit shows
    _, off, _ = _render([_ball(p)], params=replace(CLEAN, gain=1e5))
    _, on, _ = _render([_ball(p)], params=replace(CLEAN, gain=1e5, crosstalk_db=-15.0))
    bi, be = np.unravel_index(np.argmax(off), off.shape)
    far = np.abs(np.arange(off.shape[1]) - be) >= 30
    assert off[bi, far].max() == 0 and on[bi, far].mean() > 0.3 * 10 ** -1.5 / 45 * off[bi, be]
    assert np.array_equal(on[bi + 40], off[bi + 40])


def test_interference_common_to_all_beams_lights_whole_range_rows():
    """row_gain_db: one gain per range bin and ping, the same in every beam, log-normal with that spread in
    dB (smoothed over the pulse, then renormalised)."""
    bed = Seabed.flat(3.0, (-40, 40, -40, 40), 1.0, reflectivity=0.8)
    m = Mounting((0, 0, 0), (0, np.radians(-20), 0))
    pose = Pose(0, (0, 0, 1.0))
    _, clean, _ = _render([], bed, replace(CLEAN, gain=2e7), mounting=m, pose=pose)
    _, rows, _ = _render([], bed, replace(CLEAN, gain=2e7, row_gain_db=2.0), mounting=m, pose=pose)
    ok = clean > 200
    lit = ok.sum(1) > 60
    db = 10 * np.log10(np.where(ok, rows, 1.0) / np.where(ok, clean, 1.0))
    per_row = np.array([d[o].mean() for d, o in zip(db[lit], ok[lit])])
    spread_in_row = np.array([d[o].std() for d, o in zip(db[lit], ok[lit])])
    assert lit.sum() > 100 and np.median(spread_in_row) < 0.05        # the same gain across a row
    assert per_row.std() == pytest.approx(2.0, rel=0.2)               # rows differ by ~2 dB


def test_multipath_ghost_lies_beyond_the_object():
    depth = 3.0
    obj_pos = polar_to_sonar(8.0, 0.0, 0.0) + [0, 0, depth]
    params = replace(CLEAN, multipath_gain=0.5)
    sim, img, _ = _render([_ball(obj_pos, 0.1)], params=params, pose=Pose(0, (0, 0, depth)))
    col = img[:, np.argmin(np.abs(sim.bearings))]
    direct = sim.ranges[np.argmax(col)]
    sonar_mirror = np.array([0, 0, -depth])
    expected = (8.0 - 0.1 + np.linalg.norm(obj_pos - sonar_mirror)) / 2
    ghost_zone = (sim.ranges > direct + 0.3)
    g = np.argmax(np.where(ghost_zone, col, 0))
    assert sim.ranges[g] == pytest.approx(expected, abs=0.1)
    assert 0 < col[g] < col.max()
    _, img0, _ = _render([_ball(obj_pos, 0.1)], pose=Pose(0, (0, 0, depth)))
    assert img0[:, np.argmin(np.abs(sim.bearings))][ghost_zone].max() < 0.01 * col[g]


def test_specular_faces_return_only_at_corners():
    """A smooth flat plate seen obliquely is dark except its corners (Fig. 8i of the paper)."""
    bed = DEEP
    plate_mesh = box((1.2, 1.2, 0.05))
    corners = np.array([[0.6, 0.6, 0], [0.6, -0.6, 0], [-0.6, -0.6, 0], [-0.6, 0.6, 0]])
    pos = (8.0, 0.0, 6.2)   # below the sonar plane: seen at ~8.5 deg grazing
    mk = lambda spec: SceneObject("plate", "plate", plate_mesh, pos, 0.3, reflectivity=2.0, specular=spec, features=corners)
    p = replace(CLEAN, corner_gain=0.004)
    _, diffuse, _ = _render([mk(False)], bed, p)
    _, smooth, truth = _render([mk(True)], bed, p)
    mask = diffuse > 0.05 * diffuse.max()
    assert smooth[mask].sum() < 0.5 * diffuse[mask].sum()
    vis = [f for f in truth.features if f["visible"]]
    assert len(vis) >= 2


def test_same_seed_same_bytes_and_different_seed_differs(tmp_path):
    from sonardesk.core.sim import simulate
    a = simulate("bay-cinder", tmp_path / "a.sonardesk", seed=5, frames=3, beams=32, bins=64)
    b = simulate("bay-cinder", tmp_path / "b.sonardesk", seed=5, frames=3, beams=32, bins=64)
    c = simulate("bay-cinder", tmp_path / "c.sonardesk", seed=6, frames=3, beams=32, bins=64)
    for i in range(3):
        assert a.frames[i].intensity.tobytes() == b.frames[i].intensity.tobytes()
    assert a.frames[0].intensity.tobytes() != c.frames[0].intensity.tobytes()
    assert np.array_equal(a.nav.xyz, b.nav.xyz)
    for s in (a, b, c):
        s.close()


def test_simulated_session_has_ground_truth_apart_from_labels(sim_pool_x):
    from sonardesk.core.session import Session
    from sonardesk.core.session.ground_truth import GroundTruth
    with Session.open(sim_pool_x) as s:
        gt = GroundTruth(s)
        inf = gt.informative()
        assert inf.shape == (40,) and set(np.unique(inf)) <= {0, 1}
        f = gt.frame(10)
        assert f["mask"].shape == (128, 64)
        assert len(f["features"]) == 5 and {"r", "theta", "xyz", "visible"} <= set(f["features"][0])
        assert s.frame_labels() == {} and s.store.count("segment_labels") == 0   # operator tables untouched
        assert len(s.nav_truth()) == 40 and not np.allclose(s.nav_truth().xyz, s.nav.xyz)   # nav has noise
        frame = s.frames[10]
        # a Gemini writes 8-bit log-compressed samples, and so does its simulated dive (recording.py)
        assert frame.intensity.dtype == np.uint8 and s.store.get_json("scenario")["recording"]["kind"] == "PowerLawChain"
        # visible features sit on bright pixels of the frame
        for feat in f["features"]:
            if feat["visible"]:
                bi = int(np.argmin(np.abs(frame.ranges - feat["r"])))
                be = int(np.argmin(np.abs(frame.bearings - feat["theta"])))
                patch = frame.intensity[max(bi - 3, 0):bi + 4, max(be - 2, 0):be + 3].astype(float)
                assert patch.max() > np.percentile(frame.intensity, 95)


def test_each_sonar_stores_its_pings_as_its_software_writes_them(tmp_path):
    """Gemini (and ARIS) dives: 8-bit samples, the 0.17th power of the same dive's 16-bit linear counts with
    the frame's 99.8th percentile written at level 212, as the real ARIS pictures are (recording.py); stop
    27's chain stretched it to 255. A BlueView P900 keeps 16-bit linear counts."""
    from sonardesk.core.sim import simulate
    kw = dict(seed=4, frames=2, beams=48, bins=96)
    with simulate("pool-x", tmp_path / "n.sonardesk", **kw) as n, \
            simulate("pool-x", tmp_path / "l.sonardesk", recording="linear16", **kw) as lin, \
            simulate("pool-x", tmp_path / "f.sonardesk", recording="full-scale", **kw) as fs:
        a, b, c = n.frames[1].intensity, lin.frames[1].intensity, fs.frames[1].intensity
        assert a.dtype == np.uint8 and b.dtype == np.uint16 and c.dtype == np.uint8
        ok = (b > 0) & (a > 5) & (a < 250)
        assert ok.sum() > 1000 and np.corrcoef(b[ok] ** 0.17, a[ok])[0, 1] > 0.97
        assert np.percentile(a, 99.8) == pytest.approx(212, abs=3) and (a == 255).mean() < 0.001
        assert (c == 255).mean() == pytest.approx(0.002, abs=0.002)        # stop 27's: the top 0.2 % saturates
        assert n.store.get_json("scenario")["recording"]["hi_level"] == 212
    with simulate("marina", tmp_path / "m.sonardesk", seed=1, frames=1, beams=48, bins=96) as m:
        assert m.frames[0].intensity.dtype == np.uint16
    with pytest.raises(ValueError, match="unknown recording"):
        simulate("pool-x", tmp_path / "x.sonardesk", frames=1, beams=16, bins=32, recording="mp3")


def test_a_sonar_fitted_to_real_pictures_takes_its_fitted_acoustics_and_the_others_keep_theirs(tmp_path):
    """The Gemini and ARIS dives take the acoustics fitted to the real ARIS pictures (fitted.py: grain,
    Rician share, crosstalk, rows) over the scenario's own; "plain" keeps the scenario's; a P900 dive, with
    no fit, renders the same either way."""
    from sonardesk.core.sim import simulate
    from sonardesk.core.sim.fitted import ARIS_FITTED
    kw = dict(seed=5, frames=2, beams=48, bins=96, recording="linear16")
    with simulate("bay-cinder", tmp_path / "f.sonardesk", **kw) as f, \
            simulate("bay-cinder", tmp_path / "p.sonardesk", acoustics="plain", **kw) as p:
        fp, pp = f.store.get_json("scenario")["params"], p.store.get_json("scenario")["params"]
        assert all(fp[k] == v for k, v in ARIS_FITTED.items()) and pp["crosstalk_db"] is None
        assert fp["noise_floor"] == pp["noise_floor"] == 2.5e-4          # the scenario's own stays
        assert not np.array_equal(f.frames[1].intensity, p.frames[1].intensity)
    with simulate("marina", tmp_path / "mf.sonardesk", **kw) as mf, \
            simulate("marina", tmp_path / "mp.sonardesk", acoustics="plain", **kw) as mp:
        assert np.array_equal(mf.frames[1].intensity, mp.frames[1].intensity)
    with pytest.raises(ValueError, match="unknown acoustics"):
        simulate("pool-x", tmp_path / "x.sonardesk", frames=1, beams=16, bins=32, acoustics="loud")


@pytest.mark.parametrize("name", ["pool-multi", "marina", "oilfield"])
def test_every_scenario_renders(tmp_path, name):
    from sonardesk.core.sim import simulate
    with simulate(name, tmp_path / f"{name}.sonardesk", seed=1, frames=2, beams=48, bins=96) as s:
        assert len(s) == 2 and s.frames[1].intensity.max() > 0
