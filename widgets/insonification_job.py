"""Estimating a sonar geometry's insonification pattern off the GUI thread (it reads ~48 full frames).

The estimate runs on a plain thread with its own connection to the file (never the window's: closing
the window's session must not pull a connection from under a running thread); the result is stored
from the GUI thread (one quick write) and `ready` fires there, so views never wait on it."""

from __future__ import annotations

import threading

import numpy as np
from PySide6 import QtCore

from sonardesk.core.segments.enhance import InsonificationPattern
from sonardesk.core.session import Session


class PatternJob(QtCore.QObject):
    ready = QtCore.Signal(int)            # geometry id, on the GUI thread
    _done = QtCore.Signal(object, int, object)

    def __init__(self, parent=None, max_frames: int = 48):
        super().__init__(parent)
        self.max_frames = max_frames
        self._running: set[int] = set()
        self._generation = 0
        self._done.connect(self._store)

    def start(self, session, idx: int) -> None:
        gid = session.frames.geometry_id(idx)
        if gid in self._running:
            return
        self._running.add(gid)
        gen = self._generation
        n, path = len(session), str(session.path)
        picks = np.linspace(0, n - 1, min(n, self.max_frames * 2)).astype(int)

        def work():
            try:
                with Session.open(path, check=False) as own:
                    same = [int(i) for i in picks if own.frames.geometry_id(int(i)) == gid][: self.max_frames]
                    p = InsonificationPattern.estimate((own.frames[i] for i in same), self.max_frames)
            except Exception as e:                    # reported on the GUI thread, never lost in a thread
                p = e
            self._done.emit((gen, session, p), gid, None)

        threading.Thread(target=work, name="insonification", daemon=True).start()

    def cancel(self) -> None:
        """A new session: results of jobs for the old one are dropped."""
        self._generation += 1
        self._running.clear()

    def _store(self, payload, gid: int, _) -> None:
        gen, session, p = payload
        if gen != self._generation:
            return
        self._running.discard(gid)
        if isinstance(p, Exception):
            raise p
        p.save(session, gid)
        self.ready.emit(gid)
