"""Long work off the GUI thread: a worker thread with progress and cancel, and a dialog that shows it.

Three endings, told apart: succeeded (the result), cancelled (a one-line account of what was kept),
failed (a one-line message; for a bug also its traceback, for the error dialog's Details)."""

from __future__ import annotations

import threading
import traceback
from typing import Callable

from PySide6 import QtCore, QtWidgets

from sonardesk.core.errors import Cancelled, user_message


class Worker(QtCore.QThread):
    """Runs fn(progress) where progress(done, total) returns False once the user cancelled."""

    progressed = QtCore.Signal(int, int)
    succeeded = QtCore.Signal(object)
    cancelled = QtCore.Signal(str)
    failed = QtCore.Signal(object)           # the exception (its str() is the one line; SessionError has details)
    crashed = QtCore.Signal(str, str)        # a bug: (one line, traceback)

    def __init__(self, fn: Callable, parent=None):
        super().__init__(parent)
        self.fn = fn
        self.cancel_event = threading.Event()
        self.result = None
        self.error: str | None = None
        self.details: str | None = None
        self.was_cancelled = False

    def progress(self, done: int, total: int) -> bool:
        self.progressed.emit(int(done), int(total))
        return not self.cancel_event.is_set()

    def cancel(self) -> None:
        self.cancel_event.set()

    def run(self) -> None:
        try:
            self.result = self.fn(self.progress)
        except Cancelled as e:
            self.was_cancelled = True
            self.cancelled.emit(str(e))
        except Exception as e:  # noqa: BLE001  (reported in the window; bugs with their traceback)
            msg = user_message(e)
            if msg is None:
                self.details = traceback.format_exc()
                msg = f"{type(e).__name__}: {e}"
                self.error = msg
                self.crashed.emit(msg, self.details)
            else:
                self.error = msg
                self.failed.emit(e)
        else:
            if self.cancel_event.is_set() and self.result is None:
                self.was_cancelled = True
                self.cancelled.emit("cancelled")
            else:
                self.succeeded.emit(self.result)


def run_with_progress(parent: QtWidgets.QWidget, title: str, fn: Callable, on_done: Callable | None = None,
                      on_error: Callable | None = None, on_cancel: Callable | None = None,
                      on_crash: Callable | None = None, on_finished: Callable | None = None) -> Worker:
    """Start fn in a worker with a modal-less progress dialog that has a Cancel button.

    Every connection is made before the thread starts: a job that ends at once (a refused copy, a
    missing file) would otherwise finish before its on_finished was connected, and never report."""
    dlg = QtWidgets.QProgressDialog(title, "Cancel", 0, 0, parent)
    dlg.setWindowTitle("SonarDesk")
    dlg.setMinimumDuration(300)
    dlg.setWindowModality(QtCore.Qt.WindowModal)
    w = Worker(fn, parent)

    def _progress(done, total):
        dlg.setMaximum(total)
        dlg.setValue(done)

    w.progressed.connect(_progress)
    dlg.canceled.connect(w.cancel)
    w.finished.connect(dlg.close)
    w.finished.connect(dlg.deleteLater)
    if on_done is not None:
        w.succeeded.connect(on_done)
    if on_error is not None:
        w.failed.connect(on_error)
    if on_cancel is not None:
        w.cancelled.connect(on_cancel)
    if on_crash is not None:
        w.crashed.connect(on_crash)
    elif on_error is not None:
        w.crashed.connect(lambda msg, _details: on_error(msg))
    if on_finished is not None:
        w.finished.connect(on_finished)
    w.start()
    return w
