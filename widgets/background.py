"""One call off the GUI thread, its result delivered back on the GUI thread (for quick one-off work
that must not freeze the window: re-fitting a stored classifier, reading a pattern)."""

from __future__ import annotations

import threading
from typing import Callable

from PySide6 import QtCore


class BackgroundCall(QtCore.QObject):
    """call(fn, on_done): fn() runs on a thread; on_done(result or the exception) runs on the GUI thread.
    A newer call supersedes an older one still running: only the newest result is delivered."""

    _done = QtCore.Signal(int, object)

    def __init__(self, parent=None):
        super().__init__(parent)
        self._gen = 0
        self._on_done: Callable | None = None
        self._done.connect(self._deliver)

    def call(self, fn: Callable, on_done: Callable) -> None:
        self._gen += 1
        gen, self._on_done = self._gen, on_done

        def run():
            try:
                r = fn()
            except Exception as e:          # noqa: BLE001  (handed to on_done, which decides)
                r = e
            self._done.emit(gen, r)
        threading.Thread(target=run, name="background-call", daemon=True).start()

    def cancel(self) -> None:
        self._gen += 1

    def _deliver(self, gen: int, result) -> None:
        if gen == self._gen and self._on_done is not None:
            self._on_done(result)
