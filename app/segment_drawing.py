"""Edit > Draw a segment (O): the operator outlines an object the segmenter missed, point by point on the
view; Enter stores the outline as a segment of that ping (one undoable step, kept through re-segmenting),
selected in the Segments panel so a number key labels it; Backspace takes the last point back, Escape or
O again gives up; Delete takes away the selected drawn segment."""

from __future__ import annotations

from PySide6 import QtGui

from sonardesk.core.errors import InputError
from sonardesk.widgets.outline_overlay import OutlineOverlay


class SegmentDrawing:
    def __init__(self, window):
        self.w = window
        self.overlay = window.sonar_view.add_overlay(OutlineOverlay())
        self._waiting = False          # Enter pressed before the frame could be segmented: store when it can
        window.segment_panel.pattern_job.ready.connect(self._pattern_ready)

    @property
    def active(self) -> bool:
        return self.overlay.active

    def toggle(self) -> None:
        s = self.w.session
        if self.overlay.active:
            self.overlay.end()
            self._waiting = False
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
            self.overlay.begin(s.current_index)
            self._say("draw a segment: click round the object on the fan; Enter stores it, Backspace "
                      "takes a point back, Escape gives up", 0)

    def click(self, r: float, theta: float) -> None:
        s = self.w.session
        if s is not None and s.current_index != self.overlay.frame_idx:
            self.overlay.begin(s.current_index)        # the ping changed: an outline belongs to one ping
            self._waiting = False
        self.overlay.add_point(r, theta)
        n = len(self.overlay.points)
        self._say(f"draw a segment: {n} point{'s' * (n != 1)}" + ("; Enter stores it" if n >= 3 else ""), 0)

    def undo_point(self) -> None:
        if self.overlay.active:
            self.overlay.undo_point()
            n = len(self.overlay.points)
            self._say(f"draw a segment: {n} point{'s' * (n != 1)}" + ("; Enter stores it" if n >= 3 else ""), 0)

    def finish(self) -> int | None:
        """Store the outline; the new segment's id (None when it could not be stored, and why is shown)."""
        from sonardesk.core.segments.drawn import draw_segment
        from sonardesk.widgets.segment_panel import frame_segments_ready
        s, idx = self.w.session, self.overlay.frame_idx
        pts = list(self.overlay.points)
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
        try:
            sid = draw_segment(s, idx, pts)
        except InputError as e:
            self._say(f"segment not stored: {e}")
            return None
        self.w.segment_panel.select(sid)
        self._say(f"segment drawn on ping {idx + 1}: label it with a number key (Ctrl+Z takes it back)")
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
    menu.addAction("D&elete the drawn segment", window.drawing.delete_selected, QtGui.QKeySequence("Delete"))
    return a
