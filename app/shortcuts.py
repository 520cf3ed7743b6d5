"""The window's keys (listed in the Help overlay): playback, labelling, and the pilot's live keys."""

from __future__ import annotations

from PySide6 import QtCore, QtGui


def install(w) -> dict:
    from . import live as lv
    keys = {}

    def sc(key, fn):
        s = QtGui.QShortcut(QtGui.QKeySequence(key), w)
        s.setContext(QtCore.Qt.WindowShortcut)
        s.activated.connect(fn)
        keys[key] = s
        return s
    sc("Space", w.timeline.toggle_play)
    sc("Right", lambda: w.timeline.step(1))
    sc("Left", lambda: w.timeline.step(-1))
    sc("Shift+Right", lambda: w.timeline.step(10))
    sc("Shift+Left", lambda: w.timeline.step(-10))
    sc("Home", lambda: w.session and setattr(w.session, "current_index", 0))
    sc("End", w.live.go_live)                     # the last ping; during a dive, back to following the live head
    sc("?", w.help.toggle)
    sc("Tab", lambda: w.segment_panel.select_next(1))
    sc("Shift+Tab", lambda: w.segment_panel.select_next(-1))
    sc("Return", w.enter_pressed)
    sc("Enter", w.enter_pressed)
    sc("Escape", lambda: lv.toggle_measure(w) if w.measure.active else w.escape_pressed())
    sc("G", w.annotator.back_to_frame)
    sc("M", lambda: lv.drop_mark(w))
    sc("D", lambda: lv.toggle_measure(w))
    sc("Backspace", w.drawing.undo_point)      # the outline being drawn (Edit > Draw a segment)
    for k in range(1, 10):
        sc(str(k), lambda k=k: w.number_key.emit(k))
    return keys
