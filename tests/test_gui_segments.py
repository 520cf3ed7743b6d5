"""Labelling segments in the window: click/Tab selection, number keys, undo, propagation, training."""

import pytest
from PySide6 import QtCore, QtWidgets

from sonardesk.core.session import Session

from conftest import tiny_cnn


@pytest.fixture(scope="module")
def marina(tmp_path_factory):
    from sonardesk.core.sim import simulate
    p = tmp_path_factory.mktemp("mar") / "marina.sonardesk"
    simulate("marina", p, seed=4, frames=8, beams=256, bins=400).close()
    return p


@pytest.fixture
def win(qtbot, tmp_path, marina):
    import shutil
    from sonardesk.app.main_window import MainWindow
    dst = tmp_path / "m.sonardesk"
    shutil.copy(marina, dst)
    w = MainWindow(QtCore.QSettings(str(tmp_path / "s.ini"), QtCore.QSettings.IniFormat), with_3d=False)
    qtbot.addWidget(w)
    w.show()
    w.set_session(Session.open(dst))
    w.docks["Segments"].show()
    w.docks["Segments"].raise_()
    qtbot.waitUntil(lambda: w.segment_panel.isVisible(), timeout=3000)
    yield w
    w.close()


def test_label_by_keyboard_and_undo(win, qtbot, artifacts):
    p, s = win.segment_panel, win.session
    s.current_index = 3
    qtbot.waitUntil(lambda: p._last_frame == s.current_index and bool(p.segments), timeout=5000)
    first = p.selected
    assert first is not None and p.overlay.n_drawn == len(p.segments)
    win.activateWindow()
    win.sonar_view.glw.setFocus()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is win, timeout=2000)
    qtbot.keyClick(win.sonar_view.glw, QtCore.Qt.Key_1)             # class 1 = pole
    labels = s.segment_labels(3)
    assert labels[first][0] == s.classes()[0].id and labels[first][1] == "operator"
    assert p.selected != first or len(p.segments) == 1               # moves on to the next segment
    p.select_next()
    second = p.selected
    p.assign_number(4)                                               # fish
    assert s.segment_labels(3)[second][0] == s.classes()[3].id
    win.act_undo.trigger()
    assert second not in s.segment_labels(3) and first in s.segment_labels(3)
    win.act_redo.trigger()
    assert second in s.segment_labels(3)
    assert "1  pole  (1, static)" in [p.class_list.item(i).text() for i in range(p.class_list.count())]
    win.resize(1600, 1000)
    qtbot.wait(200)
    win.grab().save(str(artifacts / "segment_labelling.png"))


def test_click_selects_the_segment_under_the_mouse(win, qtbot):
    p, s = win.segment_panel, win.session
    s.current_index = 2
    qtbot.waitUntil(lambda: p._last_frame == s.current_index and bool(p.segments), timeout=5000)
    g = p.segments[-1]
    b, m = g.pixels()
    f = win.sonar_view.frame
    p.click_at(float(f.ranges[b[0]]), float(f.bearings[m[0]]))
    assert p.selected == g.id


def test_propagation_to_the_next_frame_and_accept(win, qtbot):
    p, s = win.segment_panel, win.session
    s.current_index = 4
    qtbot.waitUntil(lambda: p._last_frame == s.current_index and bool(p.segments), timeout=5000)
    big = max(p.segments, key=lambda g: g.mask.sum())
    p.select(big.id)
    p.assign_number(2)
    s.current_index = 5
    qtbot.waitUntil(lambda: s.current_index == 5 and p._last_frame == 5, timeout=5000)
    props = {sid: v for sid, v in s.segment_labels(5).items() if v[1] == "propagated"}
    assert props, "the labelled hull should follow into the next frame"
    p.accept_pending()
    assert all(v[1] == "propagation-confirmed" for sid, v in s.segment_labels(5).items() if sid in props)
    s.current_index = 7                                  # skipping frame 6: labels still follow (by position)
    qtbot.waitUntil(lambda: p._last_frame == 7, timeout=5000)
    assert any(v[1] == "propagated" for v in s.segment_labels(7).values())
    from sonardesk.core.segments.pipeline import labelled_training_set
    _, _, ids = labelled_training_set(s, ["width"])
    assert not set(ids) & set(s.segment_labels(7))        # unconfirmed: not training data


def test_parameter_preview_does_not_store(win, qtbot):
    p, s = win.segment_panel, win.session
    s.current_index = 1
    qtbot.waitUntil(lambda: p._last_frame == s.current_index and bool(p.segments), timeout=5000)
    n_stored = s.store.count("segments")
    p.params_box.h_peak.setValue(p.params_box.h_peak.value() * 3)
    assert "preview" in p.progress_label.text()
    assert s.store.count("segments") == n_stored


def _label_from_truth(s) -> int:
    import numpy as np
    from sonardesk.core.segments.pipeline import ensure_frame_segments
    from sonardesk.core.session import LabelSegments
    from sonardesk.core.session.ground_truth import GroundTruth
    gt = GroundTruth(s)
    n = 0
    for i in range(len(s)):
        mask = gt.frame(i)["mask"]
        objs = gt.frame(i)["objects"]
        for g in ensure_frame_segments(s, i):
            b, m = g.pixels()
            ids = mask[b, m]
            ids = ids[ids > 0]
            if ids.size:
                c = s.class_by_name(objs[int(np.bincount(ids).argmax()) - 1]["class"])
                if c:
                    s.commands.push(LabelSegments([g.id], c.id))
                    n += 1
    return n


def test_training_builds_model_results_and_semantic_map(win, qtbot):
    """Train from the panel (worker): results dialog with the confusion matrix, a model, a semantic map."""
    p, s = win.segment_panel, win.session
    _label_from_truth(s)
    p.train_requested.emit()
    qtbot.waitUntil(lambda: getattr(win, "_training_results", None) is not None, timeout=120000)
    assert win._training_results.isVisible()
    assert s.store.count("models", "WHERE kind='segment-svm'") == 1
    m = s.store.get_json("semantic_map")
    assert m["static"] or m["dynamic"]
    win.docks["Map"].show()
    win.docks["Map"].raise_()
    qtbot.wait(100)
    assert "static objects" in win.panels["Map"].info.text()
    win._training_results.close()


def test_training_the_cnn_from_the_panel(win, qtbot, artifacts, monkeypatch):
    """The model chooser set to the CNN: trained in the worker, scored on later frames, stored as the
    session's latest model, and the suggestions come from it. The product's ensemble and recipe, with
    fewer epochs: the panel's flow is under test here, not the network (tests/test_segment_cnn.py)."""
    from sonardesk.app import segment_training
    from sonardesk.core.segments.cnn import SegmentCNN
    from sonardesk.core.segments.pipeline import latest_model
    monkeypatch.setattr(segment_training, "cnn_train_job",
                        lambda path, epochs=60, members=None, job=segment_training.cnn_train_job: job(path, 15, members))
    p, s = win.segment_panel, win.session
    assert _label_from_truth(s) >= 20
    p.model_kind.setCurrentIndex(p.model_kind.findData("cnn"))
    p.train_btn.click()
    qtbot.waitUntil(lambda: getattr(win, "_training_results", None) is not None, timeout=180000)
    dlg = win._training_results
    head = dlg.findChildren(QtWidgets.QLabel)[0].text()
    assert dlg.isVisible() and "never saw" in head and "labelled segments" in head    # what it learned from
    assert s.store.count("models", "WHERE kind='segment-cnn'") == 1
    assert s.latest_model("segment-cnn").params["learned_from"]["segments"] == "labelled"     # the peak rule's
    assert isinstance(latest_model(s), SegmentCNN)
    dlg.grab().save(str(artifacts / "segment_cnn_training.png"))
    dlg.close()
    p.suggest_box.setChecked(True)
    qtbot.waitUntil(lambda: isinstance(p.model, SegmentCNN), timeout=30000)
    p._load_frame()
    assert p.suggestions and all(c in p.model.classes for c, _ in p.suggestions.values())


def _train_tiny_segmenters(monkeypatch, epochs: int, steps: int) -> None:
    """The panel's segmenter training with a tiny U-Net: the flow is under test, not the network."""
    from sonardesk.app import segment_training
    from sonardesk.core.segments.learned import SegmenterConfig
    tiny = SegmenterConfig(width=4, epochs=epochs, steps_per_epoch=steps, batch=4, eval_every=max(epochs // 2, 1))
    monkeypatch.setattr(segment_training, "segmenter_train_job",
                        lambda path, config=None, source="masks", job=segment_training.segmenter_train_job:
                        job(path, tiny, source))


def _segmenter_result(win, qtbot) -> str:
    """The text of the result box the training shows when its worker is done (the box is closed)."""
    qtbot.waitUntil(lambda: getattr(win, "_segmenter_results", None) is not None, timeout=120000)
    msg = win._segmenter_results
    text = msg.text()
    msg.close()
    return text


def test_training_and_choosing_the_learned_segmenter_in_the_panel(win, qtbot, artifacts, monkeypatch):
    """Train from masks (the simulator's truth) in the worker; it becomes the session's segmenter, the
    current frame is re-segmented with it, and choosing the peak rule again goes back."""
    import numpy as np
    from sonardesk.core.segments.learned import LearnedSegmenter
    from sonardesk.core.segments.pipeline import frame_segments
    from sonardesk.core.segments.segmenters import chosen, segmenter_for_session
    from sonardesk.core.segments.namer_origin import CARRIED, LABELLED, NamerOrigin
    from sonardesk.core.segments.pipeline import save_model
    _train_tiny_segmenters(monkeypatch, epochs=10, steps=6)
    p, s = win.segment_panel, win.session
    box = p.segmenter_box
    assert box.combo.count() == 1 and box.combo.currentData() is None        # the peak rule, nothing trained
    # a CNN namer taught on the labelled segments (the peak rule's) before the segmenter changes
    save_model(s, tiny_cnn([k.name for k in s.classes()]), "cnn", learned_from=NamerOrigin(LABELLED, None, 24))
    assert box.namer_warning.isHidden() and box.retrain_btn.isHidden()
    s.current_index = 6
    qtbot.waitUntil(lambda: p._last_frame == 6, timeout=5000)
    box.train_btn.click()
    text = _segmenter_result(win, qtbot)
    assert "never trained on" in text and "session's segmenter" in text
    assert "CNN namer" in text and "train the classifier again" in text     # the new segmenter's segments are other
    assert not box.namer_warning.isHidden() and "your labelled segments" in box.namer_warning.toolTip()
    p.grab().save(str(artifacts / "namer_learned_from_other_segments.png"))
    started = []
    monkeypatch.setattr(win, "run_job", lambda title, job, done: started.append(title))
    box.retrain_btn.click()
    assert started == ["Training the segment CNN…"]
    now = chosen(s)["model_id"]         # what the retrain stores: the classes carried to this segmenter's segments
    save_model(s, tiny_cnn([k.name for k in s.classes()]), "cnn", learned_from=NamerOrigin(CARRIED, now, 30))
    assert box.namer_warning.isHidden()
    c = chosen(s)
    assert c["kind"] == "learned" and box.combo.currentData() == c["model_id"] and box.combo.count() == 2
    seg = segmenter_for_session(s)
    assert isinstance(seg, LearnedSegmenter)
    from sonardesk.core.segments.pipeline import pattern_for
    pat = pattern_for(s, 6)
    want = seg(pat.apply(s.frames[6].intensity) if pat is not None else s.frames[6].intensity)
    stored = frame_segments(s, 6)
    assert want and sorted(g.mask.sum() for g in stored) == sorted(g.n_px for g in want)
    assert p.progress_label.geometry().top() >= p.table.geometry().bottom()     # laid out, not drawn over the table
    p.grab().save(str(artifacts / "learned_segmenter_panel.png"))
    win.grab().save(str(artifacts / "learned_segmenter_window.png"))
    box.combo.setCurrentIndex(0)
    assert chosen(s) == {"kind": "peak"}
    assert "the peak rule" in box.namer_warning.toolTip() and not box.namer_warning.isHidden()
    assert np.all([g.mask.sum() > 0 for g in frame_segments(s, 6)])


def test_training_the_learned_segmenter_from_labelled_segments(win, qtbot, monkeypatch):
    """Where a session's frames carry no masks, the Train menu's second entry teaches the segmenter from
    the segments the operator labelled; the menu counts what each source offers, and the result says
    which it learned from."""
    from sonardesk.core.segments.segmenters import chosen
    _train_tiny_segmenters(monkeypatch, epochs=6, steps=4)
    p, s = win.segment_panel, win.session
    box = p.segmenter_box
    box._count_training_frames()
    assert not box.labels_action.isEnabled() and "(0 frames)" in box.labels_action.text()
    assert box.masks_action.isEnabled() and f"({len(s)} frames)" in box.masks_action.text()
    assert _label_from_truth(s) >= 20
    box.train_btn.menu().aboutToShow.emit()
    assert box.labels_action.isEnabled() and f"({len(s)} frames)" in box.labels_action.text()
    box.labels_action.trigger()
    text = _segmenter_result(win, qtbot)
    assert "from your labelled segments" in text and "never trained on" in text
    c = chosen(s)
    assert c["kind"] == "learned" and s.models("learned-segmenter")[-1].params["source"] == "labels"
    assert box.combo.currentData() == c["model_id"]


def test_a_line_appearing_in_the_segments_panel_never_lays_rows_over_the_table(qtbot):
    """In a scroll area that just fits the panel, the namer's amber line appearing must push the rows
    below the table down at once: the scroll area gives the taller panel its height only a turn of the
    event loop later, and a layout in between squeezed them onto the table (a CI run saw the progress
    line at 363 px over a table ending at 390)."""
    from sonardesk.widgets.segment_panel import SegmentPanel
    p = SegmentPanel()
    area = QtWidgets.QScrollArea()
    area.setWidgetResizable(True)
    area.setWidget(p)
    qtbot.addWidget(area)
    area.resize(560, 300)
    area.show()
    qtbot.waitExposed(area)
    area.resize(560, p.minimumSizeHint().height() + 2)
    qtbot.waitUntil(lambda: p.height() >= p.minimumSizeHint().height(), timeout=3000)
    assert p.progress_label.geometry().top() >= p.table.geometry().bottom()
    box = p.segmenter_box
    box.namer_warning.setText("The CNN namer #1 learned from your labelled segments;\nthe session now segments with\n"
                              "learned segmenter #2: train the classifier again")
    box.namer_warning.show()
    box.retrain_btn.show()
    p.layout().activate()                                   # what the next layout pass does, before any event
    assert p.progress_label.geometry().top() >= p.table.geometry().bottom()
    assert box.retrain_btn.geometry().bottom() <= box.height()
