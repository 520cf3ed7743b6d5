"""Operator work stays right: each defect of issue 11 reproduced, and its fix held (no GUI)."""

import json
import shutil
import sqlite3
import subprocess
import sys
import threading

import numpy as np
import pytest

from conftest import watertank_slice
from rosbag_helpers import T0, BagWriter, odom_msg, psi_msg, sonar_frames

from sonardesk.core.errors import Cancelled, InputError, NotFound, UserError, user_message
from sonardesk.core.session import (Compound, DeleteClass, EditClass, LabelSegments, LabelSource, RenameClass, Session,
                                    WeightsId)
from sonardesk.core.session.store import SCHEMA_VERSION, SessionStore, backup_path


# --- 1. a cancelled scoring job stores only what it computed -------------------------------------------
def test_cancelled_scoring_stores_only_finished_frames(pool_x_copy):
    from sonardesk.core.informative.scoring import FrameScorer
    with Session.open(pool_x_copy) as s:
        sc = FrameScorer.load()
        calls = []

        def progress(done, total):
            calls.append(done)
            return len(calls) < 2                       # cancel after the second batch
        with pytest.raises(Cancelled, match="16 of 40"):
            sc.score_session(s, batch=8, progress=progress)
        got = s.scores(sc.weights)
        assert np.isfinite(got[:16]).all() and np.isnan(got[16:]).all()
        assert s.scored_count(sc.weights) == 16         # no made-up zeros for the rest


# --- 2. two networks never write under one name ----------------------------------------------------------
def test_trained_and_bundled_scores_are_kept_apart(pool_x_copy):
    from sonardesk.core.informative import weights
    from sonardesk.core.informative.networks import build
    with Session.open(pool_x_copy) as s:
        bundled = weights.chosen(s)
        assert bundled.model_id is None and bundled.id.sha256
        weights.scorer(s, bundled).score_session(s)
        trained = weights.store_trained(s, build("atrous"), "atrous", {}, {"frames": 40})
        assert weights.chosen(s) == trained and trained.id.key != bundled.id.key
        sc = weights.scorer(s)
        assert sc.weights.key == trained.id.key        # the stored bytes are the weights that score
        sc.score_session(s)
        a, b = s.scores(bundled.id), s.scores(trained.id)
        assert np.isfinite(a).all() and np.isfinite(b).all() and not np.allclose(a, b)
        assert {w.key for w in s.score_models()} == {bundled.id.key, trained.id.key}
        with pytest.raises(TypeError):
            s.set_scores("atrous", [0], [0.5])         # a free string is not an identity
    with Session.open(pool_x_copy) as s:               # the choice and the weights survive reopening
        assert weights.chosen(s).id.key == trained.id.key


# --- 3. duplicate and zero nav stamps ----------------------------------------------------------------------
def test_bag_with_duplicate_and_zero_nav_stamps_imports(tmp_path):
    from sonardesk.core.io import import_bag
    bag = tmp_path / "dup"
    frames = sonar_frames(3, 20, 8)
    b, r = np.linspace(-0.5, 0.5, 8), 1 + 0.1 * np.arange(20)
    with BagWriter(bag) as bw:
        for i, a in enumerate(frames):
            bw.write("/sonar", "marine_acoustic_msgs/msg/ProjectedSonarImage", T0 + i * 10**8,
                     psi_msg(bw.ts, T0 + i * 10**8, a, b, r))
        for k, t in enumerate([T0, T0, T0 + 10**8, 0, T0 + 2 * 10**8]):   # a duplicate, then a zero stamp
            bw.write("/odom", "nav_msgs/msg/Odometry", T0 + k * 5 * 10**7 + 1, odom_msg(bw.ts, t, (k, 0, 0)))
    rep = import_bag(bag, tmp_path / "s.sonardesk")
    assert rep["frames"] == 3 and rep["nav_samples"] == 4
    assert rep["reasons"] == {"duplicate stamp: a second pose at the same time dropped": 1}
    assert any("header stamp 0" in w for w in rep["warnings"])
    with Session.open(tmp_path / "s.sonardesk") as s:
        assert len(s.nav) == 4 and np.all(np.diff(s.nav.t_ns) > 0)


# --- 4. the live child's pipe --------------------------------------------------------------------------------
def test_live_child_survives_large_messages_from_two_threads():
    from sonardesk.core.live.process import LiveProcess
    got = []
    lp = LiveProcess("sonardesk.core.live.process:echo_worker", (), lambda i, r, lat: got.append((i, r)))
    assert lp.ready.wait(20)
    big = "x" * 300_000                                  # > 64 kB: one write() is not atomic
    stop = threading.Event()

    def controls():
        for _ in range(20):
            lp.control("payload", big)
    t = threading.Thread(target=controls)
    t.start()
    for i in range(60):
        lp.offer(i, np.full(40_000, i, np.uint16))
        threading.Event().wait(0.003)
    t.join()
    stop.set()
    lp.offer(999, np.zeros(4, np.uint16))
    deadline = threading.Event()
    for _ in range(200):
        if got and got[-1][0] == 999:
            break
        deadline.wait(0.05)
    assert lp.alive and not lp.errors and not lp.warnings
    assert got[-1] == (999, (0, 20)), "every control message arrived whole, frames still answered"
    lp.stop()


def test_stopping_a_live_child_that_is_slow_to_die_never_raises():
    """Closing the window stops the live classifier's child; on a loaded machine a killed child that was
    still loading torch outlived the 3 s wait, and the close raised TimeoutExpired (seen in a test run)."""
    import subprocess
    from sonardesk.core.live.process import LiveProcess
    lp = LiveProcess("sonardesk.core.live.process:echo_worker", (), lambda *a: None, name="slow")
    assert lp.ready.wait(20)
    real, calls = lp._p, []

    class SlowToDie:                       # the real child behind a wait that times out until it has been killed twice over
        stdin = real.stdin

        def wait(self, timeout=None):
            calls.append(timeout)
            if timeout is not None:
                raise subprocess.TimeoutExpired("child", timeout)
            return real.wait()

        def kill(self):
            calls.append("kill")
            real.kill()
    lp._p = SlowToDie()
    lp.stop()                              # the fake's waits time out at once: no real wait here
    assert calls[:3] == [3.0, "kill", 10.0]
    assert lp.errors and "had not ended 10 s after it was killed" in lp.errors[0]
    assert real.wait(timeout=20) is not None, "the kill was sent and the child ended"


def test_a_live_child_builds_and_answers_while_other_programs_keep_every_core_busy():
    """Built under SCHED_IDLE, a child got next to no CPU while other programs kept the cores busy and was
    not ready after 30 s (the live scorer, seen while a benchmark ran). It now builds at niceness 10 and
    only then yields the cores."""
    import os
    import subprocess
    import sys
    import time
    from sonardesk.core.live.process import LiveProcess
    spin = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 1)]
    lp = None
    try:
        time.sleep(0.3)                      # the spinners hold the cores
        got = []
        lp = LiveProcess("sonardesk.core.live.process:echo_worker", (0.5,), lambda i, r, lat: got.append(r), name="busy")
        assert lp.ready.wait(40) and lp.failed is None, "the child built its worker though every core was busy"
        if hasattr(os, "SCHED_IDLE") and os.path.isdir(f"/proc/{lp._p.pid}/task"):
            policies = {int(t): os.sched_getscheduler(int(t)) for t in os.listdir(f"/proc/{lp._p.pid}/task")}
            assert set(policies.values()) == {os.SCHED_IDLE}, f"once built, every thread yields the cores: {policies}"
        for p in spin:
            p.kill()
            p.wait(timeout=10)
        lp.offer(7, np.array([7]))
        deadline = time.time() + 20
        while not got and time.time() < deadline:
            time.sleep(0.02)
        assert got == [(7, 0)]
    finally:
        for p in spin:
            p.kill()
        if lp is not None:
            lp.stop()


def test_a_live_child_says_whether_it_is_starting_running_failed_or_stopped():
    from sonardesk.core.live.process import LiveProcess
    lp = LiveProcess("sonardesk.core.live.process:echo_worker", (0.3,), lambda *a: None, name="states")
    assert lp.state in ("starting", "running") and lp.waiting == 0
    lp.offer(1, np.array([1]))                    # while it builds: the frame waits in the slot
    assert lp.ready.wait(20) and lp.state == "running" and lp.stats()["state"] == "running"
    lp.stop()
    assert lp.state == "stopped"
    bad = LiveProcess("sonardesk.core.live.process:no_such_builder", (), lambda *a: None, name="bad")
    assert bad.ready.wait(20) and bad.state == "failed" and "no_such_builder" in bad.failed
    bad.stop()


def test_an_unusable_model_does_not_kill_the_live_child(sim_pool_x):
    from sonardesk.core.live.process import LiveProcess
    got = []
    lp = LiveProcess("sonardesk.core.segments.live:open_live_classifier", (str(sim_pool_x), '{"format": "bogus"}', 0.5, 0),
                     lambda i, r, lat: got.append(i))
    assert lp.ready.wait(60)
    assert lp.failed is None and lp.warnings and "model unusable" in lp.warnings[0]
    lp.control("model", "not json at all")
    lp.offer(3, 3)
    for _ in range(200):
        if got:
            break
        threading.Event().wait(0.05)
    assert got == [3] and lp.alive and len(lp.warnings) == 2
    lp.stop()


# --- 5. label provenance is a closed type --------------------------------------------------------------------
def _blocks(s, idx, n=3):
    """n small square segments at fixed polar places on frame idx (the same places on every frame)."""
    from sonardesk.core.segments.features import describe_all
    from sonardesk.core.segments.pipeline import frame_segments, store_segments
    from sonardesk.core.segments.segmenter import Segment
    segs = []
    for k in range(n):
        bb, mm = np.meshgrid(np.arange(20 + 25 * k, 26 + 25 * k), np.arange(10 + 15 * k, 16 + 15 * k), indexing="ij")
        segs.append(Segment(bb.ravel().astype(np.int32), mm.ravel().astype(np.int32), (20 + 25 * k, 10 + 15 * k), 0.0))
    store_segments(s, idx, segs, describe_all(s.frames[idx], segs))
    return frame_segments(s, idx)


def _two_frames_with_segments(s):
    return _blocks(s, 10), _blocks(s, 11)


def test_unconfirmed_labels_never_seed_propagation_or_training(pool_x_copy):
    from sonardesk.core.segments.pipeline import labelled_training_set
    from sonardesk.core.segments.propagation import nearest_labelled_frame, propagate
    with Session.open(pool_x_copy) as s:
        a, _ = _two_frames_with_segments(s)
        cid = s.classes()[0].id
        s.commands.push(LabelSegments([a[0].id], cid, source=LabelSource.PROPAGATED))
        assert nearest_labelled_frame(s, 11, 1) is None and propagate(s, 10, 11) == []
        assert labelled_training_set(s, ["width"])[1].size == 0
        s.commands.push(LabelSegments([a[0].id], cid, source=LabelSource.PROPAGATION_CONFIRMED))
        assert nearest_labelled_frame(s, 11, 1) == 10
        assert labelled_training_set(s, ["width"])[1].size == 1
        with pytest.raises(InputError):
            LabelSegments([a[0].id], cid, source="operator-confirmed")    # the old misspelling
        with pytest.raises(sqlite3.IntegrityError, match="unknown label source"):
            with s.store.transaction() as c:                                # the file itself refuses it
                c.execute("UPDATE segment_labels SET source='suggested-accepted'")


def test_v3_sources_migrate_to_the_enum(tmp_path):
    p = tmp_path / "old.sonardesk"
    st = SessionStore.create(p, version=3)
    with st.transaction() as c:
        c.execute("INSERT INTO segments(id, frame_idx, run_id, bbox, n_px, mask, features) VALUES (1,0,1,'[]',1,x'',"
                  "'{}'), (2,0,1,'[]',1,x'','{}'), (3,0,1,'[]',1,x'','{}')")
        c.execute("INSERT INTO classes(id, name, color, ord) VALUES (1, 'fish', '#fff', 0), (2, 'pole', '#000', 1)")
        c.executemany("INSERT INTO segment_labels VALUES (?, 1, ?, NULL, 0)",
                      [(1, "operator-confirmed"), (2, "suggested-accepted"), (3, "whatever")])
        c.execute("INSERT INTO scores VALUES (0, 'atrous', 0.5)")
    st.close()
    with Session.open(p) as s:
        assert s.store.schema_version == SCHEMA_VERSION and backup_path(p, 3).exists()
        srcs = {sid: v[1] for sid, v in s.segment_labels().items()}
        assert srcs == {1: LabelSource.PROPAGATION_CONFIRMED, 2: LabelSource.SUGGESTION_ACCEPTED, 3: LabelSource.PROPAGATED}
        assert {c.name: c.dynamic for c in s.classes()} == {"fish": True, "pole": False}
        assert [w.key for w in s.score_models()] == ["atrous"]
    with Session.open(backup_path(p, 3)) as old:        # the backup is the untouched v3 file (opening migrates a copy)
        pass


# --- 6. the session file alone is complete; copies, backups, durability ------------------------------------------
def test_closed_session_file_alone_holds_everything(pool_x_copy, tmp_path):
    with Session.open(pool_x_copy) as s:
        a, _ = _two_frames_with_segments(s)
        s.commands.push(LabelSegments([a[0].id], s.classes()[1].id))
    assert not (pool_x_copy.parent / (pool_x_copy.name + "-wal")).exists() or \
        (pool_x_copy.parent / (pool_x_copy.name + "-wal")).stat().st_size == 0
    only = tmp_path / "only-the-file.sonardesk"
    shutil.copy(pool_x_copy, only)                      # the -wal left behind, as a user copying the file does
    with Session.open(only) as s:
        assert len(s.segment_labels()) == 1


def test_operator_commands_commit_with_synchronous_full(empty_session):
    seen = []

    class Probe(RenameClass):
        def do(self, s):
            seen.append(s.store.conn.execute("PRAGMA synchronous").fetchone()[0])
            super().do(s)
    empty_session.commands.push(Probe(empty_session.classes()[0].id, "pole-2"))
    assert seen == [2]                                   # FULL
    assert empty_session.store.conn.execute("PRAGMA synchronous").fetchone()[0] == 1   # NORMAL again


def test_a_failed_transaction_reports_the_real_error(empty_session):
    with pytest.raises(ZeroDivisionError):
        with empty_session.store.transaction() as c:
            c.execute("ROLLBACK")                        # the outer ROLLBACK will now fail too
            1 / 0


def test_save_a_copy_while_another_process_labels(pool_x_copy, tmp_path):
    with Session.open(pool_x_copy) as s:
        _two_frames_with_segments(s)
    code = ("import sys; from sonardesk.core.session import Session, LabelSegments\n"
            "s = Session.open(sys.argv[1], check=False)\n"
            "ids = [sid for sid, f, _ in s.all_segment_features()]\n"
            "cls = [c.id for c in s.classes()]\n"
            "print('go', flush=True)\n"
            "for k in range(300):\n"
            "    s.commands.push(LabelSegments([ids[k % len(ids)]], cls[k % len(cls)]))\n"
            "s.close()\n")
    p = subprocess.Popen([sys.executable, "-c", code, str(pool_x_copy)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "go"
    copies = []
    with Session.open(pool_x_copy, check=False) as s:
        while p.poll() is None and len(copies) < 5:
            copies.append(s.save_copy(tmp_path / f"copy{len(copies)}.sonardesk"))
        with pytest.raises(UserError):
            s.save_copy(pool_x_copy)
    p.wait(timeout=60)
    assert p.returncode == 0 and copies
    for c in copies:
        assert not (c.parent / (c.name + "-wal")).exists()
        with Session.open(c) as cs:                    # integrity checked on open
            assert len(cs) == 40


# --- 7. fan folders without a range ----------------------------------------------------------------------
def test_fan_folder_without_range_says_it_is_assumed(tmp_path):
    from sonardesk.core.io import import_folder
    src = watertank_slice(tmp_path, 2)
    rep = import_folder(src, tmp_path / "a.sonardesk")
    assert rep["range_assumed"] and any("1 cm per pixel assumed" in w for w in rep["warnings"])
    rep = import_folder(src, tmp_path / "b.sonardesk", fan_range_m=10.0)
    assert not rep["range_assumed"] and not rep["warnings"]
    with Session.open(tmp_path / "a.sonardesk") as s:
        assert s.range_assumed
    with Session.open(tmp_path / "b.sonardesk") as s:
        assert not s.range_assumed


# --- classes carry their behaviour -----------------------------------------------------------------------------
def test_class_metadata_lives_with_the_class(pool_x_copy):
    from sonardesk.core.segments.semantic_map import dynamic_classes
    with Session.open(pool_x_copy) as s:
        a, _ = _two_frames_with_segments(s)
        pole = s.class_by_name("pole")
        s.commands.push(RenameClass(pole.id, "mooring post"))
        post = s.class_by_name("mooring post")
        assert not post.dynamic and post.color == pole.color and "mooring post" not in dynamic_classes(s)
        s.commands.push(EditClass(post.id, color="#123456", dynamic=True))
        assert s.class_by_name("mooring post").dynamic and "mooring post" in dynamic_classes(s)
        s.commands.push(LabelSegments([a[0].id], post.id))
        s.commands.push(DeleteClass(post.id))
        assert s.class_by_name("mooring post") is None and not s.segment_labels()
        s.commands.undo()
        assert s.class_by_name("mooring post").color == "#123456" and len(s.segment_labels()) == 1


def test_compound_is_one_undo_step(pool_x_copy):
    with Session.open(pool_x_copy) as s:
        a, _ = _two_frames_with_segments(s)
        cid = s.classes()[0].id
        s.commands.push(Compound("accept", [LabelSegments([g.id], cid) for g in a[:3]]))
        assert len(s.segment_labels()) == min(3, len(a))
        s.commands.undo()
        assert not s.segment_labels() and not s.commands.can_undo


# --- errors: expected ones are one line, bugs are not hidden -----------------------------------------------------
def test_only_named_errors_are_user_messages():
    assert user_message(KeyError("x")) is None and user_message(ValueError("bad")) is None
    assert user_message(sqlite3.OperationalError("disk I/O error")) is None
    assert user_message(NotFound("unknown scenario 'y'")) == "unknown scenario 'y'"
    assert user_message(FileNotFoundError(2, "No such file", "/x")) == "/x: No such file"
