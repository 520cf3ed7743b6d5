"""Segments the operator draws round objects the segmenter missed: the cells an outline holds, the
undoable command, what re-segmenting and reopening keep, training from them, the CLI, and the window."""

from __future__ import annotations

import json
import math
import sqlite3

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from sonardesk.core.errors import InputError
from sonardesk.core.segments.drawn import draw_segment, drawn_segment, outline_cells
from sonardesk.core.session import SCHEMA_VERSION, LabelSegments, Session, SessionStore
from sonardesk.core.sonar import PolarFrame



def _frame(n_bins=120, n_beams=64, fov=math.radians(30), r=(1.0, 9.0)) -> PolarFrame:
    rng = np.random.default_rng(0)
    return PolarFrame(rng.random((n_bins, n_beams)).astype(np.float32), np.linspace(-fov / 2, fov / 2, n_beams),
                      np.linspace(*r, n_bins), 0)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(1.5, 8.5), st.floats(-14.0, 14.0)), min_size=3, max_size=6))
def test_an_outline_holds_exactly_the_cells_whose_centres_lie_inside_it(pts):
    """Against OpenCV's point-in-polygon test of every cell of the frame, in the imaging plane: the range
    and bearing window the code searches never drops a cell (a side dips nearer the sonar than its ends)."""
    f = _frame()
    outline = [(r, math.radians(d)) for r, d in pts]
    bins, beams = outline_cells(f, outline)
    poly = np.array([[r * math.sin(t), r * math.cos(t)] for r, t in outline], np.float64)
    B, M = np.meshgrid(np.arange(f.n_bins), np.arange(f.n_beams), indexing="ij")
    x, y = f.ranges[B] * np.sin(f.bearings[M]), f.ranges[B] * np.cos(f.bearings[M])
    want = np.array([[cv2.pointPolygonTest(poly.astype(np.float32), (float(a), float(b)), True)
                      for a, b in zip(xr, yr)] for xr, yr in zip(x, y)])
    got = np.zeros(f.intensity.shape, bool)
    got[bins, beams] = True
    clear = np.abs(want) > 1e-4            # cells on a side (to float precision) may go either way
    assert np.array_equal(got[clear], (want > 0)[clear])


def test_a_wide_outline_at_one_range_takes_the_cells_its_chord_passes_under():
    """Two corners at 6 m, 28 deg apart: the straight side between them passes at 6 cos 14 deg = 5.82 m,
    and the cells between 5.82 and 6 m on the middle beams are inside."""
    f = _frame()
    outline = [(6.0, math.radians(-14)), (6.0, math.radians(14)), (8.0, math.radians(14)), (8.0, math.radians(-14))]
    bins, beams = outline_cells(f, outline)
    assert f.ranges[bins].min() < 5.9


def test_a_bad_outline_says_what_is_wrong_in_one_line():
    f = _frame()
    with pytest.raises(InputError, match="at least 3"):
        outline_cells(f, [(2.0, 0.0), (3.0, 0.1)])
    with pytest.raises(InputError, match="holds no cell"):
        drawn_segment(f, [(20.0, 0.0), (21.0, 0.0), (21.0, 0.1)])
    seg = drawn_segment(f, [(3.0, -0.1), (4.0, -0.1), (4.0, 0.1), (3.0, 0.1)])
    assert f.intensity[seg.peak] == f.intensity[seg.bins, seg.beams].max()


def test_a_drawn_segment_is_operator_work_kept_through_resegmenting_reopening_and_undo(tank):
    from sonardesk.core.segments.pipeline import frame_segments, segment_frame, store_segments
    from sonardesk.core.segments.segmenters import label_mask
    outline = [(4.0, math.radians(-4)), (4.6, math.radians(-4)), (4.6, math.radians(3)), (4.0, math.radians(3))]
    with Session.open(tank) as s:
        assert not s.is_segmented(2)
        sid = draw_segment(s, 2, outline)
        assert s.is_segmented(2)                        # the segmenter ran first: drawing adds, never stands in
        assert s.drawn_segment_ids(2) == [sid] and s.drawn_segment_ids() == [sid]
        drawn = next(g for g in frame_segments(s, 2) if g.id == sid)
        n_px = int(drawn.mask.sum())
        assert n_px > 100 and drawn.features["area"] > 0
        segs, feats = segment_frame(s, 2)
        store_segments(s, 2, segs, feats)               # re-segmenting replaces the segmenter's, keeps the drawn one
        assert sid in [g.id for g in frame_segments(s, 2)]
        tire = next(c for c in s.classes() if c.name == "tire")
        s.commands.push(LabelSegments([sid], tire.id))
        b, m = drawn.pixels()
        assert label_mask(s, 2)[b, m].all()              # what the learned segmenter is taught from labels
        assert any(r[0] == sid and r[2] == "tire" for r in s.training_segments())
    with Session.open(tank) as s:                       # committed the moment it was made
        assert s.drawn_segment_ids(2) == [sid] and s.segment_labels(2)[sid][0] == tire.id
        s.commands.push(LabelSegments([sid], None))
        s.commands.undo()
        sid2 = draw_segment(s, 3, outline)
        s.commands.undo()                               # the drawing of frame 3 goes
        assert s.drawn_segment_ids(3) == [] and sid2 not in [g.id for g in frame_segments(s, 3)]
        s.commands.redo()                               # and comes back as the same segment
        assert s.drawn_segment_ids(3) == [sid2]
        from sonardesk.core.session import DeleteDrawnSegment
        s.commands.push(LabelSegments([sid2], tire.id))
        s.commands.push(LabelSegments([sid], None))     # later work, which deleting sid2 must not undo
        s.commands.push(DeleteDrawnSegment(sid2))
        assert s.drawn_segment_ids(3) == [] and sid2 not in s.segment_labels(3)
        assert sid not in s.segment_labels(2)          # the later edit stands
        s.commands.undo()                               # back with its label
        assert s.drawn_segment_ids(3) == [sid2] and s.segment_labels(3)[sid2][0] == tire.id
        from sonardesk.core.segments.pipeline import ensure_frame_segments
        auto = ensure_frame_segments(s, 4)[0].id                     # one of the segmenter's
        with pytest.raises(InputError, match="only a drawn segment"):
            s.commands.push(DeleteDrawnSegment(auto))
        events = [r[0] for r in s.store.reader().execute("SELECT kind FROM events")]
        assert events.count("draw_segment") == 3 and "undraw_segment" in events


def test_the_file_refuses_an_unknown_segment_origin_and_v6_files_migrate(tmp_path):
    p = tmp_path / "old.sonardesk"
    st6 = SessionStore.create(p, version=6)
    with st6.transaction() as c:
        c.execute("INSERT INTO segments(frame_idx, run_id, bbox, n_px, mask, features) VALUES (0, 1, '[0,1,0,1]', 1, x'00', '{}')")
    st6.close()
    with Session.open(p) as s:
        assert s.store.schema_version == SCHEMA_VERSION == 7
        assert s.drawn_segment_ids() == []
        assert s.store.reader().execute("SELECT origin FROM segments").fetchone()[0] == "segmenter"
        with pytest.raises(sqlite3.IntegrityError, match="unknown segment origin"):
            with s.store.transaction() as c:
                c.execute("UPDATE segments SET origin='guessed'")


def test_sonardesk_segments_draw(tank, capsys):
    from sonardesk.app.cli import main
    assert main(["segments", "draw", str(tank), "--frame", "1", "--outline", "4,-4; 4.6,-4; 4.6,3; 4,3",
                 "--label", "tire"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pixels"] > 100 and out["label"] == "tire" and out["drawn_on_frame"] == 1
    with Session.open(tank) as s:
        assert s.segment_labels(1)[out["segment"]][1] == "operator"
    for args, msg in ((["--outline", "4,-4;4.6"], "point 2"), (["--outline", "40,0;41,0;41,1"], "holds no cell"),
                      (["--outline", "4,-4;4.6,-4;4.6,3", "--label", "whale"], "no class 'whale'")):
        assert main(["segments", "draw", str(tank), "--frame", "1", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert msg in err and "\n" not in err
    assert main(["segments", "undraw", str(tank), "--segment", str(out["segment"])]) == 0
    assert json.loads(capsys.readouterr().out) == {"deleted": out["segment"], "frame": 1, "had_label": True}
    assert main(["segments", "undraw", str(tank), "--segment", str(out["segment"])]) == 2
    assert "no such segment" in capsys.readouterr().err


def test_redrawing_a_segment_moves_the_operators_class_to_the_outline_in_one_undo_step(tank, capsys):
    """A segment that leaks onto the floor (or covers part of its object) is replaced by an outline: the
    outline takes the class a person gave it and the old segment goes, the segmenter's too, so accepting
    a suggestion later cannot make its wrong pixels training data again; undo puts it all back."""
    from sonardesk.core.segments.drawn import redraw_segment
    from sonardesk.core.segments.pipeline import ensure_frame_segments, frame_segments, segment_frame, store_segments
    from sonardesk.core.session import LabelSource
    outline = [(4.0, math.radians(-4)), (4.6, math.radians(-4)), (4.6, math.radians(3)), (4.0, math.radians(3))]
    with Session.open(tank) as s:
        tire, wall = (next(c for c in s.classes() if c.name == n) for n in ("tire", "wall"))
        before = [g.id for g in ensure_frame_segments(s, 4)]
        auto = before[0]
        s.commands.push(LabelSegments([auto], tire.id))
        new = redraw_segment(s, auto, 4, outline)
        assert s.drawn_segment_ids(4) == [new]
        labels = s.segment_labels(4)
        assert labels[new][:2] == (tire.id, LabelSource.OPERATOR) and auto not in labels
        assert [g.id for g in frame_segments(s, 4)] == before[1:] + [new]       # the segmenter's is replaced
        segs, feats = segment_frame(s, 4)
        store_segments(s, 4, segs, feats)                             # a labelled frame keeps its segments
        assert [g.id for g in frame_segments(s, 4)] == before[1:] + [new]
        s.commands.undo()                                             # one step: all of it
        assert s.drawn_segment_ids(4) == [] and s.segment_labels(4)[auto][0] == tire.id
        assert [g.id for g in frame_segments(s, 4)] == before
        s.commands.redo()
        assert s.drawn_segment_ids(4) == [new] and s.segment_labels(4)[new][0] == tire.id
        s.commands.push(LabelSegments([new], wall.id))
        again = redraw_segment(s, new, 4, outline[:3])                # a drawn one is replaced too
        assert s.drawn_segment_ids(4) == [again] and s.segment_labels(4)[again][0] == wall.id
        s.commands.undo()
        assert s.drawn_segment_ids(4) == [new] and s.segment_labels(4)[new][0] == wall.id
        other = before[1]                                             # a machine's suggestion is not the operator's class
        s.commands.push(LabelSegments([other], tire.id, LabelSource.SUGGESTED, 0.8))
        third = redraw_segment(s, other, 4, outline)
        assert third not in s.segment_labels(4) and other not in [g.id for g in frame_segments(s, 4)]
        snapshot = (s.drawn_segment_ids(), s.segment_labels(), [g.id for g in frame_segments(s, 4)])
        with pytest.raises(InputError, match="lies on frame 4, the outline on frame 5"):
            redraw_segment(s, new, 5, outline)
        assert (s.drawn_segment_ids(), s.segment_labels(), [g.id for g in frame_segments(s, 4)]) == snapshot
        assert "redraw_segment" in [r[0] for r in s.store.reader().execute("SELECT kind FROM events")]
    from sonardesk.app.cli import main
    assert main(["segments", "redraw", str(tank), "--segment", str(before[2]), "--outline", "4,-4; 4.6,-4; 4.6,3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["replaces"] == before[2] and out["frame"] == 4 and out["label"] is None
    assert main(["segments", "redraw", str(tank), "--segment", str(before[2]), "--outline", "4,-4;4.6,-4;4.6,3"]) == 2
    err = capsys.readouterr().err.strip()
    assert f"no segment {before[2]}" in err and "\n" not in err


def test_drawing_a_segment_on_the_view(make_window, tank, qtbot, artifacts):
    """Edit > Draw a segment: clicks on the fan make the outline, Backspace takes one back, Enter stores
    it and the Segments panel selects it; a number key labels it; Ctrl+Z takes the label, then the segment."""
    from PySide6 import QtCore, QtWidgets
    w = make_window(tank)
    w.docks["Segments"].show()
    w.docks["Segments"].raise_()
    s = w.session
    s.current_index = 4
    qtbot.waitUntil(lambda: bool(w.segment_panel.segments) or s.is_segmented(4), timeout=10000)
    w.activateWindow()
    w.sonar_view.glw.setFocus()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is w, timeout=3000)
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_O)
    assert w.drawing.active
    for r, d in ((4.0, -4), (4.6, -4), (4.6, 3), (5.5, 10), (4.0, 3)):
        w._route_click(r, math.radians(d))
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Backspace)
    assert len(w.drawing.overlay.points) == 4 and w.drawing.overlay.line.isVisible()
    assert w.statusBar().currentMessage() == "draw a segment: 4 points; Enter stores it"
    w.sonar_view.plot.autoRange(padding=0.02)
    w.grab().save(str(artifacts / "segment_drawing.png"))
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Return)
    assert not w.drawing.active
    (sid,) = s.drawn_segment_ids(4)
    assert w.segment_panel.selected == sid and sid in [g.id for g in w.segment_panel.segments]
    t = w.segment_panel.table
    assert [t.item(r, 0).text() for r in range(t.rowCount())][-1] == f"{sid} drawn"     # the panel says which
    assert "segment drawn" in w.statusBar().currentMessage()
    w.segment_panel.assign_number(9)
    assert s.segment_labels(4)[sid][0] == s.classes()[8].id
    w.grab().save(str(artifacts / "segment_drawn_labelled.png"))
    w.segment_panel.select(sid)
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Delete)       # Delete takes the drawn segment and its label
    assert s.drawn_segment_ids(4) == [] and sid not in [g.id for g in w.segment_panel.segments]
    w.undo()
    assert s.drawn_segment_ids(4) == [sid] and sid in s.segment_labels(4)
    w.undo()
    w.undo()
    assert s.drawn_segment_ids(4) == [] and sid not in [g.id for g in w.segment_panel.segments]
    w.segment_panel.select(w.segment_panel.segments[0].id)
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Delete)       # the segmenter's are refused, with why
    assert "segment you drew" in w.statusBar().currentMessage() and len(w.segment_panel.segments) == 3
    w.act_draw_segment.trigger()
    assert w.drawing.active
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_D)          # measuring ends the outline: one tool at a time
    assert w.measure.active and not w.drawing.active
    w.act_draw_segment.trigger()                                # and drawing ends the measure
    assert w.drawing.active and not w.measure.active
    w._route_click(4.0, 0.0)
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Escape)
    assert not w.drawing.active and s.drawn_segment_ids(4) == []
    leaky = w.segment_panel.segments[0].id                      # Shift+O: redraw a labelled segment round its object
    w.segment_panel.select(leaky)
    w.segment_panel.assign_number(9)
    w.segment_panel.select(leaky)
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_O, QtCore.Qt.ShiftModifier)
    assert w.drawing.active and "redraw segment" in w.statusBar().currentMessage()
    for r, d in ((4.0, -4), (4.6, -4), (4.6, 3), (4.0, 3)):
        w._route_click(r, math.radians(d))
    assert w.statusBar().currentMessage() == f"redraw segment {leaky}: 4 points; Enter stores it"
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Return)
    (new,) = s.drawn_segment_ids(4)
    assert w.statusBar().currentMessage() == f"segment {leaky} redrawn on ping 5, as tire (Ctrl+Z takes it back)"
    assert s.segment_labels(4)[new][0] == s.classes()[8].id and leaky not in s.segment_labels(4)
    assert w.segment_panel.selected == new
    w.grab().save(str(artifacts / "segment_redrawn.png"))
    w.undo()
    assert s.drawn_segment_ids(4) == [] and leaky in s.segment_labels(4)


def test_an_outline_finished_before_the_sonar_pattern_is_known_waits_for_it_off_the_gui_thread(make_window, tank, qtbot):
    """With the Segments panel hidden, nothing has estimated this sonar's insonification pattern yet, and
    the frame's own segments need it: Enter does not estimate it on the GUI thread (about a second); the
    outline waits, the pattern is estimated in the background, and then the segment is stored."""
    from PySide6 import QtCore, QtWidgets
    import shutil
    fresh = tank.with_name("fresh.sonardesk")
    shutil.copy(tank, fresh)                        # before any panel estimated the pattern into it
    w = make_window(tank)
    w.docks["Segments"].hide()
    w.set_session(Session.open(fresh))
    s = w.session
    s.current_index = 5
    w.activateWindow()
    w.sonar_view.glw.setFocus()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is w, timeout=3000)
    from sonardesk.core.segments.pipeline import pattern_for
    assert pattern_for(s, 5, estimate=False) is None
    assert not s.is_segmented(5)
    w.act_draw_segment.trigger()
    for r, d in ((4.0, -4), (4.6, -4), (4.6, 3), (4.0, 3)):
        w._route_click(r, math.radians(d))
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Return)
    assert not s.is_segmented(5) and s.drawn_segment_ids(5) == [] and w.drawing.active
    assert "stored as soon as" in w.statusBar().currentMessage()
    qtbot.waitUntil(lambda: s.drawn_segment_ids(5) != [], timeout=30000)
    assert s.is_segmented(5) and not w.drawing.active and len(s.drawn_segment_ids(5)) == 1
    assert "segment drawn on ping 6" in w.statusBar().currentMessage()


def test_an_outline_drawn_round_a_region_gives_the_region_back():
    """outline_round stands in for the operator in the benchmark: drawn a quarter cell outside a blob, its
    segment is the blob, cell for cell (a thin chain-like arc, 2 cells wide and 40 beams long, too: a
    side over many beams would cut the arc's cells off)."""
    from sonardesk.core.segments.drawn import outline_round
    f = _frame()
    blob = np.zeros(f.intensity.shape, bool)
    cv2.ellipse(blob.view(np.uint8), (30, 60), (8, 14), 20, 0, 360, 1, -1)
    arc = np.zeros(f.intensity.shape, bool)
    arc[40:42, 10:50] = True
    for region in (blob, arc):
        seg = drawn_segment(f, outline_round(f, region))
        got = np.zeros(region.shape, bool)
        got[seg.bins, seg.beams] = True
        assert np.array_equal(got, region)
