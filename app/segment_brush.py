"""Edit > Brush the selected segment (B): each click paints a dab of the round brush onto the selected
segment and each drag paints a stroke, Shift erases; [ and ] make the brush smaller and larger; B again
or Escape ends. While the brush is on, a left drag paints instead of panning (the wheel still zooms).
Each dab or stroke is one undoable step (core/segments/brush.py), and the segment it makes stays
selected, so the next one goes on painting the same object."""

from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtGui

from sonardesk.core.errors import InputError
from sonardesk.core.segments.brush import BRUSH_RADII_M, DEFAULT_RADIUS_M
from sonardesk.widgets.brush_overlay import BrushOverlay


class SegmentBrush:
    def __init__(self, window):
        self.w = window
        self.overlay = window.sonar_view.add_overlay(BrushOverlay())
        self.radius_m = DEFAULT_RADIUS_M
        self._chain: list[int] = []          # the segment brushed, then the one each dab made
        self._frame: int | None = None
        self._stroke: list[tuple[float, float]] | None = None     # the drag's path while the button is down
        self._stroke_erase = False
        window.sonar_view.dragged.connect(self.drag)

    @property
    def active(self) -> bool:
        return self.overlay.active

    def toggle(self) -> None:
        s, sid = self.w.session, self.w.segment_panel.selected
        if self.active:
            return self.end("brushing ended")
        if self.w.drawing.active:
            self.w.drawing.toggle()
        if self.w.annotator.active_frame is not None:
            return self._say("a frame is being annotated: accept (Enter) or skip (Esc) it before brushing a segment")
        if s is None or s.recording:
            return self._say("segments are brushed on recorded pings: stop the dive first" if s is not None
                             else "open a session to brush a segment")
        if sid is None or sid not in {g.id for g in self.w.segment_panel.segments}:
            return self._say("select a segment of this ping to brush it (click it, or Tab)")
        self._chain, self._frame = [sid], s.current_index
        self.overlay.set_active(True, self.radius_m, erase=False)
        self.w.drawing.sync_drag()
        self._prompt()

    def end(self, why: str | None = None) -> None:
        self.overlay.set_active(False)
        self.overlay.set_stroke(None)
        self.w.drawing.sync_drag()
        self._chain, self._frame, self._stroke = [], None, None
        if why:
            self._say(why)

    def resize(self, step: int) -> None:
        """[ (-1) and ] (+1): the next brush size down or up."""
        sizes = list(BRUSH_RADII_M)
        k = min(range(len(sizes)), key=lambda i: abs(sizes[i] - self.radius_m))
        self.radius_m = sizes[max(0, min(len(sizes) - 1, k + step))]
        self.overlay.set_active(self.active, self.radius_m)
        if self.active:
            self._prompt()

    def click(self, r: float, theta: float, modifiers=None) -> int | None:
        """A click: one dab at (r, theta)."""
        return self._apply((r, theta), self._shift(modifiers))

    def drag(self, phase: str, r: float, theta: float, modifiers=None) -> int | None:
        """The view's drag while the brush is on: the path grows as the mouse goes (the overlay shows the
        dabs it will paint) and is painted as one stroke when the button comes up."""
        if not self.active or self.w.annotator.active_frame is not None:
            return None
        if phase == "start" or self._stroke is None:
            self._stroke, self._stroke_erase = [], self._shift(modifiers)
        if np.isfinite(r) and np.isfinite(theta):
            self._stroke.append((float(r), float(theta)))
        self.overlay.set_stroke(self._stroke, erase=self._stroke_erase)
        if phase != "finish":
            return None
        path, self._stroke = self._stroke, None
        self.overlay.set_stroke(None)
        return self._apply(path, self._stroke_erase) if path else None

    @staticmethod
    def _shift(modifiers) -> bool:
        return bool(modifiers is not None and modifiers & QtCore.Qt.ShiftModifier)

    def _apply(self, at, erase: bool) -> int | None:
        """Paint or erase a dab ((r, theta)) or a stroke (a list of them) on the chain's newest segment."""
        from sonardesk.core.segments.brush import brush_segment
        s = self.w.session
        if s is None or s.current_index != self._frame:
            self.end("brushing ended: the segment lies on another ping")
            return None
        target = self._target()
        if target is None:
            self.end("brushing ended: the brushed segment was taken back (select a segment and press B again)")
            return None
        what = "stroke" if isinstance(at, list) else "dab"
        try:
            sid = brush_segment(s, target, at, self.radius_m, erase=erase)
        except InputError as e:
            self._say(f"segment {target} not {'erased' if erase else 'painted'}: {e}", 0)
            return None
        self._chain.append(sid)
        self.w.segment_panel.select(sid)
        n = next((int(g.mask.sum()) for g in self.w.segment_panel.segments if g.id == sid), None)
        label = s.segment_labels(s.current_index).get(sid)
        name = next((c.name for c in s.classes() if label is not None and c.id == label[0]), None)
        self._say(f"segment {target} {'erased' if erase else 'painted'} into {sid}" +
                  (f" ({n} px" + (f", {name})" if name else ")") if n is not None else "") +
                  f"; {self._keys()} (Ctrl+Z takes the {what} back)", 0)
        return sid

    def _target(self) -> int | None:
        """The newest segment of the chain still on the ping (an undone dab hands back the one before)."""
        have = {g.id for g in self.w.segment_panel.segments}
        return next((i for i in reversed(self._chain) if i in have), None)

    def _keys(self) -> str:
        return f"click or drag paints, with Shift erases, [ ] size ({self.radius_m:g} m), B or Escape ends"

    def _prompt(self) -> None:
        self._say(f"brush segment {self._target()}: {self._keys()}", 0)

    def _say(self, text: str, ms: int = 8000) -> None:
        self.w.statusBar().showMessage(text, ms)


def install(window, menu) -> SegmentBrush:
    b = SegmentBrush(window)
    window.brush = b
    a = menu.addAction("&Brush the selected segment", b.toggle, QtGui.QKeySequence("B"))
    a.setStatusTip("Click or drag to paint cells onto the selected segment, with Shift to erase them: for an "
                   "edge the segmenter left out or a rim of floor it took in")
    menu.addAction("Brush s&maller", lambda: b.resize(-1), QtGui.QKeySequence("["))
    menu.addAction("Brush &larger", lambda: b.resize(+1), QtGui.QKeySequence("]"))
    return b
