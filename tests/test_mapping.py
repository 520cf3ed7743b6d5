"""Field mapping (the semantic-landmarks paper): elevation maps, the EMD, recognition with early abort and
a decoy, swath registration, ICP, and the pipeline on a simulated multibeam survey."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import wasserstein_distance

from sonardesk.core.errors import InputError
from sonardesk.core.mapping import build_field_map, load_catalogue, read_mesh, store
from sonardesk.core.mapping.descriptor import ModelDescriptor, emd_1d
from sonardesk.core.mapping.elevation import ElevationMap
from sonardesk.core.mapping.fine_registration import FineParams, refine_icp, surface_samples
from sonardesk.core.mapping.recognition import exhaustive, recognise
from sonardesk.core.mapping.swath_registration import register_swaths
from sonardesk.core.mapping.synthetic import pose_matrix, seabed_depth, synthetic_field


@pytest.fixture(scope="module")
def catalogue():
    return {m.name: m for m in load_catalogue()}


def test_catalogue_is_largest_first_with_symmetry(catalogue):
    names = [m.name for m in load_catalogue()]
    assert names == ["wellhead", "template", "riser-base", "manifold"]
    assert catalogue["manifold"].symmetry_deg == 180 and catalogue["wellhead"].symmetry_deg == 360
    assert all(abs(m.vertices[:, 2].max()) < 1e-9 for m in catalogue.values())     # base on z = 0


def test_elevation_map_of_a_known_plane():
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 4, (20000, 2))
    z = 10 + 0.1 * xy[:, 0] - 0.05 * xy[:, 1]
    m = ElevationMap.from_points(np.c_[xy, z], 0.25, (0, 4, 0, 6))
    assert m.shape == (16, 24)
    xs, ys = m.centres()
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    want = 10 + 0.1 * X - 0.05 * Y
    v = m.valid
    assert v[:, :16].all() and not v[:, 17:].any()          # no points beyond y = 4: empty, not zero
    assert np.abs(m.depth[v] - want[v]).max() < 0.01
    assert m.count.sum() == 20000
    assert abs(float(m.sample([2.0], [2.0])[0]) - (10 + 0.2 - 0.1)) < 0.01


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 50), min_size=8, max_size=8), st.lists(st.integers(0, 50), min_size=8, max_size=8))
def test_emd_matches_scipy_wasserstein(a, b):
    a, b = np.array(a, float), np.array(b, float)
    if a.sum() == 0 or b.sum() == 0:
        return
    centres, w = np.arange(8) * 0.1 + 0.05, 0.1
    ours = float(emd_1d(np.cumsum(a) / a.sum(), np.cumsum(b) / b.sum(), w))
    assert ours == pytest.approx(wasserstein_distance(centres, centres, a, b), abs=1e-9)


@pytest.fixture(scope="module")
def small_field(catalogue):
    pts, poses = synthetic_field([(catalogue["template"], 5.0, 5.0, 0.7), (catalogue["manifold"], 11.0, 8.0, 2.0)],
                                 extent=(0, 16, 0, 12), relief=0.3)
    return pts, poses


def test_recognition_finds_two_models_and_rejects_the_decoy(catalogue, small_field):
    pts, poses = small_field
    dets = {d.model: d for d in recognise(ElevationMap.from_points(pts, 0.08), list(catalogue.values()))}
    assert dets["template"].found and dets["manifold"].found
    assert np.hypot(*(np.subtract(dets["template"].xy, poses[0][:2, 3]))) < 0.2
    assert np.hypot(*(np.subtract(dets["manifold"].xy, poses[1][:2, 3]))) < 0.2
    assert not dets["riser-base"].found and not dets["wellhead"].found      # not in the field: not placed


def test_a_field_with_no_structures_finds_nothing(catalogue):
    pts, _ = synthetic_field([], extent=(0, 12, 0, 10), relief=0.3)
    assert not any(d.found for d in recognise(ElevationMap.from_points(pts, 0.08), list(catalogue.values())))


def test_early_abort_returns_the_full_searchs_best_patch(catalogue):
    pts, poses = synthetic_field([(catalogue["manifold"], 3.0, 3.0, 0.4)], extent=(0, 6, 0, 6), relief=0.2)
    m = ElevationMap.from_points(pts, 0.16)
    desc = ModelDescriptor.build(catalogue["manifold"], 0.16, 0.16)
    H = -m.depth.astype(float)
    best_full, s_full, n_full = exhaustive(H, desc, early_abort=False)
    best_ab, s_ab, n_ab = exhaustive(H, desc, early_abort=True)
    assert best_full == best_ab and s_full == pytest.approx(s_ab)
    assert n_full == 0 and n_ab > 0.5 * H.size                 # most patches abandoned part way


def test_swath_registration_recovers_a_known_shift():
    rng = np.random.default_rng(2)

    def strip(y0, y1, err):
        X, Y = np.meshgrid(np.arange(0, 30, 0.04), np.arange(y0, y1, 0.04), indexing="ij")
        Z = seabed_depth(X, Y, relief=0.3) + 0.04 * np.sin(3 * X) * np.cos(2.5 * Y) + rng.normal(0, 0.01, X.shape)
        return np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1) + np.array(err)      # navigation error moves the points
    shifts = register_swaths([strip(0, 8, (0, 0, 0)), strip(4, 12, (-0.23, 0.11, -0.05)), strip(8, 16, (-0.3, -0.1, 0.02))])
    assert np.allclose([shifts[1].north, shifts[1].east, shifts[1].depth], (0.23, -0.11, 0.05), atol=0.02)
    assert np.allclose([shifts[2].north, shifts[2].east, shifts[2].depth], (0.3, 0.1, -0.02), atol=0.02)
    assert shifts[1].cost_after < shifts[1].cost_before


@pytest.mark.parametrize("backend", ["small_gicp", "scipy"])
def test_icp_recovers_a_6dof_perturbation(catalogue, backend):
    m = catalogue["manifold"]
    T = pose_matrix(4.0, 2.0, 15.0, 0.8)
    pts, _ = surface_samples(m, 0.03)
    pts = pts[pts[:, 2] < -0.08] @ T[:3, :3].T + T[:3, 3] + np.random.default_rng(0).normal(0, 0.005, (1, 3))
    T0 = T @ pose_matrix(0.06, -0.05, 0.03, np.radians(3), np.radians(1.5), np.radians(-1.0))
    R = refine_icp(pts, m, T0, FineParams(backend=backend))
    assert np.linalg.norm(R[:3, 3] - T[:3, 3]) < 0.01
    ang = np.degrees(np.arccos(np.clip((np.trace(R[:3, :3].T @ T[:3, :3]) - 1) / 2, -1, 1)))
    assert ang < 0.3


def test_catalogue_reads_ascii_stl_obj_ply_and_refuses_junk(tmp_path):
    import pyvista as pv
    box = pv.Cube(center=(0, 0, 0.5), x_length=2, y_length=1, z_length=1).triangulate()
    box.save(tmp_path / "ascii.stl", binary=False)
    assert (tmp_path / "ascii.stl").read_text().startswith("solid")
    box.save(tmp_path / "b.ply")
    box.save(tmp_path / "c.obj")
    for name in ("ascii.stl", "b.ply", "c.obj"):
        m = read_mesh(tmp_path / name, z_up=True)
        assert m.height == pytest.approx(1.0) and m.r_model == pytest.approx(np.hypot(1, 0.5), abs=1e-6)
    (tmp_path / "junk.stl").write_text("this is not a mesh\n")
    (tmp_path / "empty.ply").write_bytes(b"")
    for name in ("junk.stl", "empty.ply"):
        with pytest.raises(InputError) as e:
            read_mesh(tmp_path / name)
        assert name in str(e.value) and "\n" not in str(e.value)
    (tmp_path / "notes.txt").write_text("cube")
    with pytest.raises(InputError, match="notes.txt"):
        read_mesh(tmp_path / "notes.txt")


# --- the pipeline on a simulated multibeam survey ------------------------------------------------
@pytest.fixture(scope="module")
def mini_report(sim_oilfield_mini, catalogue):
    from sonardesk.core.session import Session
    with Session.open(sim_oilfield_mini) as s:
        from sonardesk.core.mapping.evaluate import evaluate
        rep = build_field_map(s, list(catalogue.values()))
        return rep, evaluate(s, rep)


def test_pipeline_maps_registers_and_fits_the_manifold(mini_report):
    rep, ev = mini_report
    assert len(rep.swaths) == 3 and len(rep.cloud) > 50_000
    assert ev["all_correct"]                                           # the manifold found, the rest not
    assert max(r["residual_ne_cm"] for r in ev["swaths"]) < 5.0        # navigation drift undone
    (st_,) = ev["structures"]
    assert st_["step2_median_m"] < 0.025 and st_["position_error_cm"] < 10 and abs(st_["yaw_error_deg"]) < 3
    w = rep.world.stats
    assert w["compression"] > 50 and w["seabed_rms_m"] < 0.04


def test_stored_map_survives_reopening_and_undo(oilfield_mini_copy, mini_report):
    from sonardesk.core.session import Session
    rep, _ = mini_report
    with Session.open(oilfield_mini_copy) as s:
        run_id = store(s, rep)
    with Session.open(oilfield_mini_copy) as s:
        (run,) = s.field_maps()
        assert run.id == run_id and run.result["fits"][0]["model"] == "manifold"
        arr = s.field_map_arrays(run_id)
        assert arr["cloud"].shape[1] == 3 and len(arr["seabed_faces"]) > 10 and len(arr["fit0_points"]) > 100
        assert {m.name for m in s.cad_models()} >= {"manifold", "riser-base"}
        assert s.cad_fits(run_id)[0]["model"] == "manifold"
        again = store(s, rep)
        s.commands.undo()                                              # the second run goes, the first stays
        assert [r.id for r in s.field_maps()] == [run_id] and s.cad_fits(again) == []
        s.commands.redo()
        assert [r.id for r in s.field_maps()] == [run_id, again]


def test_cancelled_map_stores_nothing(oilfield_mini_copy, catalogue):
    from sonardesk.core.errors import Cancelled
    from sonardesk.core.session import Session
    with Session.open(oilfield_mini_copy) as s:
        with pytest.raises(Cancelled):
            build_field_map(s, list(catalogue.values()), progress=lambda stage, d, t: stage != "recognition")
        assert s.field_maps() == []


def test_sessions_that_cannot_be_mapped_say_why(sim_pool_x, oilfield_mini_copy, empty_session, catalogue):
    from sonardesk.core.mapping import MapParams
    from sonardesk.core.session import Session
    with pytest.raises(InputError, match="empty.sonardesk: has no frames"):
        build_field_map(empty_session, list(catalogue.values()))
    with Session.open(sim_pool_x) as s, pytest.raises(InputError, match="forward-looking"):
        build_field_map(s, list(catalogue.values()))
    with Session.open(oilfield_mini_copy) as s, pytest.raises(InputError, match="at least two"):
        build_field_map(s, list(catalogue.values()), MapParams(frames=(0, 250)))       # the first leg only


def test_v4_sessions_migrate_to_field_maps(tmp_path, mini_report):
    """A schema-4 file opens as the current schema (a backup kept) and takes a field map."""
    from sonardesk.core.session import Session
    from sonardesk.core.session.store import SCHEMA_VERSION, SessionStore, backup_path
    p = tmp_path / "old.sonardesk"
    SessionStore.create(p, version=4).close()
    with Session.open(p) as s:
        assert s.store.schema_version == SCHEMA_VERSION and backup_path(p, 4).exists()
        assert s.field_maps() == []
        rid = store(s, mini_report[0])
        assert s.cad_fits(rid)[0]["model"] == "manifold"
