"""Issue 12: the window as a new user meets it. Each defect reproduced with qtbot, and the layouts."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pytestqt")
from PySide6 import QtCore, QtTest, QtWidgets  # noqa: E402

from conftest import watertank_slice  # noqa: E402
from sonardesk.core.session import LabelSegments, LabelSource, Session  # noqa: E402


@pytest.fixture
def win(make_window, pool_x_copy):
    return make_window(pool_x_copy)


def _damaged(tmp_path, sim_pool_x):
    p = tmp_path / "damaged.sonardesk"
    shutil.copy(sim_pool_x, p)
    size = p.stat().st_size
    with open(p, "r+b") as f:
        f.seek(size // 2)
        f.write(os.urandom(min(200_000, size // 3)))
    return p


# 1 -----------------------------------------------------------------------------------------------------------
def test_a_damaged_session_is_one_line_with_details_and_salvage(win, qtbot, tmp_path, sim_pool_x):
    p = _damaged(tmp_path, sim_pool_x)
    win.open_path(str(p))
    qtbot.waitUntil(lambda: getattr(win, "_last_error", None) is not None, timeout=10000)
    box = win._last_error
    assert "\n" not in box.text() and str(p) in box.text() and "Salvage" in box.text()
    assert box.sizeHint().height() < 500                        # fits any screen; the rest is under Details
    assert any(b.text() == "Salvage…" for b in box.buttons())
    box.close()
    out = tmp_path / "salvaged.sonardesk"
    win.salvage(str(p), str(out))
    qtbot.waitUntil(lambda: win.session is not None and win.session.path == out, timeout=20000)
    assert 0 < len(win.session) <= 40
    r = subprocess.run([sys.executable, "-m", "sonardesk.app", "info", str(p)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


# 2 -----------------------------------------------------------------------------------------------------------
def test_go_to_then_enter_goes_there(win, qtbot):
    box = win.timeline.jump_box
    win.activateWindow()
    box.setFocus()
    qtbot.waitUntil(lambda: box.hasFocus(), timeout=2000)
    box.lineEdit().selectAll()
    QtTest.QTest.keyClicks(box, "1.5")
    QtTest.QTest.keyClick(box, QtCore.Qt.Key_Return)
    t = win.session.frames.timestamps
    want = int(np.argmin(np.abs((t - t[0]) * 1e-9 - 1.5)))
    assert abs(win.session.current_index - want) <= 1 and win.session.current_index > 5


# 3 -----------------------------------------------------------------------------------------------------------
def test_every_panel_resets_when_another_session_opens(win, qtbot, tmp_path):
    from sonardesk.core.io import import_folder
    win.session.current_index = 12
    fp = win.panels["Frame"]
    assert "no navigation" not in fp.values["pose (N, E, D)"].text()
    win.sonar_view.readout.setText("r 3.00 m")
    win.timeline.jump_box.setValue(1.2)
    src = watertank_slice(tmp_path, 2)
    import_folder(src, tmp_path / "wt.sonardesk", fan_range_m=5.0)
    win.set_session(Session.open(tmp_path / "wt.sonardesk"))
    for k in ("pose (N, E, D)", "roll/pitch/yaw", "nav σ"):
        assert fp.values[k].text() == "no navigation in this session"
    assert win.sonar_view.readout.text() == "—" and win.timeline.jump_box.value() == 0.0
    assert "no navigation" in win.panels["Map"].info.text()
    assert "frequency" in [win.panels["Session"].tree.topLevelItem(3).child(k).text(0) for k in range(4)]
    assert [c.name for c in win.session.classes()][:3] == ["bottle", "can", "chain"]


# 4 -----------------------------------------------------------------------------------------------------------
def test_one_frame_number_everywhere(win, qtbot):
    s = win.session
    s.current_index = 17
    assert "frame 18/40" in win.timeline.time_label.text()
    assert win.panels["Frame"].values["frame"].text() == "18 of 40"
    from sonardesk.widgets.labels import frame_label
    assert frame_label(17) == "frame 18"


# 5 -----------------------------------------------------------------------------------------------------------
def _click(qtbot, view, r, th, button=QtCore.Qt.LeftButton):
    x, y = view.to_view(r, th)
    pt = view.glw.mapFromScene(view.plot.vb.mapViewToScene(QtCore.QPointF(float(x), float(y))))
    qtbot.mouseClick(view.glw.viewport(), button, QtCore.Qt.NoModifier, pt)


def test_annotation_refuses_off_frame_clicks_and_keeps_features(win, qtbot):
    from sonardesk.core.informative import weights
    from sonardesk.core.session.ground_truth import GroundTruth
    s, p, ann, v = win.session, win.proposal_panel, win.annotator, win.sonar_view
    s.set_scores(weights.chosen(s).id, np.arange(len(s)), GroundTruth(s).informative().astype(float) * 0.995)
    p.t_motion.setValue(0.1)
    p.reset()
    for i in range(len(s)):
        s.current_index = i
    assert len(p.policy.candidates) >= 2
    p.ready()
    frame = p.current.frame
    assert p.candidates.count() >= 1, "the other candidates stay listed after Ready"
    assert p.current_label.text().startswith(f"annotate frame {frame + 1} ")
    s.current_index = frame + 1 if frame + 1 < len(s) else frame - 1
    f = v.frame
    _click(qtbot, v, f.ranges[40], f.bearings[20])
    assert ann.points == [] and "not added" in win.statusBar().currentMessage()
    win.enter_pressed()
    assert "go back" in win.statusBar().currentMessage()
    selected = win.segment_panel.selected
    ann.back_to_frame()
    assert s.current_index == frame
    for k in range(3):
        _click(qtbot, v, f.ranges[30 + 20 * k], f.bearings[15 + 10 * k])
    assert len(ann.points) == 3 and win.segment_panel.selected == selected   # feature clicks select nothing
    win.enter_pressed()
    assert len(s.features(frame)) == 3 and ann.active_frame is None
    s.current_index = frame
    assert len(ann._stored.data) == 3, "accepted features stay drawn"
    assert "annotated" in p.stop_label.text()
    p.reset()                                                   # Start queue again: the frame is not proposed twice
    for i in range(len(s)):
        s.current_index = i
    assert frame not in [c.frame for c in p.policy.candidates]


# 6 -----------------------------------------------------------------------------------------------------------
def test_evaluation_splits_by_time_blocks_and_names_what_is_left_out():
    from sonardesk.core.segments.classifier import ClassifierConfig
    from sonardesk.core.segments.evaluate import evaluate, time_blocks
    rng = np.random.default_rng(0)
    frames = np.repeat(np.arange(60), 3)
    y = np.array(["a", "b", "c"] * 60)
    y[frames >= 6] = np.where(y[frames >= 6] == "c", "a", y[frames >= 6])   # 'c' only in the first frames
    F = {"width": rng.gamma(2, 1, y.size) + (y == "b") * 3, "height": rng.gamma(2, 1, y.size)}
    r = evaluate(F, y, ClassifierConfig(("width", "height")), splits=2, groups=time_blocks(frames, 10))
    assert r["split_by"].startswith("groups") and r["excluded_classes"] == ["c"] and "time block" in r["excluded_why"]["c"]


# 7 -----------------------------------------------------------------------------------------------------------
def test_imported_masks_and_boxes_are_drawn(win, qtbot, tmp_path):
    from sonardesk.core.io import import_folder
    src = watertank_slice(tmp_path, 2, start=10)
    import_folder(src, tmp_path / "wt.sonardesk", fan_range_m=5.0)
    win.set_session(Session.open(tmp_path / "wt.sonardesk"))
    qtbot.wait(100)
    shapes = win.gt_overlay._shapes
    assert any(isinstance(x, QtWidgets.QGraphicsItem) for x in shapes) and len(shapes) >= 2
    fp = win.panels["Frame"]
    assert "?" in fp.values["sonar"].text() and "unknown" in fp.values["sonar"].text()
    assert fp.values["ground truth"].text() == "unknown"


# 8 -----------------------------------------------------------------------------------------------------------
def test_display_modes_levels_and_colours(win, qtbot):
    v = win.sonar_view
    fan_range = v.plot.vb.viewRange()
    v.set_polar_mode(True)
    v.set_polar_mode(False)
    assert np.allclose(v.plot.vb.viewRange(), fan_range, rtol=0.05), "the fan comes back as it was"
    assert v.hist.axis.labelText == "dB"
    v.log_box.setChecked(False)
    v.auto_levels()
    shown = v.image.image[v.geometry.valid_mask]
    assert np.median(shown) > 15, "linear mode is not black after Auto levels (it was 6 of 255)"
    assert v.hist.axis.labelText == "counts"
    from sonardesk.core.session.palette import UNLABELLED
    cols = [c.color for c in win.session.classes()]
    assert len(set(cols)) == len(cols) and UNLABELLED not in cols


# 9 -----------------------------------------------------------------------------------------------------------
def test_accepting_a_propagated_frame_is_one_undo(win, qtbot):
    from test_operator_work import _blocks
    s, p = win.session, win.segment_panel
    segs = _blocks(s, 5)
    cid = s.classes()[0].id
    for g in segs:
        s.commands.push(LabelSegments([g.id], cid, source=LabelSource.PROPAGATED))
    s.current_index = 5
    p._load_frame()
    p.accept_pending()
    assert all(v[1] is LabelSource.PROPAGATION_CONFIRMED for v in s.segment_labels(5).values())
    win.act_undo.trigger()
    assert all(v[1] is LabelSource.PROPAGATED for v in s.segment_labels(5).values())


# 10 ----------------------------------------------------------------------------------------------------------
def test_no_developer_screens(win, qtbot):
    v = win.sonar_view
    assert not v.plot.vb.menuEnabled() and not v.hist.vb.menuEnabled()
    tree = win.panels["Session"].tree
    top = [tree.topLevelItem(k).text(0) for k in range(tree.topLevelItemCount())]
    assert top[:4] == ["Name", "File", "Recording", "Sonar"] and "schema_version" not in top
    assert "UTC" in win.panels["Frame"].values["time"].text()
    assert "t_ns" not in win.panels["Frame"].values["time"].text()
    assert "Segments" in v.legend.text() and "Ground truth" in v.legend.text()


# layouts -----------------------------------------------------------------------------------------------------
def test_layouts_switch_and_persist(win, qtbot, tmp_path, artifacts):
    win.resize(1900, 1050)
    qtbot.wait(100)
    win.set_layout("labelling")
    qtbot.wait(200)
    table = win.segment_panel.table
    assert win.docks["Segments"].isVisible() and table.height() >= 200
    assert win.docks["Segments"].width() > 0.3 * win.width()
    win.grab().save(str(artifacts / "layout_labelling.png"))
    win.set_layout("pilot")
    qtbot.wait(200)
    assert win.sonar_view.width() > 0.65 * win.width()
    win.grab().save(str(artifacts / "layout_pilot.png"))
    win.set_layout("review")
    qtbot.wait(200)
    assert win.settings.value("Layouts/current") == "review"
    win.save_layout()
    from sonardesk.app.main_window import MainWindow
    w2 = MainWindow(win.settings, with_3d=False)
    qtbot.addWidget(w2)
    assert w2.layout_name == "review" and w2.layout_actions["review"].isChecked()
    w2.close()


def test_a_click_beside_a_thin_segment_selects_it(win, qtbot):
    from test_operator_work import _blocks
    s, p, v = win.session, win.segment_panel, win.sonar_view
    segs = _blocks(s, 3)
    s.current_index = 3
    p._load_frame()
    g = segs[1]
    b, m = g.pixels()
    f = v.frame
    x, y = v.to_view(f.ranges[b.max()], f.bearings[m.max()])
    px, py = v.plot.vb.viewPixelSize()
    r, th = v.from_view(x + 3 * px, y + 3 * py)          # three screen pixels off its corner
    p.click_at(float(r), float(th))
    assert p.selected == g.id
