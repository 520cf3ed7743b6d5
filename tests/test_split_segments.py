"""Splitting a segment in two along a line across it: the cells on either side, the undoable command
that keeps the operator's class on both parts, the CLI, and K with two clicks on the view."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from sonardesk.core.errors import InputError
from sonardesk.core.segments.split import side_of_cut, split_parts, split_segment
from sonardesk.core.session import LabelSegments, LabelSource, Session
from sonardesk.core.sonar import PolarFrame


def _frame(n_bins=120, n_beams=64, fov=math.radians(30), r=(1.0, 9.0)) -> PolarFrame:
    rng = np.random.default_rng(0)
    return PolarFrame(rng.random((n_bins, n_beams)).astype(np.float32), np.linspace(-fov / 2, fov / 2, n_beams),
                      np.linspace(*r, n_bins), 0)


def cut_across(frame: PolarFrame, bins, beams, shift: float = 0.0) -> list[tuple[float, float]]:
    """Two (r, theta) points on the line through the cells' centre (moved `shift` m along their long
    axis), across that axis: where an operator would cut a segment holding two things in a row."""
    r, t = frame.ranges[bins], frame.bearings[beams]
    xy = np.c_[r * np.sin(t), r * np.cos(t)]
    c = xy.mean(0)
    w, v = np.linalg.eigh(np.cov(xy.T))
    along, across = v[:, 1], v[:, 0]
    c = c + shift * along
    a, b = c - 0.6 * across, c + 0.6 * across
    return [(float(np.hypot(*q)), float(np.arctan2(q[0], q[1]))) for q in (a, b)]


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.floats(1.5, 8.5), st.floats(-14.0, 14.0), st.floats(1.5, 8.5), st.floats(-14.0, 14.0))
def test_the_parts_are_the_cells_on_either_side_of_the_line(seed, r1, d1, r2, d2):
    f = _frame()
    rng = np.random.default_rng(seed)
    b0, m0 = rng.integers(10, 100), rng.integers(5, 55)
    cells = {(int(b0 + db), int(m0 + dm)) for db, dm in rng.integers(-8, 9, (80, 2))}
    bins, beams = (np.array(v, np.int64) for v in zip(*sorted(cells)))
    cut = [(r1, math.radians(d1)), (r2, math.radians(d2))]
    if math.hypot(r1 * math.sin(math.radians(d1)) - r2 * math.sin(math.radians(d2)),
                  r1 * math.cos(math.radians(d1)) - r2 * math.cos(math.radians(d2))) < 1e-6:
        return
    left = side_of_cut(f, bins, beams, cut)
    if left.all() or not left.any():
        with pytest.raises(InputError, match="does not cross the segment"):
            split_parts(f, bins, beams, cut)
        return
    a, b = split_parts(f, bins, beams, cut)
    assert a.n_px >= b.n_px and a.n_px + b.n_px == len(cells)
    got = [set(zip(g.bins.tolist(), g.beams.tolist())) for g in (a, b)]
    assert got[0] | got[1] == cells and not got[0] & got[1]             # a partition of the segment
    for g in (a, b):                                                     # each wholly on one side
        assert len(set(side_of_cut(f, g.bins, g.beams, cut).tolist())) == 1
        assert f.intensity[g.peak] == f.intensity[g.bins, g.beams].max()
    # the side of a cell is where its centre lies in the imaging plane, left of a -> b
    (ra, ta), (rb, tb) = cut
    r, t = f.ranges[bins], f.bearings[beams]
    ax, ay, bx, by = ra * math.sin(ta), ra * math.cos(ta), rb * math.sin(tb), rb * math.cos(tb)
    want = (bx - ax) * (r * np.cos(t) - ay) - (by - ay) * (r * np.sin(t) - ax) > 0
    assert np.array_equal(left, want)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(3, 7), st.booleans())
def test_a_bent_cut_puts_each_cell_on_its_side_of_the_curve(seed, n_points, backwards):
    """A freehand cut that runs across the fan (x always growing) splits the plane into the cells above
    it and those below, its end stretches carried on; left of it, seen from its first point, is above
    when it runs to starboard and below when it runs to port."""
    f = _frame()
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(-1.5, 1.5, n_points))
    if np.min(np.diff(x)) < 0.05:
        return
    y = rng.uniform(3.0, 7.0, n_points)
    cut = [(float(np.hypot(a, b)), float(np.arctan2(a, b))) for a, b in zip(x, y)]
    bins, beams = rng.integers(0, f.n_bins, 400), rng.integers(0, f.n_beams, 400)
    r, t = f.ranges[bins], f.bearings[beams]
    qx, qy = r * np.sin(t), r * np.cos(t)
    k = np.clip(np.searchsorted(x, qx) - 1, 0, n_points - 2)            # the stretch below each x, ends carried on
    curve = y[k] + (y[k + 1] - y[k]) * (qx - x[k]) / (x[k + 1] - x[k])
    clear = np.abs(qy - curve) > 1e-6
    got = side_of_cut(f, bins, beams, cut[::-1] if backwards else cut)
    assert np.array_equal(got[clear], (qy > curve)[clear] != backwards)


def test_a_bad_cut_says_what_is_wrong_in_one_line():
    f = _frame()
    bins, beams = np.arange(40, 50), np.full(10, 30)
    for cut, why in (([(4.0, 0.0)], "2 finite"), ([(4.0, 0.0), (4.0, 0.0)], "two different points"),
                     ([(4.0, 0.0), (float("nan"), 0.1)], "2 finite"),
                     ([(1.2, -0.2), (1.2, 0.2)], "does not cross")):
        with pytest.raises(InputError, match=why) as e:
            split_parts(f, bins, beams, cut)
        assert "\n" not in str(e.value)


def test_splitting_a_segment_keeps_the_operators_class_on_both_parts_in_one_undo_step(tank, capsys):
    from sonardesk.core.segments.pipeline import ensure_frame_segments, frame_segments, segment_frame, store_segments
    with Session.open(tank) as s:
        tire = next(c for c in s.classes() if c.name == "tire")
        segs = ensure_frame_segments(s, 4)
        before = [g.id for g in segs]
        big = max(segs, key=lambda g: g.mask.sum())
        s.commands.push(LabelSegments([big.id], tire.id))
        f = s.frames[4]
        cut = cut_across(f, *big.pixels())
        a, b = split_segment(s, big.id, cut)
        assert s.drawn_segment_ids(4) == [a, b]
        now = {g.id: g for g in frame_segments(s, 4)}
        assert big.id not in now and now[a].mask.sum() >= now[b].mask.sum()
        assert now[a].mask.sum() + now[b].mask.sum() == big.mask.sum()
        cells = lambda g: set(zip(*(v.tolist() for v in g.pixels())))    # noqa: E731
        assert cells(now[a]) | cells(now[b]) == cells(big)
        labels = s.segment_labels(4)
        assert labels[a][:2] == labels[b][:2] == (tire.id, LabelSource.OPERATOR) and big.id not in labels
        got, feats = segment_frame(s, 4)
        store_segments(s, 4, got, feats)                             # a labelled frame keeps its segments
        assert set(g.id for g in frame_segments(s, 4)) == set(now)
        s.commands.undo()                                             # one step: all of it
        assert s.drawn_segment_ids(4) == [] and s.segment_labels(4)[big.id][0] == tire.id
        assert [g.id for g in frame_segments(s, 4)] == before
        s.commands.redo()
        assert s.drawn_segment_ids(4) == [a, b] and s.segment_labels(4)[b][0] == tire.id
        snapshot = (s.drawn_segment_ids(), s.segment_labels())
        with pytest.raises(InputError, match="does not cross"):
            split_segment(s, a, [(f.ranges[2], f.bearings[0]), (f.ranges[2], f.bearings[-1])])    # far from it
        with pytest.raises(InputError, match="no such segment"):
            split_segment(s, big.id, cut)
        assert (s.drawn_segment_ids(), s.segment_labels()) == snapshot
        assert "split_segment" in [r[0] for r in s.store.reader().execute("SELECT kind FROM events")]
        other = before[1] if before[0] == big.id else before[0]
        o = next(g for g in segs if g.id == other)
        cut_o = cut_across(f, *o.pixels())
    from sonardesk.app.cli import main
    arg = ";".join(f"{r},{math.degrees(t)}" for r, t in cut_o)
    assert main(["segments", "split", str(tank), "--segment", str(other), "--cut", arg]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["replaces"] == other and out["frame"] == 4 and len(out["parts"]) == 2
    assert sum(p["pixels"] for p in out["parts"]) == int(o.mask.sum()) and all(p["label"] is None for p in out["parts"])
    for args, why in ((["--segment", str(other), "--cut", arg], f"no segment {other}"),
                      (["--segment", str(out["parts"][0]["segment"]), "--cut", "1.2,-20;1.2,-19"], "does not cross"),
                      (["--segment", str(out["parts"][0]["segment"]), "--cut", "4,x;5,2"], "--cut point 1")):
        assert main(["segments", "split", str(tank), *args]) == 2
        err = capsys.readouterr().err.strip()
        assert why in err and "\n" not in err


def largest_segment_labelled(make_window, tank, qtbot, key, what: str):
    """A window on tank ping 5 with the Segments panel in front and the view focused; `key` pressed with
    nothing selected says to select a segment to `what` it; the largest segment is then given class 9
    and selected. Returns (window, that segment)."""
    from PySide6 import QtCore, QtWidgets
    w = make_window(tank)
    w.docks["Segments"].show()
    w.docks["Segments"].raise_()
    w.session.current_index = 4
    qtbot.waitUntil(lambda: bool(w.segment_panel.segments), timeout=10000)
    w.activateWindow()
    w.sonar_view.glw.setFocus()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is w, timeout=3000)
    w.segment_panel.select(None)
    qtbot.keyClick(w.sonar_view.glw, key)                             # nothing selected: says what to do
    assert f"select a segment of this ping to {what} it" in w.statusBar().currentMessage()
    big = max(w.segment_panel.segments, key=lambda g: g.mask.sum())
    w.segment_panel.select(big.id)
    w.segment_panel.assign_number(9)
    w.segment_panel.select(big.id)
    return w, big


def test_splitting_a_segment_on_the_view(make_window, tank, qtbot, artifacts):
    """K, then two clicks across the selected segment: it is cut in two, the smaller part selected with
    the class of the whole; Delete takes that part away (a floor leak), Ctrl+Z brings it all back."""
    from PySide6 import QtCore
    w, big = largest_segment_labelled(make_window, tank, qtbot, QtCore.Qt.Key_K, "split")
    s = w.session
    assert not w.drawing.active
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_K)
    assert w.drawing.active and f"split segment {big.id}" in w.statusBar().currentMessage()
    (p, q) = cut_across(s.frames[4], *big.pixels(), shift=0.15)
    w._route_click(*p)
    assert w.statusBar().currentMessage() == f"split segment {big.id}: 1 of the line's 2 points"
    w.sonar_view.plot.autoRange(padding=0.02)
    w._route_click(*q)                                               # the second click cuts
    assert not w.drawing.active
    a, b = s.drawn_segment_ids(4)
    assert w.segment_panel.selected == b and {a, b} <= {g.id for g in w.segment_panel.segments}
    name = s.classes()[8].name
    assert w.statusBar().currentMessage().startswith(f"segment {big.id} split into {a} and {b}, both {name}; {b} is selected")
    t = w.segment_panel.table
    assert {f"{a} drawn", f"{b} drawn"} <= {t.item(r, 0).text() for r in range(t.rowCount())}
    w.grab().save(str(artifacts / "segment_split.png"))
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Delete)           # the smaller part was a leak: it goes
    assert s.drawn_segment_ids(4) == [a]
    w.undo()
    w.undo()
    assert s.drawn_segment_ids(4) == [] and big.id in s.segment_labels(4)
    assert big.id in {g.id for g in w.segment_panel.segments}
    w.segment_panel.select(big.id)                                   # Escape gives a split up
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_K)
    w._route_click(*p)
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_Escape)
    assert not w.drawing.active and s.drawn_segment_ids(4) == [] and not w.sonar_view.capture_drag
    # a drag draws a cut that bends: the parts lie on either side of the path the mouse took
    from test_brush_segments import drag_on_view
    f = s.frames[4]
    (x0, y0), (x1, y1) = ((r * math.sin(t), r * math.cos(t)) for r, t in (p, q))
    mx, my = (x0 + x1) / 2 + 0.25 * (y1 - y0), (y0 + y1) / 2 - 0.25 * (x1 - x0)     # a bend off the straight line
    bent = [p, (math.hypot(mx, my), math.atan2(mx, my)), q]
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_K)
    assert w.sonar_view.capture_drag and "or drag along" in w.statusBar().currentMessage()
    before, held = w.sonar_view.plot.vb.viewRange(), []

    def mid_drag():
        held.extend(w.drawing.overlay.points)
        x, y = w.drawing.overlay.line.getData()
        assert len(x) == len(held) >= 3 and (x[0], y[0]) != (x[-1], y[-1])     # an open line, not an outline
        w.grab().save(str(artifacts / "segment_split_dragging.png"))
    drag_on_view(qtbot, w.sonar_view, bent, hold=mid_drag)
    assert not w.drawing.active and not w.sonar_view.capture_drag and w.sonar_view.plot.vb.viewRange() == before
    a, b = s.drawn_segment_ids(4)
    want = split_parts(f, *big.pixels(), held)
    cells = lambda g: set(zip(*(v.tolist() for v in g.pixels())))    # noqa: E731
    got = {g.id: cells(g) for g in w.segment_panel.segments if g.id in (a, b)}
    assert [got[a], got[b]] == [set(zip(g.bins.tolist(), g.beams.tolist())) for g in want]
    assert s.commands.undo_text == f"split segment {big.id}"
    w.grab().save(str(artifacts / "segment_split_bent.png"))
    w.undo()
    assert s.drawn_segment_ids(4) == []


def test_joining_pieces_makes_one_segment_with_a_persons_class_in_one_undo_step(tank, capsys):
    """The pieces the segmenter cut one object into become one drawn segment of all their cells, with the
    first class a person gave any of them (a machine's suggestion is not carried); undo brings them back."""
    from sonardesk.core.segments.pipeline import ensure_frame_segments, frame_segments
    from sonardesk.core.segments.split import join_segments
    with Session.open(tank) as s:
        chain = next(c for c in s.classes() if c.name == "chain")
        segs = ensure_frame_segments(s, 4)
        assert len(segs) >= 3
        a, b, c = segs[:3]
        s.commands.push(LabelSegments([a.id], chain.id, LabelSource.SUGGESTED, 0.9))    # a machine's
        s.commands.push(LabelSegments([b.id], chain.id))                                 # a person's
        new = join_segments(s, [a.id, b.id])
        (g,) = [x for x in frame_segments(s, 4) if x.id == new]
        cells = lambda x: set(zip(*(v.tolist() for v in x.pixels())))    # noqa: E731
        assert cells(g) == cells(a) | cells(b) and s.drawn_segment_ids(4) == [new]
        assert s.segment_labels(4)[new][:2] == (chain.id, LabelSource.OPERATOR)
        assert not {a.id, b.id} & {x.id for x in frame_segments(s, 4)}
        assert s.commands.undo_text == f"join segments {a.id}, {b.id}"
        s.commands.undo()
        assert s.drawn_segment_ids(4) == [] and {a.id, b.id} <= {x.id for x in frame_segments(s, 4)}
        assert s.segment_labels(4)[a.id][1] is LabelSource.SUGGESTED and s.segment_labels(4)[b.id][0] == chain.id
        s.commands.redo()
        assert s.drawn_segment_ids(4) == [new]
        other = ensure_frame_segments(s, 5)[0].id
        snapshot = (s.drawn_segment_ids(), s.segment_labels())
        for ids, why in (([new], "at least two"), ([new, new], "at least two"), ([new, 10**6], "no such segment"),
                         ([new, other], "only segments of one ping")):
            with pytest.raises(InputError, match=why):
                join_segments(s, ids)
        assert (s.drawn_segment_ids(), s.segment_labels()) == snapshot
        assert "join_segments" in [r[0] for r in s.store.reader().execute("SELECT kind FROM events")]
        c_px = int(c.mask.sum())
    from sonardesk.app.cli import main
    assert main(["segments", "join", str(tank), "--segments", f"{new},{c.id}"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["replaces"] == [new, c.id] and out["frame"] == 4 and out["label"] == "chain"
    assert out["pixels"] == int(g.mask.sum()) + c_px
    for arg, why in ((f"{new},{c.id}", f"segment {new}: no such segment"), ("4,x", "--segments '4,x'")):
        assert main(["segments", "join", str(tank), "--segments", arg]) == 2
        err = capsys.readouterr().err.strip()
        assert why in err and "\n" not in err


def test_joining_on_the_view(make_window, tank, qtbot, artifacts):
    """J with a segment selected, then a click on another: one segment, selected; a click on none says
    what to do; Ctrl+Z brings the pieces back."""
    from PySide6 import QtCore, QtWidgets
    w = make_window(tank)
    w.docks["Segments"].show()
    w.docks["Segments"].raise_()
    s = w.session
    s.current_index = 4
    qtbot.waitUntil(lambda: len(w.segment_panel.segments) >= 2, timeout=10000)
    w.activateWindow()
    w.sonar_view.glw.setFocus()
    qtbot.waitUntil(lambda: QtWidgets.QApplication.activeWindow() is w, timeout=3000)
    a, b = w.segment_panel.segments[:2]
    w.segment_panel.select(a.id)
    qtbot.keyClick(w.sonar_view.glw, QtCore.Qt.Key_J)
    assert w.drawing.active and f"join segment {a.id}" in w.statusBar().currentMessage()
    f = s.frames[4]
    w._route_click(float(f.ranges[1]), float(f.bearings[0]))          # the fan's corner: no segment there
    assert w.drawing.active and "click another segment" in w.statusBar().currentMessage()
    bins, beams = b.pixels()
    k = len(bins) // 2
    w._route_click(float(f.ranges[bins[k]]), float(f.bearings[beams[k]]))
    assert not w.drawing.active
    (new,) = s.drawn_segment_ids(4)
    assert w.segment_panel.selected == new
    assert w.statusBar().currentMessage() == f"segments {a.id} and {b.id} joined into {new} (Ctrl+Z takes it back)"
    # the view outlines every piece of the joined segment, not only its largest
    from sonardesk.core.segments.outline import outline_pieces
    from sonardesk.widgets.segment_overlay import SegmentOverlay
    joined = next(g for g in w.segment_panel.segments if g.id == new)
    pieces = outline_pieces(joined.mask, int(joined.features.get("bridge", 0)))
    ov = next(o for o in w.sonar_view.overlays if isinstance(o, SegmentOverlay))
    (curve,) = [c for c in ov._curves if c.isVisible() and c.opts["pen"].color().name() == "#ffffff"]
    x, y = curve.getData()
    assert int(np.isnan(x).sum()) + 1 == len(pieces)
    cb = np.concatenate([a.pixels()[0], b.pixels()[0]])
    cm = np.concatenate([a.pixels()[1], b.pixels()[1]])
    vx, vy = w.sonar_view.to_view(f.ranges[cb], f.bearings[cm])
    assert np.nanmin(x) <= vx.min() + 1e-6 and np.nanmax(x) >= vx.max() - 1e-6
    assert np.nanmin(y) <= vy.min() + 1e-6 and np.nanmax(y) >= vy.max() - 1e-6
    w.grab().save(str(artifacts / "segments_joined.png"))
    w.undo()
    assert s.drawn_segment_ids(4) == [] and {a.id, b.id} <= {g.id for g in w.segment_panel.segments}


def test_a_segment_split_and_joined_again_is_described_as_the_segmenter_described_it(tank):
    """The peak rule grows a segment across gaps (its bridge) and closes them to take its shape. A split
    and a join of the parts give back the same cells; they must give back the same shape too, and the
    drawn segments keep the bridge, so a reshaped segment's features are not those of its largest scrap."""
    from sonardesk.core.segments.pipeline import ensure_frame_segments, frame_segments
    from sonardesk.core.segments.split import join_segments, split_segment
    with Session.open(tank) as s:
        segs = ensure_frame_segments(s, 4)
        big = max(segs, key=lambda g: g.mask.sum())
        bridge = int(big.features["bridge"])
        assert bridge > 0                          # the tank's preset grows segments across gaps
        f = s.frames[4]
        parts = split_segment(s, big.id, cut_across(f, *big.pixels()))
        by_id = {g.id: g for g in frame_segments(s, 4)}
        assert all(int(by_id[p].features["bridge"]) == bridge for p in parts)
        whole = join_segments(s, parts)
        (g,) = [x for x in frame_segments(s, 4) if x.id == whole]
        cells = lambda x: set(zip(*(v.tolist() for v in x.pixels())))    # noqa: E731
        assert cells(g) == cells(big) and int(g.features["bridge"]) == bridge
        for k in ("area", "perimeter", "hull_area", "pixel_count"):
            assert g.features[k] == pytest.approx(big.features[k], rel=1e-9), k
