"""The realism measurement (core/sim/realism.py): it must tell real from real apart no better than chance,
see the simulator's present differences, and run from the CLI."""

import json

import numpy as np
import pytest

from conftest import DATA
from sonardesk.core.sim.realism import compare, read_real_fans, sample_patches

WT = DATA / "watertank-fls"


@pytest.fixture(scope="module")
def real():
    if not WT.exists():
        pytest.skip("shared watertank data not present")
    return read_real_fans(WT, 16)


def test_real_against_real_is_chance_and_statistics_agree(real):
    r = compare(real[0::2], real[1::2], per_frame=16, cnn_epochs=3)
    assert 0.3 <= r["auc_patch_statistics"] <= 0.75 and 0.3 <= r["auc_cnn"] <= 0.8, r
    assert r["statistics"]["speckle_range_px"]["relative_difference"] == pytest.approx(0, abs=0.2)
    assert r["floor_histogram_ks"] < 0.2


def test_patches_lie_inside_the_fan(real):
    P, g = sample_patches(real[:3], 10, np.random.default_rng(0))
    assert P.shape[1:] == (32, 32) and len(P) == len(g) == 30
    assert (P > 0).mean() > 0.99                     # the fan's outside is 0 in these pictures


def test_cli_measures_the_simulator(real, capsys):
    from sonardesk.app.cli import main
    assert main(["simulate", "realism", "--real", str(WT), "--frames", "6"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["frames"] == {"real": 6, "simulated": 6}
    assert 0.0 <= r["auc_patch_statistics"] <= 1.0 and 0.0 <= r["auc_cnn"] <= 1.0
    assert r["picture_layout"]["kind"] == "real" and r["picture_layout"]["aspect"] == pytest.approx(0.81, abs=0.02)
    assert set(r["statistics"]) == {"floor_mean", "speckle_range_px", "speckle_bearing_px", "texture_range_px",
                                    "texture_bearing_px", "object_floor_contrast", "banding", "row_streaks",
                                    "crosstalk_excess", "texture_by_level"}
    assert r["eight_bit_chain"] == {"kind": "PowerLawChain", "gamma": 0.17, "hi_pct": 99.8, "lo_pct": 0.0, "hi_level": 212.0}
    assert r["picture_layout"]["beams"] == "wedges" and r["speckle_grain"] == [0.5, 0.5]
    assert main(["simulate", "realism", "--real", str(WT), "--frames", "6", "--chain", "log"]) == 0
    p = json.loads(capsys.readouterr().out)
    assert p["eight_bit_chain"] == {"kind": "EightBitChain", "floor_pct": 1.0, "dynamic_db": 40.0}
    assert main(["simulate", "realism", "--real", str(WT), "--frames", "6", "--layout", "square"]) == 0
    assert json.loads(capsys.readouterr().out)["picture_layout"] == "square"
    assert main(["simulate", "realism", "--real", str(WT), "--frames", "6", "--draw-beams", "bilinear"]) == 0
    p = json.loads(capsys.readouterr().out)
    assert p["picture_layout"]["beams"] == "bilinear" and p["speckle_grain"] == [0.8, 0.5] and p["acoustics_overridden"] == {}
    assert r["debris"] == "shots" and r["shots"] == 0.5 and r["object_gain"] == 3.0
    assert main(["simulate", "realism", "--real", str(WT), "--frames", "6", "--coherent-share", "0.5",
                 "--debris", "three"]) == 0
    p = json.loads(capsys.readouterr().out)
    assert p["acoustics_overridden"] == {"coherent_share": 0.5} and p["debris"] == "three" and p["shots"] is None
    assert p["object_gain"] == 1.0
    assert main(["simulate", "realism", "--real", str(WT), "--frames", "6", "--seeds", "2", "--seed", "3"]) == 0
    p = json.loads(capsys.readouterr().out)
    assert p["seeds"] == [3, 4] and [q["seed"] for q in p["runs"]] == [3, 4]
    aucs = [q["auc_cnn"] for q in p["runs"]]
    assert p["median"]["auc_cnn"] == pytest.approx(float(np.median(aucs))) and "range_profile" not in p["runs"][0]
    assert main(["simulate", "realism", "--real", str(WT), "--seeds", "0"]) == 2
    assert "--seeds must be 1 or more" in capsys.readouterr().err


def test_simulated_pictures_are_drawn_in_the_real_pictures_layout(real):
    """The watertank pictures are the 30 degree fan resized unevenly (a column 1.24 times a row's metres):
    a simulated ping drawn in their layout has their wedge (apex, radii, aspect as the importer detects
    them), where drawn with square pixels it is 375 rows tall in the same 480 x 320 frame."""
    from sonardesk.core.io.fan_images import detect_fan, with_user_geometry
    from sonardesk.core.sim.tank import display_fan, simulated_tank_pings, tank_layout
    layout = tank_layout(real)
    pings, g = simulated_tank_pings(1, 0, size=(real[0].shape[1], real[0].shape[0]))
    drawn = display_fan(pings[0], g, layout=layout)
    square = display_fan(pings[0], g)
    want, got = (with_user_geometry(detect_fan(p), 30, None) for p in (np.max(real, 0), drawn))
    assert drawn.shape == real[0].shape and square.shape[0] < 0.8 * drawn.shape[0]
    assert got.aspect == pytest.approx(want.aspect, abs=0.02)
    assert got.apex_v == pytest.approx(want.apex_v, rel=0.02) and got.r_max_px == pytest.approx(want.r_max_px, rel=0.02)
    assert got.r_min_px == pytest.approx(want.r_min_px, rel=0.03)
    assert (drawn > 0).sum() == pytest.approx((real[0] > 0).sum(), rel=0.05)


def test_the_real_pictures_draw_each_beam_as_a_wedge_and_simulated_ones_are_drawn_so(real):
    """The watertank pictures draw a beam as a wedge of one value (nearest beam): far out, neighbours
    along a row are exactly equal several times as often as down a column. The layout detects it from
    the pictures, simulated pings drawn in that layout show it, and drawn bilinearly they do not."""
    from dataclasses import replace
    from sonardesk.core.sim.picture import beams_drawn_as_wedges
    from sonardesk.core.sim.tank import display_fan, simulated_tank_pings, tank_layout
    layout = tank_layout(real, beams="detected")
    assert layout.beam_wedges and tank_layout(real).beam_wedges and not tank_layout(real, beams="bilinear").beam_wedges
    pings, g = simulated_tank_pings(2, 0, size=(real[0].shape[1], real[0].shape[0]))
    wedges = [display_fan(p, g, layout=layout) for p in pings]
    bilinear = [display_fan(p, g, layout=replace(layout, beam_wedges=False, _maps={})) for p in pings]
    assert beams_drawn_as_wedges(wedges, layout.fan) and not beams_drawn_as_wedges(bilinear, layout.fan)


def test_the_power_law_chain_skews_speckle_far_less_to_the_dark_side_than_the_log_chain():
    """Fully developed speckle (exponential intensity) written by the log chain is strongly skewed to
    the dark side, where the real ARIS pictures' floor is skewed bright (the patch discriminator's
    giveaway): the power-law chain skews it far less, and is monotone in intensity."""
    from scipy.stats import skew
    from sonardesk.core.sim.tank import LOG_8BIT, POWER_8BIT
    rng = np.random.default_rng(0)
    f = rng.exponential(1.0, (200, 200))
    valid = np.ones(f.shape, bool)
    s_pow, s_log = skew(POWER_8BIT(f, valid).ravel().astype(float)), skew(LOG_8BIT(f, valid).ravel().astype(float))
    assert s_log < -0.6 and -0.4 < s_pow and s_pow > s_log + 0.4, (s_pow, s_log)
    ramp = np.linspace(0, 5, 1000)[None]
    out = POWER_8BIT(ramp, np.ones(ramp.shape, bool)).ravel()
    assert out[0] == 0 and out[-1] == 255 and np.all(np.diff(out.astype(int)) >= 0)


def test_the_tank_pictures_are_not_stretched_to_full_scale_as_the_real_ones_are_not(real):
    """The real tank pictures' 99.8th percentile sits near level 212, their brightest pixel below 255 in
    most: the tank chain writes simulated pictures so (the old chain put 0.5 % of each at 255), and the
    fit reads that level off the real pictures."""
    from sonardesk.core.sim.realism_fit import picture_top_level
    from sonardesk.core.sim.tank import TANK_CHAIN, simulated_tank_fans, tank_layout
    assert picture_top_level(real) == pytest.approx(TANK_CHAIN.hi_level, abs=8)
    fans = simulated_tank_fans(4, 0, size=(real[0].shape[1], real[0].shape[0]), layout=tank_layout(real))
    for f in fans:
        assert np.percentile(f[f > 0], 99.8) == pytest.approx(212, abs=3)
    # at 255, over frames (a shot's few bright objects put 0.11 % of one frame there; 0.03 % in the mean of
    # 30, the whole scene 0.04 %, the real pictures 0.0001 %: 2 of 60 reach 255)
    assert np.mean([(f[f > 0] == 255).mean() for f in fans]) < 0.001
    ramp = np.linspace(0, 5, 1000)[None]
    out = TANK_CHAIN(ramp, np.ones(ramp.shape, bool)).ravel()
    assert out[0] == 0 and np.all(np.diff(out.astype(int)) >= 0) and 212 <= out[-1] < 255


def test_the_tank_pings_keep_their_brightest_returns_unclipped_as_the_real_pictures_do(real):
    """The tank's brightest returns exceed the 16-bit counts' 65535 (0.1-1.2 % of a ping's cells): its pings
    stay float intensities, so its pictures hold a tail above the chain's top level, as every real one
    does, and not a plateau of cells at that level (the clipped pings put 0.3 % of a picture there)."""
    from sonardesk.core.sim.tank import display_fan, simulated_tank_pings, tank_layout
    pings, g = simulated_tank_pings(3, 0, size=(real[0].shape[1], real[0].shape[0]))
    assert all(p.dtype == np.float32 for p in pings) and max(float(p.max()) for p in pings) > 65535
    layout = tank_layout(real)
    for f in [display_fan(p, g, layout=layout) for p in pings] + list(real[:3]):
        v = f[f > 0]
        top = np.percentile(v, 99.8)
        assert (v == round(top)).mean() < 0.001 and (v > top + 8).mean() > 0.0003


def test_streak_and_crosstalk_statistics_see_lit_rows_and_leaking_returns():
    """Independent pixels: row streakiness about 1 and no crosstalk excess. Rows lit across every beam
    raise the streakiness; a bright return whose row stands 10 levels above its neighbours away from the
    return gives an excess of about 10."""
    from sonardesk.core.sim.realism import crosstalk_excess, streakiness
    rng = np.random.default_rng(3)
    f = rng.integers(40, 120, (300, 128)).astype(np.uint8)
    assert 0.8 < streakiness(f) < 1.25 and abs(crosstalk_excess(f)) < 1.0
    lit = f.copy()
    lit[rng.choice(np.arange(20, 280), 12, replace=False)] += 25
    assert streakiness(lit) > 2.0
    leak = f.copy()
    for row in range(20, 290, 27):                   # bright returns: the frame's brightest pixels
        leak[row] += 10
        leak[row, 30:70] = 255
    assert crosstalk_excess(leak) == pytest.approx(10.0, abs=2.5)


def test_texture_by_level_sees_bright_returns_smoother_than_dim_ones(real):
    """1 where speckle is the same at every level; below 1 where bright blocks are smoother (the real
    frames: about 0.6)."""
    from sonardesk.core.sim.realism import texture_by_level, to_polar
    rng = np.random.default_rng(0)
    level = np.repeat(np.linspace(40, 160, 16), 8)[:, None] * np.ones((1, 128))
    same = np.clip(level * rng.gamma(16, 1 / 16, level.shape), 1, 255)
    smooth = np.clip(level * rng.gamma(16 * (level / 40) ** 2, 1 / (16 * (level / 40) ** 2)), 1, 255)
    assert texture_by_level(same) == pytest.approx(1.0, abs=0.1)
    assert texture_by_level(smooth) < 0.5
    assert 0.4 < np.median([texture_by_level(to_polar(f)) for f in real[:6]]) < 0.8


def test_the_tank_scene_holds_the_datasets_debris_and_its_wall_crosses_some_fans():
    """Issue 16's matching scene: every kind the issue names from the masks, and the wall seen in some
    poses and not others (53 % of the real frames), with two or more objects in a typical fan."""
    from sonardesk.core.sim.tank import tank_scene, tank_simulator
    from sonardesk.core.sonar import Pose
    kinds = {o.class_name for o in tank_scene(np.random.default_rng(0)).objects}
    assert {"bottle", "can", "chain", "tire", "hook", "propeller", "valve", "wall", "drink-carton"} <= kinds
    assert {o.class_name for o in tank_scene(np.random.default_rng(0), "three").objects} == {"tire", "bottle", "chain"}
    from sonardesk.core.errors import InputError
    with pytest.raises(InputError, match="'some'"):
        tank_scene(np.random.default_rng(0), "some")
    sim = tank_simulator(speckle_looks=0)
    walls, seen = [], []
    for x, y in ((-0.4, 0.0), (0.2, 0.3), (1.0, 0.4), (1.0, -0.4)):
        _, truth = sim.render(0.0, Pose(0, (x, y, 3.0), (0, 0, 0)))
        ids = {int(i) - 1 for i in np.unique(truth.object_mask) if i > 0}
        names = {truth.objects[i]["class"] for i in ids}
        walls.append("wall" in names)
        seen.append(len(names - {"wall"}))
    assert any(walls) and not all(walls), walls
    assert np.median(seen) >= 2, seen


def test_the_fitting_frames_are_never_evaluation_frames():
    from sonardesk.core.sim.realism import evaluation_frame_indices, fitting_frame_indices
    fit, ev = fitting_frame_indices(600), evaluation_frame_indices(600)
    assert len(ev) == 60 and len(fit) == 27 and not set(fit) & set(ev)
    assert {345, 365, 385} <= set(ev) and fit[:3] == [5, 25, 45]
    assert fitting_frame_indices(10, 3) == [5] and evaluation_frame_indices(3) == [0, 1, 2]


def test_a_fit_keeps_the_candidate_closest_to_the_real_frames(real):
    """realism_fit's fits: of a gain spread of none, the fitted one and three times it, the banding of the
    real frames picks the fitted one."""
    from sonardesk.core.sim.realism_fit import fit_banding
    r = fit_banding(real[:6], n_sim=3, spreads=(0.0, 0.2, 0.6))
    assert r["sensitivity_spread"] == 0.2 and r["trials"] == 3
    assert r["relative_difference"] == pytest.approx(abs(r["banding_simulated"] - r["banding_real"]) / r["banding_real"], abs=0.01)


def test_speckle_length_is_the_floors_and_bright_returns_do_not_lengthen_it():
    """Speckle is measured on the floor: a few bright returns stretched along range (an object's face)
    carry most of a frame's high-passed energy, and on every pixel their length was taken for the
    speckle's (on the real tank frames 53 % of that energy lies near the brightest tenth). Their length
    is reported beside it, as texture_range_px."""
    from scipy.ndimage import gaussian_filter
    from sonardesk.core.sim.realism import frame_statistics
    rng = np.random.default_rng(4)
    floors, scenes = [], []
    for _ in range(4):
        speckle = sum(gaussian_filter(rng.standard_normal((200, 128)), 0.6) ** 2 for _ in range(2))
        floor = 40 + 25 * speckle / speckle.mean()
        scene = floor.copy()
        for r0, c0 in ((40, 20), (120, 70), (60, 100), (150, 30)):   # bright returns, smoother than speckle
            scene[r0:r0 + 24, c0:c0 + 10] += 120 + 600 * gaussian_filter(rng.standard_normal((24, 10)), (2.5, 3))
        floors.append(np.clip(floor, 1, 255).astype(np.uint8))
        scenes.append(np.clip(scene, 1, 255).astype(np.uint8))
    bare, st = frame_statistics(floors), frame_statistics(scenes)
    assert st["speckle_range_px"] == pytest.approx(bare["speckle_range_px"], rel=0.1), (st, bare)
    assert st["speckle_bearing_px"] == pytest.approx(bare["speckle_bearing_px"], rel=0.1), (st, bare)
    assert st["texture_range_px"] > 1.4 * st["speckle_range_px"], st
    assert bare["texture_range_px"] == pytest.approx(bare["speckle_range_px"], rel=0.15), bare


def test_the_floors_speckle_is_measured_in_the_pictures_and_the_simulated_one_matches_it(real):
    """Resampled to 128 polar beams, the real floor's speckle looked 31 % longer across the beams than the
    simulated one: the resampler's beams fall between the real pictures' own and mix them, while the
    simulated pictures are drawn on its grid (at 64 beams the two agreed). Measured along the pictures'
    own rows and columns, as the patch discriminator sees them, the simulated floor matches the real."""
    from sonardesk.core.sim.realism import frame_statistics, picture_statistics, to_polar
    from sonardesk.core.sim.tank import display_fan, simulated_tank_pings, tank_layout
    layout = tank_layout(real)
    pings, g = simulated_tank_pings(8, 0, size=(real[0].shape[1], real[0].shape[0]))
    sim = [display_fan(p, g, layout=layout) for p in pings]
    want, got = picture_statistics(real[:8]), picture_statistics(sim)
    for k in ("speckle_range_px", "speckle_bearing_px"):
        assert got[k] == pytest.approx(want[k], rel=0.2), (k, got[k], want[k])
    polar = [frame_statistics([to_polar(f, n) for f in real[:8]])["speckle_bearing_px"] for n in (64, 256)]
    assert polar[1] > 1.8 * polar[0]                  # across resampled beams: the resampler's length


def test_on_a_bare_floor_the_texture_is_the_speckle_both_measured_in_the_pictures(real):
    """The texture lengths (every pixel) are measured in the fan pictures, as the floor's speckle is: on a
    floor with nothing on it they are the same figure. In the 128-beam polar grid (before) they were
    34-36 % off it on this floor, and the resampling lengthened the real pictures' texture where it did
    not the simulated ones' (the simulated texture along range +17 / +23 / +23 % there, held out;
    +11 / +16 / +15 % in the pictures)."""
    from dataclasses import replace

    from sonardesk.core.sim import tank
    from sonardesk.core.sim.realism import picture_statistics
    sim = tank.tank_simulator("aris-3000", 2)
    sim.scene = replace(sim.scene, objects=[])
    pings, g = tank.simulated_tank_pings(6, 0, size=(real[0].shape[1], real[0].shape[0]), simulator=sim)
    st = picture_statistics([tank.display_fan(p, g, layout=tank.tank_layout(real)) for p in pings])
    assert st["texture_range_px"] == pytest.approx(st["speckle_range_px"], rel=0.05), st
    assert st["texture_bearing_px"] == pytest.approx(st["speckle_bearing_px"], rel=0.05), st


def test_each_tank_ping_is_a_shot_of_about_as_many_debris_as_the_real_frames_hold():
    """The dataset's frames are independent shots of 1-4 debris (1.8-2.05 a frame by its boxes): each
    simulated ping keeps every debris with probability TANK_SHOTS, redrawn while its fan holds none; the
    whole scene in every ping (debris "all", before stop 48) put a median 4 in each fan."""
    from sonardesk.core.sim import tank
    sim = tank.tank_simulator("aris-3000", 2)
    full = sim.scene
    _, shots = tank.shot_pings(12, 0, sim, tank.TANK_SHOTS)
    assert sim.scene is full                            # the scene is given back whole
    _, whole = tank.shot_pings(12, 0, tank.tank_simulator("aris-3000", 2, "all"), None)
    assert min(shots) >= 1 and 1.5 <= np.median(shots) <= 3, shots
    assert np.median(whole) >= 3.5, whole
