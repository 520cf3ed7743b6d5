"""The command line: version, info JSON, one-line errors with non-zero exit."""

import json
import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "sonardesk.app", *args], capture_output=True, text=True)


def test_version():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith("sonardesk ")


def test_info_prints_json(sim_pool_x):
    r = run("info", str(sim_pool_x))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["frames"] == 40 and d["sonar"]["model"] == "Gemini 720i"
    assert d["nav"]["samples"] == 40 and d["ground_truth_frames"] == 40
    assert d["duration_s"] > 1.9


def test_errors_are_one_line(tmp_path):
    bad = tmp_path / "x.sonardesk"
    bad.write_text("nope")
    for args in (("info", str(bad)), ("info", str(tmp_path / "missing.sonardesk"))):
        r = run(*args)
        assert r.returncode == 2
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("sonardesk: error:") and "Traceback" not in r.stderr


def test_simulate_refuses_to_overwrite(sim_pool_x):
    r = run("simulate", "pool-x", "--out", str(sim_pool_x), "--frames", "2")
    assert r.returncode == 2 and "already exists" in r.stderr
