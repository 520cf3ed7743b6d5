"""The round brush: a dab holds the cells whose centres lie in a disc on the fan; painting adds them to a
segment and erasing takes them away, each dab one undoable step that keeps the operator's class; a
stroke covers the path's band without gaps, one step; the CLI; and B with clicks and drags on the view
(Shift erases, [ ] resize, an undone dab hands back the one before, a drag paints instead of panning)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from sonardesk.core.errors import InputError
from sonardesk.core.segments.brush import brush_segment, brushed, dab_cells, stroke_cells
from sonardesk.core.session import LabelSegments, LabelSource, Session

from test_split_segments import _frame, largest_segment_labelled


@settings(max_examples=80, deadline=None)
@given(st.floats(0.3, 9.5), st.floats(-18.0, 18.0), st.floats(0.01, 1.5))
def test_a_dab_holds_exactly_the_cells_whose_centres_lie_in_its_disc(r0, deg, radius):
    f = _frame()
    t0 = math.radians(deg)
    try:
        bins, beams = dab_cells(f, (r0, t0), radius)
    except InputError as e:
        assert "outside the fan" in str(e)
        return
    R, T = np.meshgrid(f.ranges, f.bearings, indexing="ij")
    d = np.hypot(R * np.sin(T) - r0 * math.sin(t0), R * np.cos(T) - r0 * math.cos(t0))
    want = set(zip(*(a.tolist() for a in np.nonzero(d <= radius))))
    got = set(zip(bins.tolist(), beams.tolist()))
    if want:
        assert got == want                     # every cell in the disc, and none outside it
    else:                                      # a disc between centres: the one nearest cell
        assert len(got) == 1


@settings(max_examples=60, deadline=None)
@given(st.floats(1.5, 8.5), st.floats(-14.0, 14.0), st.floats(1.5, 8.5), st.floats(-14.0, 14.0), st.floats(0.03, 0.8))
def test_a_stroke_covers_the_band_along_its_path_and_nothing_beyond_it(r1, d1, r2, d2, radius):
    """However far apart two mouse positions are, the stroke between them leaves no cell of its band out:
    every cell whose centre lies within 0.99 radius of the path is painted, and none beyond the radius."""
    f = _frame()
    a = np.array([r1 * math.sin(math.radians(d1)), r1 * math.cos(math.radians(d1))])
    b = np.array([r2 * math.sin(math.radians(d2)), r2 * math.cos(math.radians(d2))])
    bins, beams = stroke_cells(f, [(r1, math.radians(d1)), (r2, math.radians(d2))], radius)
    R, T = np.meshgrid(f.ranges, f.bearings, indexing="ij")
    p = np.stack([R * np.sin(T), R * np.cos(T)], -1)
    ab = b - a
    u = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    d = np.linalg.norm(p - (a + u[..., None] * ab), axis=-1)           # each cell centre's distance to the path
    got = np.zeros(d.shape, bool)
    got[bins, beams] = True
    assert got[d <= 0.99 * radius].all()
    if radius >= 0.06:       # a smaller disc can fall between cell centres and take the nearest cell instead
        assert not got[d > radius + 1e-9].any()


def test_a_stroke_off_the_fan_covers_only_what_lies_on_it():
    f = _frame()
    on, off = (5.0, 0.0), (5.0, math.radians(40))                      # the fan spans +-15 degrees
    bins, beams = stroke_cells(f, [on, off], 0.1)
    assert bins.size and f.bearings[beams].max() <= f.bearings[-1]
    with pytest.raises(InputError, match="outside the fan"):
        stroke_cells(f, [(5.0, math.radians(30)), (5.0, math.radians(40))], 0.1)
    with pytest.raises(InputError, match="at least one point"):
        stroke_cells(f, [], 0.1)


def test_painting_and_erasing_change_only_the_dabs_cells_and_say_when_they_change_nothing():
    f = _frame()
    bins, beams = np.arange(50, 60).repeat(3), np.tile(np.arange(30, 33), 10)
    have = set(zip(bins.tolist(), beams.tolist()))
    edge = (float(f.ranges[61]), float(f.bearings[31]))             # just past the segment's far end
    dab = set(zip(*(a.tolist() for a in dab_cells(f, edge, 0.15))))
    g = brushed(f, bins, beams, edge, 0.15)
    assert set(zip(g.bins.tolist(), g.beams.tolist())) == have | dab and g.n_px > len(have)
    assert f.intensity[g.peak] == f.intensity[g.bins, g.beams].max()
    e = brushed(f, bins, beams, (float(f.ranges[55]), float(f.bearings[31])), 0.15, erase=True)
    gone = set(zip(*(a.tolist() for a in dab_cells(f, (float(f.ranges[55]), float(f.bearings[31])), 0.15))))
    assert set(zip(e.bins.tolist(), e.beams.tolist())) == have - gone and gone & have
    inside = (float(f.ranges[55]), float(f.bearings[31]))
    for args, why in (((inside, 0.02, False), "wholly inside the segment"), (((1.1, -0.2), 0.05, True), "misses the segment"),
                      ((inside, 3.0, True), "erase every cell"), (((50.0, 0.0), 0.1, False), "outside the fan"),
                      ((inside, 0.0, False), "radius above 0")):
        with pytest.raises(InputError, match=why) as ex:
            brushed(f, bins, beams, *args[:2], erase=args[2])
        assert "\n" not in str(ex.value)


def _dab_past(f, g, outward: float = 0.08):
    """A point just past the segment's cell farthest from the sonar: where its dim edge would be."""
    b, m = g.pixels()
    k = int(np.argmax(f.ranges[b]))
    return float(f.ranges[b[k]]) + outward, float(f.bearings[m[k]])


def test_brushing_a_segment_keeps_the_operators_class_one_undo_step_a_dab(tank, capsys):
    from sonardesk.core.segments.pipeline import ensure_frame_segments, frame_segments
    with Session.open(tank) as s:
        tire = next(c for c in s.classes() if c.name == "tire")
        segs = ensure_frame_segments(s, 4)
        big = max(segs, key=lambda g: g.mask.sum())
        s.commands.push(LabelSegments([big.id], tire.id))
        f = s.frames[4]
        cells = lambda x: set(zip(*(v.tolist() for v in x.pixels())))    # noqa: E731
        at = _dab_past(f, big)
        one = brush_segment(s, big.id, at, 0.1)
        now = {g.id: g for g in frame_segments(s, 4)}
        dab = set(zip(*(a.tolist() for a in dab_cells(f, at, 0.1))))
        assert big.id not in now and cells(now[one]) == cells(big) | dab
        assert s.segment_labels(4)[one][:2] == (tire.id, LabelSource.OPERATOR) and s.drawn_segment_ids(4) == [one]
        assert s.commands.undo_text == f"paint onto segment {big.id}"
        b, m = big.pixels()
        inner = (float(f.ranges[b[0]]), float(f.bearings[m[0]]))
        painted = cells(now[one])
        two = brush_segment(s, one, inner, 0.05, erase=True)
        now = {g.id: g for g in frame_segments(s, 4)}
        rubbed = set(zip(*(a.tolist() for a in dab_cells(f, inner, 0.05))))
        assert one not in now and cells(now[two]) == painted - rubbed and painted & rubbed
        assert s.segment_labels(4)[two][0] == tire.id
        assert s.commands.undo_text == f"erase from segment {one}"
        s.commands.undo()                                            # one dab back: the painted one returns
        assert s.drawn_segment_ids(4) == [one] and s.segment_labels(4)[one][0] == tire.id
        s.commands.undo()
        assert s.drawn_segment_ids(4) == [] and s.segment_labels(4)[big.id][0] == tire.id
        s.commands.redo()
        assert s.drawn_segment_ids(4) == [one]
        far_end = _dab_past(f, big, 0.05)
        path = [far_end, (far_end[0] + 0.3, far_end[1] + 0.02)]       # a drag outward from the far edge
        three = brush_segment(s, one, path, 0.06)
        now = {g.id: g for g in frame_segments(s, 4)}
        assert cells(now[three]) == painted | set(zip(*(a.tolist() for a in stroke_cells(f, path, 0.06))))
        assert s.commands.undo_text == f"paint a stroke onto segment {one}" and s.segment_labels(4)[three][0] == tire.id
        s.commands.undo()                                            # the whole stroke in one step
        assert s.drawn_segment_ids(4) == [one]
        snapshot = (s.drawn_segment_ids(), s.segment_labels())
        with pytest.raises(InputError, match="no such segment"):
            brush_segment(s, big.id, at, 0.1)
        with pytest.raises(InputError, match="misses the segment"):
            brush_segment(s, one, (f.ranges[2], f.bearings[0]), 0.05, erase=True)
        assert (s.drawn_segment_ids(), s.segment_labels()) == snapshot
        assert "brush_segment" in [r[0] for r in s.store.reader().execute("SELECT kind FROM events")]
        other = next(g for g in segs if g.id != big.id)
        at_o, n_o = _dab_past(f, other), int(other.mask.sum())
        far = f"{f.ranges[2]},{math.degrees(f.bearings[0])}"
    from sonardesk.app.cli import main
    arg = f"{at_o[0]},{math.degrees(at_o[1])};{at_o[0] + 0.05},{math.degrees(at_o[1])}"
    assert main(["segments", "brush", str(tank), "--segment", str(other.id), "--at", arg, "--radius", "0.06"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["replaces"] == other.id and out["dabs"] == 2 and out["frame"] == 4 and out["pixels"] > n_o
    assert out["label"] is None
    line = f"{at_o[0] + 0.05},{math.degrees(at_o[1])};{at_o[0] + 0.4},{math.degrees(at_o[1]) + 1}"
    assert main(["segments", "brush", str(tank), "--segment", str(out["segment"]), "--at", line, "--stroke"]) == 0
    st_out = json.loads(capsys.readouterr().out)
    assert st_out["strokes"] == 1 and st_out["dabs"] == 0 and st_out["pixels"] > out["pixels"]
    assert main(["segments", "brush", str(tank), "--segment", str(st_out["segment"]), "--at", far + ";" + far,
                 "--stroke", "--erase"]) == 2
    assert "stroke misses the segment" in capsys.readouterr().err
    out = st_out
    for args, why in ((["--segment", str(other.id), "--at", arg], f"no segment {other.id}"),
                      (["--segment", str(out["segment"]), "--at", far, "--erase"], "dab 1: the dab misses"),
                      (["--segment", str(out["segment"]), "--at", "1.2,-20"], "outside the fan"),
                      (["--segment", str(out["segment"]), "--at", "4,x"], "--at point 1")):
        assert main(["segments", "brush", str(tank), *args]) == 2
        err = capsys.readouterr().err.strip()
        assert why in err and "\n" not in err


def test_brushing_a_segment_on_the_view(make_window, tank, qtbot, artifacts):
    from PySide6 import QtCore
    w, big = largest_segment_labelled(make_window, tank, qtbot, QtCore.Qt.Key_B, "brush")
    s = w.session
    assert not w.brush.active
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_B)
    msg = w.statusBar().currentMessage()
    assert w.brush.active and f"brush segment {big.id}" in msg and "(0.1 m)" in msg
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_BracketLeft)       # smaller
    assert w.brush.radius_m == 0.06 and "(0.06 m)" in w.statusBar().currentMessage()
    f = s.frames[4]
    at = _dab_past(f, big, 0.04)
    w.brush.overlay.move(*at)                                        # the ring under the mouse
    assert w.brush.overlay.ring.isVisible()
    sid = w.brush.click(*at)
    name = s.classes()[8].name
    assert sid is not None and w.segment_panel.selected == sid and s.drawn_segment_ids(4) == [sid]
    assert w.statusBar().currentMessage().startswith(f"segment {big.id} painted into {sid} (")
    assert f", {name})" in w.statusBar().currentMessage()
    w.sonar_view.plot.autoRange(padding=0.02)
    w.grab().save(str(artifacts / "segment_brushed.png"))
    b, m = big.pixels()
    inner = (float(f.ranges[b[0]]), float(f.bearings[m[0]]))
    w._route_click(*inner, QtCore.Qt.ShiftModifier)                  # Shift+click erases, from the painted one
    (erased,) = s.drawn_segment_ids(4)
    assert erased != sid and w.segment_panel.selected == erased
    assert w.statusBar().currentMessage().startswith(f"segment {sid} erased into {erased}")
    w.undo()                                                         # the erase undone: the next dab paints sid
    assert s.drawn_segment_ids(4) == [sid] and w.brush.active
    again = w.brush.click(*_dab_past(f, next(g for g in w.segment_panel.segments if g.id == sid), 0.04))
    assert again is not None and w.statusBar().currentMessage().startswith(f"segment {sid} painted into {again}")
    painted = next(g for g in w.segment_panel.segments if g.id == again)
    start = _dab_past(f, painted, 0.03)
    path = [start, (start[0] + 0.2, start[1]), (start[0] + 0.45, start[1] + 0.03)]
    before = w.sonar_view.plot.vb.viewRange()
    seen = []
    w.sonar_view.dragged.connect(lambda phase, *_: seen.append(phase))
    def mid_drag():
        seen.append(w.brush.overlay.path.isVisible())
        w.grab().save(str(artifacts / "segment_brush_dragging.png"))
    drag_on_view(qtbot, w.sonar_view, path, hold=mid_drag)
    assert seen[0] == "start" and seen[-1] == "finish" and True in seen   # the stroke's rings shown while dragged
    (stroke,) = s.drawn_segment_ids(4)
    assert stroke != again and w.segment_panel.selected == stroke and w.sonar_view.plot.vb.viewRange() == before
    assert w.statusBar().currentMessage().startswith(f"segment {again} painted into {stroke}")
    assert "takes the stroke back" in w.statusBar().currentMessage() and not w.brush.overlay.path.isVisible()
    grown = next(g for g in w.segment_panel.segments if g.id == stroke)
    assert grown.mask.sum() > painted.mask.sum() and s.commands.undo_text == f"paint a stroke onto segment {again}"
    w.grab().save(str(artifacts / "segment_brush_stroke.png"))
    drag_on_view(qtbot, w.sonar_view, path[1:], modifiers=QtCore.Qt.ShiftModifier)   # Shift+drag erases a stroke
    (rubbed,) = s.drawn_segment_ids(4)
    assert rubbed != stroke and s.commands.undo_text == f"erase a stroke from segment {stroke}"
    assert next(g for g in w.segment_panel.segments if g.id == rubbed).mask.sum() < grown.mask.sum()
    w.undo()
    assert s.drawn_segment_ids(4) == [stroke]
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Escape)
    assert not w.brush.active and not w.brush.overlay.ring.isVisible() and not w.sonar_view.capture_drag
    drag_on_view(qtbot, w.sonar_view, path)                          # brushing ended: a drag pans again
    assert w.sonar_view.plot.vb.viewRange() != before and s.drawn_segment_ids(4) == [stroke]
    w.undo()
    w.undo()
    w.undo()
    assert s.drawn_segment_ids(4) == [] and s.segment_labels(4)[big.id][0] == s.classes()[8].id


def drag_on_view(qtbot, view, path, modifiers=None, hold=None) -> None:
    """A left-button drag through the (r, theta) points on the view, as real mouse events (press, moves
    with the button held, release); hold() is called while the button is down."""
    from PySide6 import QtCore, QtGui
    mods = modifiers or QtCore.Qt.NoModifier
    port = view.glw.viewport()

    def at(r, t):
        x, y = view.to_view(r, t)
        return QtCore.QPointF(view.glw.mapFromScene(view.plot.vb.mapViewToScene(QtCore.QPointF(float(x), float(y)))))

    def send(kind, p, button, buttons):
        ev = QtGui.QMouseEvent(kind, p, port.mapToGlobal(p), button, buttons, mods)
        QtCore.QCoreApplication.sendEvent(port, ev)

    pts = [at(*q) for q in path]
    left, none = QtCore.Qt.LeftButton, QtCore.Qt.NoButton
    send(QtCore.QEvent.MouseButtonPress, pts[0], left, left)
    for a, b in zip(pts[:-1], pts[1:]):
        for k in range(1, 6):
            send(QtCore.QEvent.MouseMove, a + (b - a) * (k / 5), none, left)
            qtbot.wait(5)
    if hold is not None:
        hold()
    send(QtCore.QEvent.MouseButtonRelease, pts[-1], left, none)
    qtbot.wait(20)
