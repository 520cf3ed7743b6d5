"""Campaign batch processing on a real dask.distributed LocalCluster (two worker processes on 127.0.0.1):
results equal the single-process loop bit for bit, resume skips finished work, a killed worker's task is
retried, and a missing or corrupt session among many is reported on its own."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from sonardesk.core.batch import campaign_status, open_client, run
from sonardesk.core.session import Session


@pytest.fixture(scope="module")
def client():
    c = open_client(workers=2)
    yield c
    cluster = c.cluster
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def marina(tmp_path_factory):
    from sonardesk.core.sim import simulate
    p = tmp_path_factory.mktemp("batch") / "marina.sonardesk"
    simulate("marina", p, seed=5, frames=30, beams=96, bins=160).close()
    return p


def _copies(src, tmp_path, n):
    out = []
    for k in range(n):
        dst = tmp_path / f"dive{k}.sonardesk"
        shutil.copy(src, dst)
        out.append(str(dst))
    return out


def _segments(path):
    with Session.open(path) as s:
        return [r[1:] for i in range(len(s)) for r in s.segment_records(i)]


def test_segments_on_the_cluster_equal_the_single_process_loop_and_resume(client, marina, tmp_path):
    a, b, c = _copies(marina, tmp_path, 3)
    ref = run("segments", [a], None, chunk=7)
    rep = run("segments", [b, c], client, chunk=7)
    assert rep.workers == 2 and rep.ranges == 2 * 5 and all(r.status == "done" for r in rep.sessions)
    segs = _segments(a)
    assert len(segs) > 20 and _segments(b) == segs and _segments(c) == segs           # bit for bit
    again = run("segments", [b, c], client, chunk=7)
    assert again.ranges == 0 and {r.status for r in again.sessions} == {"nothing to do"}
    assert ref.sessions[0].done_now == 30


def test_a_killed_worker_is_retried_and_every_frame_scored_once(client, marina, tmp_path):
    from sonardesk.core.informative.scoring import FrameScorer
    a, b = _copies(marina, tmp_path, 2)
    marker = tmp_path / "killed-once"
    run("scores", [a], None, chunk=8)
    rep = run("scores", [b], client, chunk=8, fault=str(marker))
    assert marker.exists()                                   # a worker process did die (os._exit) mid-run
    assert rep.sessions[0].status == "done" and rep.sessions[0].done_now == 30
    w = FrameScorer.load().weights
    with Session.open(a) as sa, Session.open(b) as sb:
        assert np.isfinite(sb.scores(w)).sum() == 30
        assert np.array_equal(sa.scores(w), sb.scores(w))
    client.wait_for_workers(2, timeout=60)                   # the nanny brings the worker back


def test_bad_sessions_are_reported_and_the_others_go_on(client, marina, tmp_path):
    (good,) = _copies(marina, tmp_path, 1)
    corrupt = tmp_path / "corrupt.sonardesk"
    corrupt.write_text("not a session")
    rep = run("scores", [str(tmp_path / "missing.sonardesk"), str(corrupt), good], client, chunk=10)
    st = {r.path.rsplit("/", 1)[-1]: r for r in rep.sessions}
    assert st["missing.sonardesk"].status == "failed" and "no such file" in st["missing.sonardesk"].error
    assert st["corrupt.sonardesk"].status == "failed" and "corrupt.sonardesk" in st["corrupt.sonardesk"].error
    assert st["dive0.sonardesk"].status == "done" and st["dive0.sonardesk"].done_now == 30
    rows = campaign_status([good, str(corrupt)])
    assert rows[0]["frames"] == 30 and sum(rows[0]["scored"].values()) == 30 and "error" in rows[1]


def test_cli_batch_in_process_and_status(marina, tmp_path):
    (p,) = _copies(marina, tmp_path, 1)
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "batch", "segments", p, str(tmp_path / "x.sonardesk"),
                        "--in-process", "--chunk", "10"], capture_output=True, text=True)
    assert r.returncode == 2 and "x.sonardesk: no such file" in r.stderr
    d = json.loads(r.stdout)
    assert d["frames_done"] == 30 and d["failed"] == 1
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "batch", "status", p], capture_output=True, text=True)
    assert r.returncode == 0 and json.loads(r.stdout)[0]["segmented"] == 30


def test_batch_import_of_several_logs(client, sim_pool_x, tmp_path):
    """Two real ROS 2 bags (written by rosbags through `sonardesk export`) and a missing one."""
    from sonardesk.core.batch.campaign import run_imports
    bags = []
    for k in range(2):
        bag = tmp_path / f"log{k}"
        r = subprocess.run([sys.executable, "-m", "sonardesk.app", "export", str(sim_pool_x), "--out", str(bag)],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        bags.append(str(bag))
    rep = run_imports(bags + [str(tmp_path / "nolog")], str(tmp_path / "sessions"), client)
    st = {r.path.rsplit("/", 1)[-1]: r for r in rep.sessions}
    assert st["log0"].status == st["log1"].status == "done" and st["log0"].frames == 40
    assert st["nolog"].status == "failed"
    assert sorted(p.name for p in (tmp_path / "sessions").iterdir()) == ["log0.sonardesk", "log1.sonardesk"]
    again = run_imports(bags, str(tmp_path / "sessions"), client)
    assert {r.status for r in again.sessions} == {"nothing to do"}


def test_training_draws_on_a_whole_campaign(client, marina, tmp_path):
    from sonardesk.core.batch.training import SESSION_STRIDE, campaign_training_set
    from sonardesk.core.session.operator_commands import LabelSegments
    paths = _copies(marina, tmp_path, 2)
    run("segments", paths, client, chunk=10)
    for p in paths:
        with Session.open(p) as s:
            ids = [r[0] for i in range(len(s)) for r in s.segment_records(i)][:12]
            a, b = s.classes()[0].id, s.classes()[1].id
            s.commands.push(LabelSegments(ids[::2], a))
            s.commands.push(LabelSegments(ids[1::2], b))
    X, y, frames, counts = campaign_training_set(paths, ["width", "height"])
    assert len(y) == 24 and [c["segments"] for c in counts] == [12, 12]
    assert (frames >= SESSION_STRIDE).sum() == 12                 # the second dive's frames never meet the first's
    out = tmp_path / "model.json"
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "segments", "train", *paths, "--features", "2d",
                        "--k", "3", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["segments"] == 24 and out.exists()
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "batch", "evaluate", *paths, "--features", "2d",
                        "--splits", "2", "--block", "5"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)


def test_training_frames_prepared_on_the_cluster_equal_the_local_ones(client, sim_pool_x, tmp_path):
    from sonardesk.core.batch.campaign import prepared_frames
    from sonardesk.core.informative.data import prepare_many
    idx = np.arange(3, 37, 2)
    (x,) = prepared_frames(client, [(str(sim_pool_x), idx)], chunk=5)
    with Session.open(sim_pool_x) as s:
        assert np.array_equal(x, prepare_many(s.frames[int(i)] for i in idx))
    out = tmp_path / "w.safetensors"
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "informative", "train", str(sim_pool_x), str(sim_pool_x),
                        "--workers", "1", "--epochs", "1", "--arch", "cnn3", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["frames"] == 80 and out.exists()
    # the latest fifth of each session's labelled frames calibrates, where it holds both kinds of frame
    assert got["held_back_frames"] in (0, 16) and (got["suggested_t_info"] is None) == (got["held_back_frames"] == 0)
