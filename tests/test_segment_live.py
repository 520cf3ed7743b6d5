"""Objects named on the live view: the live classifier (core), its bounded worker, and the overlay while
a dive plays at the sonar's rate in the window."""

import os
import threading
import time

import numpy as np
import pytest
from PySide6 import QtCore

from sonardesk.core.live.priority import LivePriority
from sonardesk.core.live.worker import LiveWorker
from sonardesk.core.segments.classifier import ClassifierConfig, SegmentClassifier
from sonardesk.core.segments.live import LiveClassifier
from sonardesk.core.segments.pipeline import ensure_frame_segments, labelled_training_set, save_model, segment_frame, \
    pattern_for
from sonardesk.core.session import LabelSegments, Session
from sonardesk.core.session.ground_truth import GroundTruth


def label_from_truth(s: Session, frames) -> int:
    """Label stored segments with the class of the simulated object most of their pixels lie on."""
    gt, n = GroundTruth(s), 0
    for i in frames:
        g = gt.frame(i)
        for seg in ensure_frame_segments(s, i):
            b, m = seg.pixels()
            ids = g["mask"][b, m]
            ids = ids[ids > 0]
            if ids.size:
                c = s.class_by_name(g["objects"][int(np.bincount(ids).argmax()) - 1]["class"])
                if c:
                    s.commands.push(LabelSegments([seg.id], c.id))
                    n += 1
    return n


@pytest.fixture(scope="module")
def marina_live(tmp_path_factory):
    from sonardesk.core.sim import simulate
    p = tmp_path_factory.mktemp("live") / "marina.sonardesk"
    s = simulate("marina", p, seed=5, frames=40, beams=192, bins=300)
    assert label_from_truth(s, range(0, 40, 4)) >= 10
    cfg = ClassifierConfig.named("best", 3)
    X, y, _ = labelled_training_set(s, list(cfg.features))
    save_model(s, SegmentClassifier.train(X, y, cfg), "test")
    s.close()
    return p


def test_live_classifier_names_the_segments_the_store_would_hold(marina_live):
    s = Session.open(marina_live)
    try:
        live = LiveClassifier(s)
        r = live.classify(17)
        segs, feats = segment_frame(s, 17, pattern=pattern_for(s, 17))
        assert [g.n_px for g in segs] == [int(g.mask.sum()) for g in r.segments]       # same segmentation
        assert set(r.classes) <= set(live.model.classes) and len(r.classes) == len(r.segments)
        assert np.all((r.confidence >= 0) & (r.confidence <= 1)) and r.compute_ms > 0
        # mostly right against the simulator's truth (the model saw other frames)
        g = GroundTruth(s).frame(17)
        right = total = 0
        for seg, c in zip(r.segments, r.classes):
            b, m = seg.pixels()
            ids = g["mask"][b, m]
            ids = ids[ids > 0]
            if ids.size:
                total += 1
                right += c == g["objects"][int(np.bincount(ids).argmax()) - 1]["class"]
        assert total >= 3 and right / total >= 0.5
        live.min_confidence = 1.01                   # nothing is that sure: drawn unnamed
        assert all(c is None for c in live.classify(17).classes)
    finally:
        s.close()


def test_live_process_classifies_in_a_child_and_reports_bad_frames(marina_live):
    from sonardesk.core.segments.live import start_live_classifier
    s = Session.open(marina_live)
    got = []
    try:
        live = start_live_classifier(s, None, 0.0, got.append)
        assert live.ready.wait(30) and live.failed is None
        if hasattr(os, "SCHED_IDLE"):          # the child only takes what the display and recorder leave
            assert os.sched_getscheduler(live._p.pid) == os.SCHED_IDLE
            if os.path.isdir(f"/proc/{live._p.pid}/task"):   # and so do the pools its libraries started
                policies = {int(t): os.sched_getscheduler(int(t)) for t in os.listdir(f"/proc/{live._p.pid}/task")}
                assert set(policies.values()) == {os.SCHED_IDLE}, policies
        live.offer(3, 3)
        live.offer(4, 4)                      # waits for 3; a newer one would replace it
        live.offer(5, 5)
        deadline = time.time() + 20
        while len(got) < 2 and time.time() < deadline:
            time.sleep(0.02)
        assert [r.frame_idx for r in got] == [3, 5] and live.dropped == 1
        assert got[0].segments and all(c is None for c in got[0].classes)          # no model: unnamed
        assert [int(g.mask.sum()) for g in got[0].segments] == [g.n_px for g in segment_frame(s, 3, pattern=pattern_for(s, 3))[0]]
        live.offer(10_000, 10_000)            # no such frame: reported, and the child lives on
        deadline = time.time() + 10
        while not live.errors and time.time() < deadline:
            time.sleep(0.02)
        assert live.errors and "frame 10000" in live.errors[0] and live.alive
        live.stop()
        assert not live.alive
    finally:
        s.close()


def test_messages_larger_than_a_pipe_arrive_whole():
    """A pipe hands out at most what it holds (64 kB): a live result of a big frame is read until complete."""
    import os
    from sonardesk.core.live.process import read_message, write_message
    r, w = os.pipe()
    big = {"mask": np.arange(3_000_000, dtype=np.int16), "n": 7}
    with os.fdopen(r, "rb", buffering=0) as rf, os.fdopen(w, "wb", buffering=0) as wf:
        t = threading.Thread(target=lambda: (write_message(wf, big), write_message(wf, ("small",))))
        t.start()
        got = read_message(rf)
        assert got["n"] == 7 and np.array_equal(got["mask"], big["mask"])
        assert read_message(rf) == ("small",)
        t.join()


def test_live_worker_keeps_the_newest_frame_when_behind():
    got = []
    gate = threading.Event()

    def slow(x):
        gate.wait(2)
        return x * 10

    w = LiveWorker(slow, lambda i, r, lat: got.append((i, r)), maxsize=1, keep="newest")
    try:
        for i in range(6):                       # the first is taken at once; the rest replace each other
            w.offer(i, i)
            time.sleep(0.02)
        gate.set()
        deadline = time.time() + 3
        while (w.done < 2) and time.time() < deadline:
            time.sleep(0.01)
        assert got[0] == (0, 0) and got[-1] == (5, 50) and len(got) == 2
        assert w.dropped == 4 and w.stats()["done"] == 2
    finally:
        w.stop()
    bad = LiveWorker(lambda x: 1 / x, lambda *a: None)
    bad.offer(3, 0)
    deadline = time.time() + 2
    while not bad.errors and time.time() < deadline:
        time.sleep(0.01)
    bad.stop()
    assert bad.errors and "frame 3" in bad.errors[0]            # reported, and the worker lived on


def test_live_overlay_names_objects_while_the_dive_plays(qtbot, tmp_path, marina_live, artifacts):
    import shutil
    from sonardesk.app.main_window import MainWindow
    dst = tmp_path / "m.sonardesk"
    shutil.copy(marina_live, dst)
    w = MainWindow(QtCore.QSettings(str(tmp_path / "s.ini"), QtCore.QSettings.IniFormat), with_3d=False)
    qtbot.addWidget(w)
    w.resize(1600, 1000)
    w.show()
    w.set_session(Session.open(dst))
    w.docks["Segments"].show()
    w.docks["Segments"].raise_()
    p = w.segment_panel
    qtbot.waitUntil(lambda: p.isVisible() and p._last_frame is not None, timeout=5000)
    qtbot.waitUntil(lambda: p.live is not None and p.live.ready.is_set(), timeout=30000)   # the child started
    assert p.live.failed is None and p.live.priority is LivePriority.BACKGROUND          # the default
    # File > Live work priority > Shared: on a loaded CI machine under software rendering no core is idle
    # while the dive plays, and a background child names nothing (test_live_priority.py); the choice is
    # remembered, and the running child is replaced by one at the new priority
    w.live_priority_actions[LivePriority.SHARED].trigger()
    assert w.settings.value("Live/priority") == "shared" and p.live is None
    assert "restart" in w.statusBar().currentMessage()
    w.session.current_index = 1
    qtbot.waitUntil(lambda: p.live is not None and p.live.ready.is_set(), timeout=30000)
    assert p.live.failed is None and p.live.priority is LivePriority.SHARED
    qtbot.waitUntil(lambda: not p.live._busy and not p.live.waiting, timeout=5000)
    before = p.live.done + p.live.dropped                  # frame 1, offered on the way here
    results = []
    p._live_ready.connect(results.append)
    shots = []

    def maybe_shoot(res):
        if not shots and p.overlay.any_frame and p.overlay.n_texts >= 2:
            shots.append(w.grab())
    p._live_ready.connect(maybe_shoot, QtCore.Qt.QueuedConnection)
    offered = [0]
    real_offer = p.live.offer

    def counted_offer(*a):
        offered[0] += 1
        return real_offer(*a)
    p.live.offer = counted_offer
    # how far it keeps up is a benchmark figure (bench_live_segments.py); here: it names frames while the
    # dive plays (played again, at most three times, on a machine too loaded to name ten in one pass), and
    # every frame it did not name was dropped and counted (newest kept), never lost silently
    plays = 0
    while plays < 3 and len(results) < 10:
        w.session.current_index = 0
        w.timeline.play()
        qtbot.waitUntil(lambda: not w.timeline.clock.playing, timeout=20000)
        plays += 1
        assert p.live is not None and p.live.errors == [] and p.live.alive
        qtbot.waitUntil(lambda: not p.live._busy, timeout=5000)
        assert p.live.done + p.live.dropped - before == offered[0], (p.live.done, p.live.dropped, before, offered)
    assert len(results) >= 10, f"{len(results)} live results in {plays} plays of {len(w.session)} frames"
    for k in range(1, len(results)):            # each play names in order
        assert results[k].frame_idx > results[k - 1].frame_idx or results[k].frame_idx < 5
    assert np.median([r.latency_ms for r in results]) < 1000      # no queue builds up (the 20 Hz figure: bench_live_segments.py)
    assert shots, "class names were drawn on the live view"
    shots[0].save(str(artifacts / "segments_live.png"))
    # the named objects are placed in the world as the dive plays: live poles lie near true poles
    p.live_map.publish(w.session)
    live_poles = [o["xyz"] for o in w.session.live_map["static"] if o["class"] == "pole"]
    true_poles = np.array([o["position"] for o in GroundTruth(w.session).frame(0)["objects"] if o["class"] == "pole"])
    assert live_poles, "no live pole on the map"
    near = [np.min(np.linalg.norm(true_poles[:, :2] - np.array(q[:2]), axis=1)) for q in live_poles]
    assert np.median(near) < 1.5, near
    w.docks["Map"].show()
    w.docks["Map"].raise_()
    qtbot.waitUntil(lambda: "live:" in w.panels["Map"].info.text(), timeout=3000)
    qtbot.wait(100)
    w.panels["Map"].grab().save(str(artifacts / "live_map.png"))
    # stopping on a frame hands it to labelling (stored segments, not the live view)
    qtbot.waitUntil(lambda: p._last_frame == w.session.current_index, timeout=5000)
    assert not p.overlay.any_frame
    p.live._p.kill()                                           # the live process dies: the panel starts another
    p.live._p.wait()
    w.session.current_index = 3
    qtbot.waitUntil(lambda: "restarting" in p.live_label.text(), timeout=3000)
    w.session.current_index = 4
    qtbot.waitUntil(lambda: p.live is not None and p.live.alive and p.live.ready.is_set(), timeout=30000)
    child = p.live
    w.close()
    assert not child.alive                                     # closing the window ends the live process


def test_cli_live_names_objects_frame_by_frame(marina_live, tmp_path):
    import json
    import shutil
    import subprocess
    import sys
    dst = tmp_path / "m.sonardesk"
    shutil.copy(marina_live, dst)
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "segments", "live", str(dst), "--frames", "10:14", "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["frames"] == 4 and [f["frame"] for f in d["per_frame"]] == [10, 11, 12, 13]
    assert sum(d["named"].values()) >= 4 and set(d["named"]) <= {"pole", "boat hull", "stone", "fish", "swimmer", "wharf"}
    assert all(0.5 <= o["confidence"] <= 1 for f in d["per_frame"] for o in f["objects"])
    empty = tmp_path / "e.sonardesk"
    Session.create(empty).close()
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "segments", "live", str(empty)], capture_output=True, text=True)
    assert r.returncode == 2 and "no segment model" in r.stderr and len(r.stderr.strip().splitlines()) == 1
