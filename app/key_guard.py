"""Window-wide single-key shortcuts (Enter accepts, digits label, Space plays, arrows step) must not
steal keys from a focused text field: typing "120" + Enter in Go to must go to frame 120.

Qt sends a ShortcutOverride event to the focus widget before it fires a shortcut; accepting it there
hands the key to the widget instead. This filter does so for text inputs and the keys they edit with."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

_TEXT_KEYS = {QtCore.Qt.Key_Return, QtCore.Qt.Key_Enter, QtCore.Qt.Key_Space, QtCore.Qt.Key_Left, QtCore.Qt.Key_Right,
              QtCore.Qt.Key_Home, QtCore.Qt.Key_End, QtCore.Qt.Key_Backspace, QtCore.Qt.Key_Delete,
              QtCore.Qt.Key_Up, QtCore.Qt.Key_Down, QtCore.Qt.Key_Question}
_TEXT_INPUTS = (QtWidgets.QLineEdit, QtWidgets.QAbstractSpinBox, QtWidgets.QTextEdit, QtWidgets.QPlainTextEdit)


def is_text_input(w) -> bool:
    if isinstance(w, _TEXT_INPUTS):
        return not getattr(w, "isReadOnly", lambda: False)()
    return isinstance(w, QtWidgets.QComboBox) and w.isEditable()


class TextFieldKeyGuard(QtCore.QObject):
    def eventFilter(self, obj, ev) -> bool:
        if ev.type() == QtCore.QEvent.ShortcutOverride and is_text_input(obj):
            mods = ev.modifiers() & ~QtCore.Qt.KeypadModifier & ~QtCore.Qt.ShiftModifier
            if not mods and (ev.key() in _TEXT_KEYS or ev.text().isprintable() and ev.text()):
                ev.accept()             # the field gets the key; the shortcut does not fire
        return False


def install(app: QtWidgets.QApplication) -> TextFieldKeyGuard:
    g = getattr(app, "_sonardesk_key_guard", None)
    if g is None:
        g = TextFieldKeyGuard(app)
        app.installEventFilter(g)
        app._sonardesk_key_guard = g
    return g
