"""`sonardesk map`: a run from the command line, its export, and one-line refusals."""

import json
import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "sonardesk.app", *args], capture_output=True, text=True)


def test_map_stores_a_run_and_exports_it(oilfield_mini_copy, tmp_path):
    r = run("map", str(oilfield_mini_copy), "--delta-ne", "0.1")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["stored_as"] == 1 and d["swaths"] == 3
    found = {x["model"]: x["found"] for x in d["recognition"]}
    assert found == {"wellhead": False, "template": False, "riser-base": False, "manifold": True}
    assert d["against_truth"]["all_correct"] and d["fits"][0]["median_m"] < 0.03
    for suffix in (".gltf", ".ply", ".vtm", ".json"):
        out = tmp_path / f"world{suffix}"
        r = run("map", "export", str(oilfield_mini_copy), "--out", str(out))
        assert r.returncode == 0, r.stderr
        assert out.stat().st_size > (300 if suffix == ".vtm" else 500)     # .vtm: an index of .vtp files
    manifest = json.loads((tmp_path / "world.json").read_text())
    assert manifest["structures"][0]["model"] == "manifold" and "NED" in manifest["frame"]
    import pyvista as pv
    blocks = pv.read(tmp_path / "world.vtm")
    assert set(blocks.keys()) >= {"seabed", "manifold"}


def test_map_refuses_what_it_cannot_map_in_one_line(sim_pool_x, oilfield_mini_copy, tmp_path):
    r = run("map", str(sim_pool_x), "--no-store")
    assert r.returncode == 2 and "forward-looking" in r.stderr and r.stderr.count("\n") == 1
    (tmp_path / "cat").mkdir()
    (tmp_path / "cat" / "broken.stl").write_bytes(b"\x00" * 30)
    r = run("map", str(oilfield_mini_copy), "--catalogue", str(tmp_path / "cat"))
    assert r.returncode == 2 and "broken.stl" in r.stderr and r.stderr.count("\n") == 1
    r = run("map", "export", str(oilfield_mini_copy), "--out", str(tmp_path / "w.gltf"))
    assert r.returncode == 2 and "no field map" in r.stderr


def test_a_multibeam_bag_imported_as_a_profiler_maps(sim_oilfield_mini, tmp_path):
    """A real ROS 2 bag (rosbags' writer, ProjectedSonarImage + PoseStamped) of the simulated survey,
    imported with --profiler, maps like the session it came from."""
    bag = tmp_path / "survey_bag"
    r = run("export", str(sim_oilfield_mini), "--out", str(bag))
    assert r.returncode == 0, r.stderr
    s = tmp_path / "imported.sonardesk"
    r = run("import", str(bag), "--out", str(s), "--profiler")
    assert r.returncode == 0, r.stderr
    r = run("map", str(s), "--no-store")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {x["model"]: x["found"] for x in d["recognition"]}["manifold"] and d["swaths"] == 3
    r = run("import", str(bag), "--out", str(tmp_path / "fls.sonardesk"))           # without --profiler
    r = run("map", str(tmp_path / "fls.sonardesk"), "--no-store")
    assert r.returncode == 2 and "forward-looking" in r.stderr
