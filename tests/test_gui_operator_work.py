"""Issue 11 in the window: bugs show their traceback, copies while open, cancelled scoring, the network
chooser, class editing, assumed ranges, and the insonification estimate off the GUI thread."""

import numpy as np
import pytest

pytest.importorskip("pytestqt")
from PySide6 import QtCore, QtWidgets  # noqa: E402

from conftest import watertank_slice  # noqa: E402
from sonardesk.core.session import Session  # noqa: E402


@pytest.fixture
def win(make_window, pool_x_copy):
    return make_window(pool_x_copy)


def test_a_bug_shows_one_line_with_details_and_the_log(win, qtbot, tmp_path):
    w = win.run_job("boom", lambda progress: {}["no such key"])
    qtbot.waitUntil(lambda: w.isFinished() and getattr(win, "_last_error", None) is not None, timeout=5000)
    box = win._last_error
    assert box.text() == "KeyError: 'no such key'"
    assert "Traceback" in box.detailedText() and str(tmp_path / "logs") in box.informativeText()
    assert "no such key" in (tmp_path / "logs" / "sonardesk.log").read_text()
    box.close()


def test_an_expected_error_is_one_line_without_details(win, qtbot, tmp_path):
    win.open_path(str(tmp_path / "missing.sonardesk"))
    qtbot.waitUntil(lambda: getattr(win, "_last_error", None) is not None, timeout=5000)
    assert "no such file" in win._last_error.text() and not win._last_error.detailedText()
    win._last_error.close()


def test_save_a_copy_while_open(win, qtbot, tmp_path):
    dest = tmp_path / "saved-copy.sonardesk"
    assert dest != win.session.path
    win.save_copy(str(dest))
    qtbot.waitUntil(lambda: dest.exists() and not win.workers, timeout=10000)
    assert "copy saved to" in win.statusBar().currentMessage()
    with Session.open(dest) as c:
        assert len(c) == len(win.session) > 0


def test_a_copy_onto_the_open_session_is_refused_and_the_job_list_empties(win, qtbot):
    """A job that ends at once still reports its end (it used to finish before the window listened,
    and stayed in the window's job list for good)."""
    n = len(win.session)
    win.save_copy(str(win.session.path))
    qtbot.waitUntil(lambda: getattr(win, "_last_error", None) is not None and not win.workers, timeout=10000)
    assert "open session itself" in win._last_error.text()
    win._last_error.close()
    for _ in range(20):
        win.run_job("instant", lambda progress: None)
    qtbot.waitUntil(lambda: not win.workers, timeout=10000)
    assert len(win.session) == n


def test_cancelled_scoring_in_the_window(win, qtbot):
    from sonardesk.core.informative import weights
    choice = weights.chosen(win.session)
    win.score_session()
    w = win.workers[-1]
    w.cancel()
    qtbot.waitUntil(lambda: w.isFinished(), timeout=30000)
    qtbot.wait(50)
    n = win.session.scored_count(choice.id)
    assert w.was_cancelled or n == len(win.session)
    if w.was_cancelled:
        assert "kept" in win.statusBar().currentMessage() or "cancelled" in win.statusBar().currentMessage()
        assert n < len(win.session) and np.isnan(win.session.scores(choice.id)).sum() == len(win.session) - n


def test_network_chooser_lists_bundled_and_trained(win, qtbot):
    from sonardesk.core.informative import weights
    from sonardesk.core.informative.networks import build
    from sonardesk.core.proposal.queue_defaults import queue_defaults
    p = win.proposal_panel
    assert p.network_box.count() == 1 and "bundled" in p.network_box.itemText(0)
    tuned = queue_defaults()
    assert (p.t_info.value(), p.persist.value()) == (round(tuned.t_info, 3), tuned.persist)
    p.t_info.setValue(0.5)                     # the operator's own value stays while the network does
    win.session.events.models_changed.emit()
    assert p.t_info.value() == 0.5
    # weights trained in the session bring their own pair: their suggested T_info, the paper's persist 1
    trained = weights.store_trained(win.session, build("atrous"), "atrous", {}, {"suggested_t_info": 0.8})
    qtbot.wait(50)
    assert p.network_box.count() == 2 and p.network.id == trained.id
    assert (p.t_info.value(), p.persist.value()) == (0.8, 1) and "suggested" in p.t_info.toolTip()
    p.network_box.setCurrentIndex(0)
    p._network_chosen(0)
    assert weights.chosen(win.session).model_id is None and p.network.model_id is None
    assert (p.t_info.value(), p.persist.value()) == (round(tuned.t_info, 3), tuned.persist)
    assert "tune_queue" in p.t_info.toolTip()


def test_a_network_trained_in_the_window_brings_its_own_t_info(win, qtbot):
    """Train network… holds back the latest fifth of the labelled frames to calibrate the scores and
    suggest a T_info; the Proposals panel takes the new network's pair."""
    from sonardesk.core.informative import weights
    from sonardesk.core.session import SetFrameInformative
    p = win.proposal_panel
    for f in range(32, 40):                  # the operator's word on the latest frames, both kinds
        win.session.commands.push(SetFrameInformative(f, f % 2 == 0))
    win.train_network()
    qtbot.waitUntil(lambda: not win.workers and p.network is not None and p.network.model_id is not None, timeout=120000)
    (m,) = [m for m in win.session.models(weights.KIND) if m.id == p.network.model_id]
    assert m.params["held_back_frames"] == 8 and "by frame index" in m.params["held_back_rule"]
    q = weights.queue_pair(win.session)
    assert (p.t_info.value(), p.persist.value()) == (round(q.t_info, 3), 1)
    assert q.source == "weights" and q.t_info == m.params["suggested_t_info"]


def test_class_editor_edits_are_undoable(win, qtbot):
    ed, s = win.segment_panel.class_list, win.session
    pole = s.class_by_name("pole")
    ed.recolour(pole.id, "#abcdef")
    ed.set_dynamic(pole.id, True)
    assert s.class_by_name("pole").color == "#abcdef" and s.class_by_name("pole").dynamic
    assert "moving" in ed.item(0).text()
    ed.delete(pole.id, confirm=False)
    assert s.class_by_name("pole") is None and ed.count() == 5
    for _ in range(3):
        win.act_undo.trigger()
    assert s.class_by_name("pole").color != "#abcdef" and not s.class_by_name("pole").dynamic


def test_first_stop_estimates_the_pattern_off_the_gui_thread(win, qtbot):
    p, s = win.segment_panel, win.session
    win.docks["Segments"].raise_()
    qtbot.waitUntil(lambda: p._last_frame is not None, timeout=20000)   # estimated in a thread, then loaded
    from sonardesk.core.segments.pipeline import pattern_for
    assert pattern_for(s, 0, estimate=False) is not None


def test_assumed_range_is_said_and_can_be_set(win, qtbot, tmp_path):
    from sonardesk.core.io import import_folder
    src = watertank_slice(tmp_path, 2)
    import_folder(src, tmp_path / "wt.sonardesk")
    win.set_session(Session.open(tmp_path / "wt.sonardesk"))
    fp = win.panels["Frame"]
    assert "assumed" in fp.values["range"].text() and fp.range_btn.isVisibleTo(fp)
    assert "assumed" in win.statusBar().currentMessage()
    r0 = win.session.frames[0].ranges[-1]
    win.session.set_max_range(12.0)
    assert win.session.frames[0].ranges[-1] == pytest.approx(12.0) and not win.session.range_assumed
    assert "assumed" not in fp.values["range"].text() and not fp.range_btn.isVisibleTo(fp)
    win.act_undo.trigger()
    assert win.session.frames[0].ranges[-1] == pytest.approx(r0) and win.session.range_assumed
