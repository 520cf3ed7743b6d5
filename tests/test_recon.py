"""Acoustic structure from motion: the sonar factor's Jacobians, exact recovery of noise-free geometry,
degenerate sets refused, iSAM2 against batch LM, JCBB on shuffled clicks, the session pipeline and CLI."""

import json
import subprocess
import sys

import gtsam
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sonardesk.core.errors import InputError
from sonardesk.core.recon.association import jcbb, predict
from sonardesk.core.recon.graph import Click, IncrementalRecon, ReconParams, elevation_extent, pose3, solve_batch
from sonardesk.core.recon.pipeline import associate, observability, reconstruct, store
from sonardesk.core.recon.sonar_factor import elevation, range_bearing, range_bearing_factor, SonarNoise
from sonardesk.core.sonar.rotation import rpy_to_matrix

POINTS = np.array([[8, -0.5, 3], [8, 0.5, 3], [8.5, 0, 3.2], [7.5, 0, 2.8], [8, 0.3, 3.4], [8.2, -0.3, 2.9]], float)


def scene(n=5, noise=0.0, seed=1, pitch_step=0.03, move=True):
    rng = np.random.default_rng(seed)
    poses = {}
    for k in range(n):
        T = np.eye(4)
        T[:3, :3] = rpy_to_matrix(0.0, -0.36 + pitch_step * k * move, (0.06 * k - 0.12) * move)
        T[:3, 3] = np.array([0.3 * k, 0.4 * k - 0.8, 0.25 * k - 0.5]) * move
        poses[k * 10] = T
    clicks = []
    for f, T in poses.items():
        for j, p in enumerate(POINTS):
            z, _, _ = range_bearing(pose3(T), p)
            clicks.append(Click(f, z[0] + rng.normal(0, noise * 0.02), z[1] + rng.normal(0, noise * np.radians(0.2)),
                                landmark=j, truth=j))
    return poses, clicks


def orbit_scene(n=5, noise=1.0, seed=3):
    """The sonar circles the object, looking at it, changing height: a well-conditioned view set."""
    from sonardesk.core.recon.synthetic import orbit
    poses, clicks, _ = orbit(POINTS, n=n, noise_r=noise * 0.02, noise_theta=noise * np.radians(0.2), seed=seed)
    return poses, clicks


def _numerical(f, x, eps=1e-6):
    y0 = f(x)
    return np.stack([(f(x + eps * e) - y0) / eps for e in np.eye(len(x))], 1)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       st.floats(2.0, 30.0), st.floats(-1.0, 1.0), st.floats(-0.15, 0.15))
def test_jacobians_match_numerical(rpy, xyz, r, theta, phi):
    pose = gtsam.Pose3(gtsam.Rot3.RzRyRx(*rpy), np.array(xyz))
    p_s = np.array([r * np.cos(phi) * np.cos(theta), r * np.cos(phi) * np.sin(theta), r * np.sin(phi)])
    point = pose.transformFrom(p_s)
    for fn in (lambda P, L: range_bearing(P, L), lambda P, L: elevation(P, L)):
        z, Hb, Hl = fn(pose, point)
        nb = _numerical(lambda d: np.atleast_1d(fn(pose.retract(d), point)[0]), np.zeros(6))
        nl = _numerical(lambda d: np.atleast_1d(fn(pose, point + d)[0]), np.zeros(3))
        assert np.allclose(Hb, nb, atol=2e-5 * max(r, 1)) and np.allclose(Hl, nl, atol=2e-5)


def test_factor_error_and_jacobians_in_gtsam():
    poses, clicks = scene(1)
    v = gtsam.Values()
    v.insert(gtsam.symbol("x", 0), pose3(poses[0]))
    v.insert(gtsam.symbol("l", 0), POINTS[0] + 0.1)
    f = range_bearing_factor(gtsam.symbol("x", 0), gtsam.symbol("l", 0), clicks[0].r, clicks[0].theta, SonarNoise(0.02, 0.01))
    lin = f.linearize(v)
    A, b = lin.jacobian()
    assert A.shape == (2, 9) and np.linalg.norm(b) > 0


@pytest.mark.parametrize("init", ["arc", "zero-elevation"])
def test_noise_free_geometry_is_recovered(init):
    poses, clicks = scene()
    r = solve_batch(poses, clicks, ReconParams(init=init))
    err = max(np.linalg.norm(r.landmarks[j] - POINTS[j]) for j in range(6))
    assert err < 0.005 and not r.unconstrained
    assert all(np.allclose(r.poses[f], poses[f], atol=1e-3) for f in poses)


def test_isam2_after_the_last_frame_matches_batch():
    poses, clicks = orbit_scene()
    inc = IncrementalRecon(ReconParams())
    for f in sorted(poses):
        inc.add_frame(f, poses[f], [c for c in clicks if c.frame == f])
    batch = solve_batch(poses, clicks, ReconParams())
    for j in range(6):
        assert np.linalg.norm(inc.landmark(j) - batch.landmarks[j]) < 0.01
        assert np.allclose(inc.covariance(j), batch.covariances[j], rtol=0.2, atol=1e-5)


def test_degenerate_sets_are_refused_with_the_reason():
    poses, clicks = scene(n=1)
    assert "at least 2 views" in observability(poses, clicks)
    poses, clicks = scene(n=2)
    few = [c for c in clicks if c.landmark < 3]
    assert "underdetermined" in observability(poses, few)      # 6 + 9 > 12
    poses, clicks = scene(n=4, move=False)
    assert "did not move" in observability(poses, clicks)
    poses, clicks = scene()
    assert observability(poses, clicks) is None


def test_jcbb_recovers_shuffled_ids():
    poses, clicks = scene(noise=1.0, seed=5)
    rng = np.random.default_rng(0)
    for c in clicks:
        c.landmark = None
    shuffled = []
    for f in sorted(poses):
        cs = [c for c in clicks if c.frame == f]
        shuffled += [cs[i] for i in rng.permutation(len(cs))]
    associate(poses, shuffled, ReconParams())
    lm_of_truth = {}
    for c in shuffled:
        lm_of_truth.setdefault(c.truth, set()).add(c.landmark)
    assert all(len(v) == 1 for v in lm_of_truth.values()) and len({next(iter(v)) for v in lm_of_truth.values()}) == 6


def test_jcbb_declares_new_landmarks_far_from_the_known():
    poses, clicks = scene()
    preds = predict(poses[10], {0: POINTS[0]}, {0: np.eye(3) * 1e-4}, np.diag([0.02 ** 2, np.radians(0.2) ** 2]))
    z = np.array([[c.r, c.theta] for c in clicks if c.frame == 10][:2])
    h, _ = jcbb(z, preds)
    assert h == [0, None]


def _partition(clicks):
    groups = {}
    for c in clicks:
        groups.setdefault(c.landmark, set()).add((c.frame, c.truth))
    return sorted(sorted(g) for g in groups.values())


def test_the_association_search_undoes_swapped_and_split_pairings_by_the_batch_solve():
    """Pairings JCBB let through that the batch solve of all frames cannot explain are revised: two
    clicks swapped in one frame, another frame's click made a landmark of its own, and a feature split
    into two landmarks no frame saw together all come back to the truth; the truth itself is left alone."""
    from sonardesk.core.recon.association_search import refine_association
    poses, clicks = scene(n=5, noise=1.0, seed=5)
    truth = _partition(clicks)
    assert refine_association(poses, clicks, ReconParams())["moves"] == 0
    assert _partition(clicks) == truth
    by = {(c.frame, c.truth): c for c in clicks}
    by[(20, 0)].landmark, by[(20, 3)].landmark = 3, 0        # swapped in frame 20
    by[(30, 1)].landmark = 6                                 # landmark 1 not seen from frame 30: a view of its own
    for f in (30, 40):
        by[(f, 2)].landmark = 7                              # feature 2 split: frames 0-20 and 30-40
    info = refine_association(poses, clicks, ReconParams())
    assert info["cost_after"] < info["cost_before"] and info["moves"] >= 3
    assert _partition(clicks) == truth


def test_the_association_search_undoes_two_landmarks_swapped_in_a_run_of_frames():
    """Two features paired the wrong way round in the last two of five views (each of those frames agrees
    with the other, both disagree with the first three: the mirror case of views from two sides) come
    back to the truth; undoing it one frame at a time cannot, as every single swap raises the cost."""
    from sonardesk.core.recon.association_search import refine_association
    poses, clicks = scene(n=5, noise=1.0, seed=2)
    truth = _partition(clicks)
    for c in clicks:
        if c.frame >= 30 and c.truth in (1, 2):
            c.landmark = 3 - c.truth
    refine_association(poses, clicks, ReconParams())
    assert _partition(clicks) == truth


def _mirror_run_case():
    """Clicks, poses and navigation covariances of a Table III reconstruction (bay-cinder seed 60, views
    policy, operator 0, frames 11, 61, 256, 298, 340; tests/data, saved from the pipeline) where JCBB
    paired corners 2 and 3 swapped in frames 61 and 340."""
    import json
    from pathlib import Path
    d = np.load(Path(__file__).parent / "data" / "mirror_run_bay_cinder_seed60.npz")
    frames = [int(f) for f in d["frames"]]
    p = json.loads(str(d["params"]))
    p["nav_white"] = tuple(p["nav_white"])
    clicks = [Click(int(f), float(r), float(th), int(lm), int(tr)) for f, r, th, lm, tr in d["clicks"]]
    return dict(zip(frames, d["poses"])), clicks, ReconParams(**p), dict(zip(frames, d["covs"]))


def test_the_association_search_undoes_a_swap_in_a_run_of_frames_inside_the_set(monkeypatch):
    """The case above: taking the first move that lowers the cost (swap the pair in frame 11) leaves
    frames 11, 61 and 340 swapped against 256 and 298, and no single-frame or suffix swap lowers it from
    there. Swapping the pair in the run 256-298 does (cost 100.7 -> 56.0, the truth's)."""
    from sonardesk.core.recon import association_search
    poses, clicks, params, covs = _mirror_run_case()
    truth = _partition([Click(c.frame, c.r, c.theta, c.truth, c.truth) for c in clicks])
    assert _partition(clicks) != truth
    monkeypatch.setattr(association_search, "RUN_SWAPS", False)
    stuck = [Click(c.frame, c.r, c.theta, c.landmark, c.truth) for c in clicks]
    association_search.refine_association(poses, stuck, params, covs)
    assert _partition(stuck) != truth                  # without the move the search stops short
    monkeypatch.setattr(association_search, "RUN_SWAPS", True)
    r = association_search.refine_association(poses, clicks, params, covs)
    assert _partition(clicks) == truth and r["cost_after"] < r["cost_before"] - 50


# --- the session pipeline ----------------------------------------------------------------------------------------
@pytest.fixture
def annotated(pool_x_copy):
    from sonardesk.core.proposal.scripted_operator import ScriptedOperator
    from sonardesk.core.session import Session, SetFrameFeatures
    from sonardesk.core.session.ground_truth import GroundTruth
    s = Session.open(pool_x_copy)
    gt = GroundTruth(s)
    ok = [i for i in range(len(s)) if sum(f["visible"] for f in gt.frame(i, with_mask=False)["features"]) >= 3]
    op = ScriptedOperator(sigma_px=0.5, seed=2)
    for f in ok[::max(len(ok) // 5, 1)][:5]:
        s.commands.push(SetFrameFeatures(f, op.annotate(s, f)))
    yield s
    s.close()


def test_reconstruct_a_session_and_store_it(annotated):
    s = annotated
    if len(s.annotated_frames()) < 3:
        pytest.skip("the small pool-x fixture shows the target in too few frames")
    rep = reconstruct(s)
    assert len(rep.result.landmarks) >= 3 and rep.truth["association_correct"] >= 0.9
    assert rep.truth["sse_cm2"] < 5000
    rid = store(s, rep, ReconParams(aperture_v=elevation_extent(s.spec)), "annotated")
    stored = s.latest_reconstruction()
    assert stored[0] == rid and stored[2]["format"] == 1 and len(stored[3]["landmarks"]) == len(rep.result.landmarks)
    s.commands.undo()
    assert s.latest_reconstruction() is None


def test_bad_input_is_refused(annotated):
    from sonardesk.core.session import SetFrameFeatures
    s = annotated
    f = s.annotated_frames()[0]
    fr = s.frames[f]
    s.commands.push(SetFrameFeatures(f, [(None, float(fr.ranges[-1]) + 5, 0.0)] * 3))
    with pytest.raises(InputError, match="outside the fan"):
        reconstruct(s)
    s.commands.undo()
    with pytest.raises(InputError, match="no frame with 3"):
        reconstruct(s, [len(s) - 1])


def test_reconstruct_cli(annotated, tmp_path):
    s = annotated
    path = str(s.path)
    s.close()
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "reconstruct", path, "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["landmarks"] >= 3 and d["stored_as"] >= 1 and "truth" in d
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "reconstruct", path, "--frames", "x,y"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--frames" in r.stderr


# --- object fit and export ------------------------------------------------------------------------------------------
def test_fit_finds_the_assignment_and_the_pose():
    from sonardesk.core.recon.object_fit import available_models, fit_model, load_model, pose_error
    from sonardesk.core.sonar.rotation import rpy_to_matrix
    assert {"x", "square", "triangle", "t", "cinder"} <= set(available_models())
    m = load_model("t")
    R, t = rpy_to_matrix(0.02, -0.03, 1.1), np.array([4.0, -2.0, 9.5])
    world = m.features @ R.T + t
    perm = [2, 0, 3, 1]
    rng = np.random.default_rng(0)
    lms = {k: world[j] + rng.normal(0, 0.005, 3) for k, j in enumerate(perm)}
    covs = {k: np.eye(3) * 0.005 ** 2 for k in lms}
    fit = fit_model(m, lms, covs)
    assert fit.assignment == {k: j for k, j in enumerate(perm)} and fit.rms_m < 0.01
    err = pose_error(fit, m, world)
    assert err["position_cm"] < 1.0 and err["rotation_deg"] < 1.0
    sim = fit_model(m, {k: v * 1.0 for k, v in lms.items()}, covs, mode="similarity")
    assert abs(sim.scale - 1.0) < 0.02
    with pytest.raises(InputError):
        fit_model(m, {0: world[0], 1: world[1]})


def test_export_json_ply_vtm(tmp_path):
    import pyvista as pv
    from sonardesk.core.recon.export import export
    from sonardesk.core.recon.object_fit import fit_model, load_model
    poses, clicks = orbit_scene()
    r = solve_batch(poses, clicks, ReconParams())
    m = load_model("x")
    fit = fit_model(m, {k: v for k, v in list(r.landmarks.items())[:5]}, r.covariances).to_dict()
    d = r.to_dict()
    j = json.loads(export(d, {"frames": r.frames}, tmp_path / "r.json", fit, m).read_text())
    assert len(j["landmarks"]) == 6 and np.array(j["landmarks"][0]["covariance"]).shape == (3, 3)
    assert j["object_fit"]["model"] == "x"
    ply = pv.read(str(export(d, {}, tmp_path / "r.ply", fit, m)))
    assert ply.n_points > 6
    vtm = pv.read(str(export(d, {}, tmp_path / "r.vtm", fit, m)))
    assert {"landmarks", "ellipsoids_3sigma", "fitted_x"} <= set(vtm.keys())
    with pytest.raises(InputError):
        export(d, {}, tmp_path / "r.xyz")


def test_table3_run_smoke():
    """One short simulated dive through every Table III method (the full experiment is a CLI run)."""
    from sonardesk.core.proposal.queue_defaults import QueueDefaults
    from sonardesk.core.recon.experiments import VIEWS, summarize_table3, table3_run
    r = table3_run(5, frames=80, scenario="pool-x", hk_runs=1, queue=QueueDefaults(0.3, 4, "--pair"))
    assert r["queue"] == {"t_info": 0.3, "persist": 4, "source": "--pair"}
    assert set(r) >= {"atrous (ours)", VIEWS, "subsample", "huang-kaess random", "every informative frame", "every frame"}
    every = r["every informative frame"]
    assert "failed" in every or (every["sse_cm2"] is not None and every["frames"] >= 2)
    # the navigation's error at the frames used (the offset the absolute SSE carries): the simulator drifts
    assert "failed" in every or (every["nav_error_cm"] > 0 and every["span_s"] > 0)
    assert summarize_table3([r])["table"][VIEWS]["failed"] + len(r[VIEWS]) >= 1


def test_table3_refuses_a_bad_pair_or_missing_weights_before_any_dive(tmp_path, capsys):
    from sonardesk.app.cli import main
    assert main(["reconstruct", "experiment", "table3", "--pair", "0.3"]) == 2
    assert "--pair '0.3': give T_info,persist like 0.3,4" in capsys.readouterr().err
    assert main(["reconstruct", "experiment", "table3", "--pair", "1.5,2"]) == 2
    assert "T_info lies in 0..1" in capsys.readouterr().err
    missing = tmp_path / "none.safetensors"
    assert main(["reconstruct", "experiment", "table3", "--weights", str(missing)]) == 2
    err = capsys.readouterr().err
    assert str(missing) in err and len(err.strip().splitlines()) == 1
