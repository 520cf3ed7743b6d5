"""The class vocabulary in the Segments panel: number, name, colour, moving or static, label count.

Every edit is an undoable session command (rename, colour, static/dynamic, delete with its labels);
the list only shows what the session holds and refreshes on its events."""

from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets

from sonardesk.core.session import DeleteClass, EditClass, Session
from sonardesk.core.session.operator_commands import RenameClass


class ClassEditor(QtWidgets.QListWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        self.session: Session | None = None
        self.setContextMenuPolicy(QtCore.Qt.CustomContextMenu)
        self.customContextMenuRequested.connect(self._menu)
        self.itemDoubleClicked.connect(lambda it: self.rename(it.data(QtCore.Qt.UserRole)))
        self.setToolTip("Right-click a class: rename, colour, moving/static, delete")

    def set_session(self, session: Session | None) -> None:
        self.session = session
        self.refresh()

    def refresh(self) -> None:
        self.clear()
        s = self.session
        if s is None:
            return
        counts = s.label_counts()
        for k, c in enumerate(s.classes()):
            kind = "moving" if c.dynamic else "static"
            it = QtWidgets.QListWidgetItem(f"{k + 1}  {c.name}  ({counts.get(c.id, 0)}, {kind})")
            it.setData(QtCore.Qt.UserRole, c.id)
            pm = QtGui.QPixmap(14, 14)
            pm.fill(QtGui.QColor(c.color))
            it.setIcon(QtGui.QIcon(pm))
            self.addItem(it)

    # --- edits (each one undoable command) ----------------------------------------------------------
    def _class(self, cid: int):
        return next((c for c in self.session.classes() if c.id == cid), None) if self.session else None

    def rename(self, cid: int) -> None:
        c = self._class(cid)
        if c is None:
            return
        name, ok = QtWidgets.QInputDialog.getText(self, "Rename class", "New name", text=c.name)
        if ok and name.strip() and name.strip() != c.name:
            self.session.commands.push(RenameClass(cid, name.strip()))

    def recolour(self, cid: int, color: str | None = None) -> None:
        c = self._class(cid)
        if c is None:
            return
        if color is None:
            q = QtWidgets.QColorDialog.getColor(QtGui.QColor(c.color), self, f"Colour of {c.name}")
            if not q.isValid():
                return
            color = q.name()
        self.session.commands.push(EditClass(cid, color=color))

    def set_dynamic(self, cid: int, dynamic: bool) -> None:
        self.session.commands.push(EditClass(cid, dynamic=dynamic))

    def delete(self, cid: int, confirm: bool = True) -> None:
        c = self._class(cid)
        if c is None:
            return
        n = self.session.label_counts().get(cid, 0)
        if confirm and n and QtWidgets.QMessageBox.question(
                self, "Delete class", f"Delete {c.name!r} and its {n} label(s)? (Ctrl+Z undoes it)") \
                != QtWidgets.QMessageBox.Yes:
            return
        self.session.commands.push(DeleteClass(cid))

    def _menu(self, pos) -> None:
        it = self.itemAt(pos)
        if it is None or self.session is None:
            return
        cid = it.data(QtCore.Qt.UserRole)
        c = self._class(cid)
        m = QtWidgets.QMenu(self)
        m.addAction("Rename…", lambda: self.rename(cid))
        m.addAction("Colour…", lambda: self.recolour(cid))
        a = m.addAction("Moving object (tracked, not merged on the map)")
        a.setCheckable(True)
        a.setChecked(c.dynamic)
        a.toggled.connect(lambda on: self.set_dynamic(cid, on))
        m.addSeparator()
        m.addAction("Delete class and its labels…", lambda: self.delete(cid))
        m.exec(self.mapToGlobal(pos))
