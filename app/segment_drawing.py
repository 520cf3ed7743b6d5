"""Edit > Draw a segment (O): the operator outlines an object the segmenter missed, point by point on the
view; Enter stores the outline as a segment of that ping (one undoable step, kept through re-segmenting),
selected in the Segments panel so a number key labels it; Backspace takes the last point back, Escape or
O again gives up; Delete takes away the selected drawn segment. Shift+O redraws the selected segment: the
outline replaces it and takes the class the operator gave it (a leak onto the floor trimmed, a part grown
to the whole object). K splits the selected segment along a line of two clicks across it, or along the
path of a drag (a cut that bends with the join; the drag does not pan while K is on); J joins the
selected segment and the next one clicked (pieces of one object)."""

from __future__ import annotations

import numpy as np
from PySide6 import QtGui

from sonardesk.core.errors import InputError
from sonardesk.widgets.outline_overlay import OutlineOverlay


class SegmentDrawing:
    def __init__(self, window):
        self.w = window
        self.overlay = window.sonar_view.add_overlay(OutlineOverlay())
        self._waiting = False          # Enter pressed before the frame could be segmented: store when it can
        self._replacing: int | None = None     # Shift+O: the segment the outline will replace
        self._splitting: int | None = None     # K: the segment the line will cut
        self._joining: int | None = None       # J: the segment the next one clicked joins
        window.segment_panel.pattern_job.ready.connect(self._pattern_ready)
        window.sonar_view.dragged.connect(self.drag)

    @property
    def active(self) -> bool:
        return self.overlay.active

    def toggle(self, replacing: int | None = None, splitting: int | None = None, joining: int | None = None) -> None:
        s = self.w.session
        if getattr(self.w, "brush", None) is not None and self.w.brush.active:
            self.w.brush.end()
        if self.overlay.active:
            self.overlay.end()
            self._waiting = False
            self._replacing = self._splitting = self._joining = None
            self.sync_drag()
            self._say("drawing a segment: given up")
        elif self.w.annotator.active_frame is not None:
            self._say("a frame is being annotated: accept (Enter) or skip (Esc) it before drawing a segment")
        elif s is None or not len(s) or s.recording:
            self._say("open a recorded session to draw a segment" if s is None or not len(s)
                      else "segments are drawn on recorded pings: stop the dive first")
        else:
            if self.w.measure.active:
                from .live import toggle_measure
                toggle_measure(self.w)
            self._replacing, self._splitting, self._joining = replacing, splitting, joining
            self.overlay.begin(s.current_index, closed=splitting is None)
            self.sync_drag()
            if joining is not None:
                return self._say(f"join segment {joining}: click the other piece of its object; Escape gives up", 0)
            if splitting is not None:
                return self._say(f"split segment {splitting}: click two points on a line across it, or drag along "
                                 "where the two things it holds meet; Escape gives up", 0)
            what = "draw a segment" if replacing is None else f"redraw segment {replacing}"
            self._say(f"{what}: click round the object on the fan; Enter stores it, Backspace "
                      "takes a point back, Escape gives up", 0)

    def toggle_redraw(self, split: bool = False, join: bool = False) -> None:
        """Shift+O: outline the selected segment's object again; the outline replaces the segment.
        K (split): a line across the selected segment cuts it in two. J (join): the next segment clicked
        and the selected one become one."""
        s, sid = self.w.session, self.w.segment_panel.selected
        what = "split" if split else "join" if join else "redraw"
        if self.overlay.active:
            self.toggle()
        elif s is None or sid is None or sid not in {g.id for g in self.w.segment_panel.segments}:
            self._say(f"select a segment of this ping to {what} it (click it, or Tab)")
        else:
            self.toggle(replacing=sid if what == "redraw" else None, splitting=sid if split else None,
                        joining=sid if join else None)

    def click(self, r: float, theta: float) -> None:
        s = self.w.session
        if s is not None and s.current_index != self.overlay.frame_idx:
            self.overlay.begin(s.current_index)        # the ping changed: an outline belongs to one ping
            self._waiting = False
            if self._replacing is not None or self._splitting is not None or self._joining is not None:
                self.overlay.end()                      # the segment being redrawn lies on the other ping
                self._replacing = self._splitting = self._joining = None
                self.sync_drag()
                self._say("redrawing ended: the segment lies on the ping before")
                return
        if self._joining is not None:
            return self._join_at(r, theta)
        self.overlay.add_point(r, theta)
        if self._splitting is not None and len(self.overlay.points) >= 2:
            self.finish()
            return
        self._count()

    def drag(self, phase: str, r: float, theta: float, modifiers=None) -> int | None:
        """A drag while splitting (K): its path is the cut, drawn as the mouse goes and made when the button
        comes up (points closer than a range cell to the last one kept are left out)."""
        s = self.w.session
        if self._splitting is None or not self.overlay.active or s is None:
            return None
        if s.current_index != self.overlay.frame_idx:
            return self.click(r, theta)                 # ends the split, saying why
        if phase == "start":
            self.overlay.points.clear()
        f = s.frames[self.overlay.frame_idx]
        step = float(abs(f.ranges[1] - f.ranges[0])) if f.n_bins > 1 else 0.0
        last = self.overlay.points[-1] if self.overlay.points else None
        far = last is None or np.hypot(r * np.sin(theta) - last[0] * np.sin(last[1]),
                                       r * np.cos(theta) - last[0] * np.cos(last[1])) >= step
        if far or phase == "finish":
            self.overlay.add_point(r, theta)
        if phase != "finish":
            n = len(self.overlay.points)
            self._say(f"split segment {self._splitting}: a cut of {n} point{'s' * (n != 1)}, made when the button comes up", 0)
            return None
        return self._finish_split(list(self.overlay.points))

    def sync_drag(self) -> None:
        """A left drag on the view draws the cut while splitting, paints while brushing, and pans otherwise
        (the one place that sets the view's capture_drag; the brush calls it too)."""
        brush = getattr(self.w, "brush", None)
        self.w.sonar_view.capture_drag = bool((self.overlay.active and self._splitting is not None)
                                              or (brush is not None and brush.active))

    def undo_point(self) -> None:
        if self.overlay.active:
            self.overlay.undo_point()
            self._count()

    def _count(self) -> None:
        n = len(self.overlay.points)
        if self._splitting is not None:
            return self._say(f"split segment {self._splitting}: {n} of the line's 2 points", 0)
        what = "draw a segment" if self._replacing is None else f"redraw segment {self._replacing}"
        self._say(f"{what}: {n} point{'s' * (n != 1)}" + ("; Enter stores it" if n >= 3 else ""), 0)

    def finish(self) -> int | None:
        """Store the outline; the new segment's id (None when it could not be stored, and why is shown)."""
        from sonardesk.core.segments.drawn import draw_segment, redraw_segment
        from sonardesk.widgets.segment_panel import frame_segments_ready
        s, idx = self.w.session, self.overlay.frame_idx
        pts = list(self.overlay.points)
        if self._splitting is not None:
            return self._finish_split(pts)
        if self._joining is not None:
            self._say(f"join segment {self._joining}: click the other piece of its object (Escape gives up)", 0)
            return None
        if len(pts) < 3:
            self._say(f"draw a segment: {len(pts)} point{'s' * (len(pts) != 1)}; an outline needs at least 3", 0)
            return None
        if not frame_segments_ready(s, idx):
            # the frame's own segments come first, and the first stop on a sonar geometry estimates its
            # insonification pattern from many frames (about a second): off the GUI thread, the outline waiting
            self._waiting = True
            self.w.segment_panel.pattern_job.start(s, idx)
            self._say("the outline is stored as soon as this sonar's insonification pattern is estimated "
                      "(a moment; Escape gives up)", 0)
            return None
        self._waiting = False
        self.overlay.end()
        old, self._replacing = self._replacing, None
        try:
            sid = draw_segment(s, idx, pts) if old is None else redraw_segment(s, old, idx, pts)
        except InputError as e:
            self._say(f"segment not stored: {e}")
            return None
        self.w.segment_panel.select(sid)
        label = s.segment_labels(idx).get(sid)
        if old is None or label is None:
            self._say(f"segment {'drawn' if old is None else f'{old} redrawn'} on ping {idx + 1}: label it with a "
                      "number key (Ctrl+Z takes it back)")
        else:
            name = next((c.name for c in s.classes() if c.id == label[0]), "?")
            self._say(f"segment {old} redrawn on ping {idx + 1}, as {name} (Ctrl+Z takes it back)")
        return sid

    def _finish_split(self, pts: list) -> int | None:
        from sonardesk.core.segments.split import split_segment
        s, old = self.w.session, self._splitting
        if len(pts) < 2:
            self._say(f"split segment {old}: {len(pts)} of the line's 2 points", 0)
            return None
        self.overlay.end()
        self._splitting = None
        self.sync_drag()
        try:
            ids = split_segment(s, old, pts)
        except InputError as e:
            self._say(f"segment {old} not split: {e}")
            return None
        self.w.segment_panel.select(ids[-1])            # the smaller part: the leak, or the other object
        label = s.segment_labels(s.current_index).get(ids[-1])
        name = next((c.name for c in s.classes() if label is not None and c.id == label[0]), None)
        self._say(f"segment {old} split into {ids[0]} and {ids[-1]}" + (f", both {name}" if name else "") +
                  f"; {ids[-1]} is selected: a number key labels it, Delete takes it away (Ctrl+Z undoes the split)")
        return ids[-1]

    def _join_at(self, r: float, theta: float) -> int | None:
        from sonardesk.core.segments.split import join_segments
        from sonardesk.widgets.segment_hit import segment_at
        s, first = self.w.session, self._joining
        other = segment_at(self.w.sonar_view, self.w.segment_panel.segments, r, theta)
        if other is None or other == first:
            self._say(f"join segment {first}: click another segment of this ping (Escape gives up)", 0)
            return None
        self.overlay.end()
        self._joining = None
        try:
            sid = join_segments(s, [first, other])
        except InputError as e:
            self._say(f"segments not joined: {e}")
            return None
        self.w.segment_panel.select(sid)
        label = s.segment_labels(s.current_index).get(sid)
        name = next((c.name for c in s.classes() if label is not None and c.id == label[0]), None)
        self._say(f"segments {first} and {other} joined into {sid}" + (f", as {name}" if name else "") +
                  " (Ctrl+Z takes it back)")
        return sid

    def _pattern_ready(self, gid: int) -> None:
        s = self.w.session
        if self._waiting and self.overlay.active and s is not None and s.frames.geometry_id(self.overlay.frame_idx) == gid:
            self.finish()

    def delete_selected(self) -> None:
        """Delete: take away the selected segment if the operator drew it (undoable, wherever it is in the history)."""
        from sonardesk.core.session import DeleteDrawnSegment
        s, sid = self.w.session, self.w.segment_panel.selected
        if s is None or sid is None:
            return
        if sid not in s.drawn_segment_ids(s.current_index):
            self._say("Delete takes away a segment you drew; the segmenter's come back whenever the frame is segmented")
            return
        s.commands.push(DeleteDrawnSegment(sid))
        self._say(f"drawn segment {sid} deleted (Ctrl+Z brings it back with its label)")

    def _say(self, text: str, ms: int = 8000) -> None:
        self.w.statusBar().showMessage(text, ms)


def install(window) -> SegmentDrawing:
    d = SegmentDrawing(window)
    window.drawing = d
    return d


def menu_action(window, menu) -> QtGui.QAction:
    a = menu.addAction("&Draw a segment (outline an object)", window.drawing.toggle, QtGui.QKeySequence("O"))
    a.setStatusTip("Outline an object the segmenter missed; Enter stores it as a segment you can label")
    r = menu.addAction("&Redraw the selected segment", window.drawing.toggle_redraw, QtGui.QKeySequence("Shift+O"))
    r.setStatusTip("Outline the selected segment's object again: the outline replaces it and keeps its class")
    k = menu.addAction("&Split the selected segment", lambda: window.drawing.toggle_redraw(split=True),
                       QtGui.QKeySequence("K"))
    k.setStatusTip("Click two points on a line across the selected segment, or drag along the join: it is cut in "
                   "two, each part keeping its class. For two objects that touch; an object along the floor band: "
                   "redraw it")
    j = menu.addAction("&Join the selected segment to another", lambda: window.drawing.toggle_redraw(join=True),
                       QtGui.QKeySequence("J"))
    j.setStatusTip("Then click another segment of the ping: the pieces the segmenter cut one object into become one")
    menu.addAction("D&elete the drawn segment", window.drawing.delete_selected, QtGui.QKeySequence("Delete"))
    return a
