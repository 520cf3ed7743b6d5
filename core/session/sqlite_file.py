"""What SQLite cannot do for a session file by itself: know which files this process holds open (so
nothing closes a raw descriptor of one), and checkpoint the WAL away from the writers' commits."""

from __future__ import annotations

import os
import sqlite3
import threading
import time
from pathlib import Path


# POSIX advisory locks belong to the process: closing *any* descriptor of a file drops every lock this
# process holds on it, SQLite's included (sqlite.org/howtocorrupt.html, 2.2). A worker thread opening
# its own Session on the file the window records into used to read the header with open()/close();
# that dropped the window's locks, the next reader in another process believed itself the last
# connection and deleted the WAL the window still wrote into: its commits became invisible to other
# processes and were lost by a kill -9. So the raw header check runs only on a file this process does
# not hold open through SQLite (a file already open here was checked when it was first opened).
_HELD: dict[tuple[int, int], int] = {}
_HELD_LOCK = threading.Lock()


def file_key(path: Path) -> tuple[int, int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_dev, st.st_ino


def hold(key: tuple[int, int] | None, delta: int) -> None:
    if key is None:
        return
    with _HELD_LOCK:
        n = _HELD.get(key, 0) + delta
        if n > 0:
            _HELD[key] = n
        else:
            _HELD.pop(key, None)


def held_open_here(path: str | os.PathLike) -> bool:
    """Whether this process has the file open through SQLite (then nothing may open() it raw)."""
    key = file_key(Path(path))
    with _HELD_LOCK:
        return key is not None and key in _HELD


class Checkpointer:
    """Checkpoints every `every_s` on a connection and thread of their own, so the file's sync happens
    here and not inside someone's commit.

    In two steps: the bulk of the WAL while writers go on, then, holding the writers' `lock`, what they
    committed meanwhile (a ping or two). The WAL is then wholly in the file when the next writer begins,
    which is when SQLite restarts the WAL from its start; a checkpoint that always trails a 20 Hz writer
    never gets there, and the WAL grew by 30 MB a second. Where the first step took longer than SLOW_S
    (a disk that cannot keep up), the locked step is skipped that round: it would hold the recorder's
    commits, and any other writer's, about as long."""

    SLOW_S = 0.25               # a first step slower than this: the locked step would copy as long, skip it

    def __init__(self, conn: sqlite3.Connection, every_s: float, lock):
        self._stop = threading.Event()
        self._conn = conn
        self._lock = lock
        self.every_s = every_s
        self.done = 0
        self.last: tuple | None = None      # (busy, WAL frames, frames checkpointed) of the last round
        self._t = threading.Thread(target=self._run, name="session-checkpoint", daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.wait(self.every_s):
            try:
                t0 = time.monotonic()
                self.last = tuple(self._conn.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchone())
                if time.monotonic() - t0 <= self.SLOW_S:     # else the disk is slow: the writers must not wait
                    with self._lock:
                        self.last = tuple(self._conn.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchone())
                self.done += 1
            except sqlite3.Error:        # busy or the disk is full: the next round tries again
                pass
        self._conn.close()

    def stop(self) -> None:
        self._stop.set()
        self._t.join(timeout=10)
