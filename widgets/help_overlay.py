"""A translucent overlay listing the keyboard shortcuts (F1 or ? toggles it)."""

from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets

SHORTCUTS = [
    ("Space", "play / pause"), ("← / →", "previous / next frame"), ("Shift+← / →", "10 frames back / forward"),
    ("Home / End", "first / last frame (End: back to the live head)"), ("Ctrl+Z", "undo"), ("Ctrl+Shift+Z", "redo"), ("1 … 9", "assign class (labelling)"),
    ("Tab", "next segment"), ("Enter", "accept"), ("Esc", "skip frame / close this help"), ("P", "polar / fan view"),
    ("L", "log / linear intensity"), ("G", "back to the frame being annotated"), ("Ctrl+O", "open session"),
    ("Ctrl+I", "import a log"), ("Ctrl+Shift+S", "save a copy"), ("Ctrl+1 / 2 / 3", "Pilot / Labelling / Review layout"),
    ("Ctrl+L", "connect to a vehicle (live dive)"), ("M", "drop a target mark at the cursor"),
    ("D", "measure on / off (Esc ends)"), ("O", "draw a segment round a missed object (Enter stores it)"),
    ("Shift+O", "redraw the selected segment round its object"),
    ("K", "split the selected segment along a line of two clicks across it, or along a drag"),
    ("J", "join the selected segment and the next one clicked (pieces of one object)"),
    ("B", "brush the selected segment: a click paints a dab onto it, a drag a stroke, with Shift erases; [ ] size"),
    ("Backspace", "take back the outline's last point"), ("Delete", "delete the selected drawn segment"), ("Ctrl+Shift+P", "snapshot to PNG"), ("F1 or ?", "this help"),
]


class HelpOverlay(QtWidgets.QWidget):
    def __init__(self, parent: QtWidgets.QWidget):
        super().__init__(parent)
        self.setAttribute(QtCore.Qt.WA_TransparentForMouseEvents, False)
        self.hide()

    def toggle(self) -> None:
        if self.isVisible():
            self.hide()
        else:
            self.setGeometry(self.parentWidget().rect())
            self.raise_()
            self.show()
            self.setFocus()

    def keyPressEvent(self, ev) -> None:
        self.hide()

    def mousePressEvent(self, ev) -> None:
        self.hide()

    def paintEvent(self, ev) -> None:
        p = QtGui.QPainter(self)
        p.fillRect(self.rect(), QtGui.QColor(0, 0, 0, 190))
        p.setPen(QtGui.QColor(235, 235, 235))
        f = p.font()
        f.setPointSize(f.pointSize() + 3)
        p.setFont(f)
        y = max(60, self.height() // 2 - 14 * len(SHORTCUTS))
        x = self.width() // 2 - 220
        p.drawText(x, y - 30, "Keyboard shortcuts")
        for key, what in SHORTCUTS:
            p.drawText(x, y, key)
            p.drawText(x + 180, y, what)
            y += 28
