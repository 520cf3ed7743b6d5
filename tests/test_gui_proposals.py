"""The proposal queue panel and the feature annotator, driven by qtbot clicks."""

import numpy as np
import pytest
from PySide6 import QtCore, QtWidgets

from sonardesk.core.session import Session
from sonardesk.core.session.ground_truth import GroundTruth


@pytest.fixture
def win(qtbot, tmp_path, pool_x_copy):
    from sonardesk.app.main_window import MainWindow
    w = MainWindow(QtCore.QSettings(str(tmp_path / "s.ini"), QtCore.QSettings.IniFormat), with_3d=False)
    qtbot.addWidget(w)
    w.show()
    w.resize(1500, 950)
    s = Session.open(pool_x_copy)
    from sonardesk.core.informative import weights
    s.set_scores(weights.chosen(s).id, np.arange(len(s)), GroundTruth(s).informative().astype(float) * 0.995)
    w.set_session(s)
    qtbot.wait(200)
    yield w
    w.close()


def _click_polar(qtbot, view, r, th, button=QtCore.Qt.LeftButton):
    x, y = view.to_view(r, th)
    scene_pt = view.plot.vb.mapViewToScene(QtCore.QPointF(float(x), float(y)))
    widget_pt = view.glw.mapFromScene(scene_pt)
    qtbot.mouseClick(view.glw.viewport(), button, QtCore.Qt.NoModifier, widget_pt)


def test_queue_proposes_and_annotator_takes_clicks(win, qtbot, artifacts):
    p, s, ann = win.proposal_panel, win.session, win.annotator
    p.t_motion.setValue(0.5)
    p.reset()
    for i in range(len(s)):
        s.current_index = i          # frames arrive (as in playback)
    assert p.policy.candidates, "informative frames above T_info become candidates"
    p.ready()
    assert p.current is not None and ann.active_frame == p.current.frame
    assert s.current_index == p.current.frame
    qtbot.wait(100)
    f = win.sonar_view.frame
    pts = [(f.ranges[int(f.n_bins * a)], f.bearings[int(f.n_beams * b)]) for a, b in ((0.3, 0.3), (0.5, 0.5), (0.6, 0.7), (0.4, 0.6))]
    for r, th in pts:
        _click_polar(qtbot, win.sonar_view, r, th)
    assert len(ann.points) == 4
    for (r, th), (r2, th2) in zip(pts, ann.points):
        assert r2 == pytest.approx(r, abs=0.1) and th2 == pytest.approx(th, abs=0.02)   # sub-pixel, from the click
    _click_polar(qtbot, win.sonar_view, *pts[-1], button=QtCore.Qt.RightButton)   # right-click deletes
    assert len(ann.points) == 3
    assert win.statusBar().currentMessage().startswith("3 feature(s)")               # and says so
    win.resize(1600, 1000)
    qtbot.wait(100)
    win.grab().save(str(artifacts / "feature_annotation.png"))
    frame = p.current.frame
    win.enter_pressed()
    feats = s.features(frame)
    assert len(feats) == 3
    assert s.annotation_ms(frame) > 0
    assert p.policy.annotated == 1 and p.current is None and p.progress.value() == 1
    assert [q.status for q in s.proposals() if q.frame_idx == frame] == ["annotated"]
    win.act_undo.trigger()                               # the queue's bookkeeping, then the clicks
    assert [q.status for q in s.proposals() if q.frame_idx == frame] == ["proposed"]
    win.act_undo.trigger()
    assert s.features(frame) == []


def test_escape_skips_and_too_few_features_are_refused(win, qtbot):
    p, s, ann = win.proposal_panel, win.session, win.annotator
    p.t_motion.setValue(0.0)
    p.reset()
    for i in range(len(s)):
        s.current_index = i
    p.ready()
    frame = p.current.frame
    f = win.sonar_view.frame
    _click_polar(qtbot, win.sonar_view, f.ranges[50], f.bearings[30])
    assert not ann.accept()              # fewer than 3 features
    win.escape_pressed()
    assert ann.active_frame is None and p.policy.annotated == 0
    assert [q.status for q in s.proposals() if q.frame_idx == frame] == ["skipped"]


def test_live_scoring_while_frames_arrive(qtbot, tmp_path, pool_x_copy):
    """Unscored frames are scored off the GUI thread; scores arrive and candidates follow."""
    from sonardesk.app.main_window import MainWindow
    w = MainWindow(QtCore.QSettings(str(tmp_path / "s.ini"), QtCore.QSettings.IniFormat), with_3d=False)
    qtbot.addWidget(w)
    w.show()
    w.set_session(Session.open(pool_x_copy))
    import threading
    writers, set_scores = [], w.session.set_scores

    def spy(*a, **k):
        writers.append(threading.current_thread().name)
        return set_scores(*a, **k)
    w.session.set_scores = spy
    p = w.proposal_panel
    p.t_info.setValue(0.0)
    p.t_motion.setValue(0.0)
    p.persist.setValue(1)        # every scored frame a candidate: the scorer drops frames when busy
    p.reset()
    for i in range(10):
        w.session.current_index = i
        qtbot.wait(60)           # about 20 Hz
    qtbot.waitUntil(lambda: p.live is not None and p.live.done + p.live.dropped >= 9, timeout=30000)   # loading torch
    qtbot.waitUntil(lambda: np.isfinite(w.session.scores(p.network.id)).sum() >= 1, timeout=5000)
    assert p.policy.candidates
    assert p.live.done + p.live.dropped == 9     # frame 0 was shown before the panel had a session offer
    qtbot.waitUntil(lambda: p.live_status.text().startswith(f"Live scoring: {p.live.done} frame") and
                    f"scored, {p.live.dropped} dropped (offered while it was busy or starting)" in p.live_status.text(),
                    timeout=3000)                                        # what the operator reads
    n_done, model = p.live.done, p.network.id
    p.close_live()                               # what is pending is stored before the scorer goes
    assert p.live_status.text() == ""
    assert writers and all(n.startswith("live-scores") for n in writers), writers    # never the GUI thread
    assert np.isfinite(w.session.scores(model)).sum() == n_done
    w.close()


def test_the_view_aware_queue_takes_the_clicks_of_an_accepted_frame(win, qtbot):
    """Policy 'atrous-views': the clicks just stored become the points the next proposal triangulates."""
    p, s, ann = win.proposal_panel, win.session, win.annotator
    p.policy_box.setCurrentText("atrous-views")
    p.t_motion.setValue(0.5)
    p.reset()
    assert p.policy.name == "atrous-views" and p.policy.views is not None
    for i in range(len(s) // 2):
        s.current_index = i
    p.ready()
    assert p.current is not None
    f = win.sonar_view.frame
    for a, b in ((0.3, 0.3), (0.5, 0.5), (0.6, 0.7)):
        _click_polar(qtbot, win.sonar_view, f.ranges[int(f.n_bins * a)], f.bearings[int(f.n_beams * b)])
    win.enter_pressed()
    assert len(p.policy.points) == 3 and p.policy.annotated == 1
    for i in range(len(s) // 2, len(s)):
        s.current_index = i
    p.ready()
    assert p.current is not None and p.current.frame in {c.frame for c in p.policy.proposed}
