"""The on-disk session: one SQLite file (WAL) holding frames, navigation and all operator work.

Every operator action is committed in its own transaction the moment it is made, so a killed
process loses at most the action in flight. The schema carries a version; older files are
migrated forward on open, newer ones are refused with a clear message.
"""

from __future__ import annotations

import json
import os
import sqlite3
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from ..errors import UserError
from .sqlite_file import Checkpointer, file_key, held_open_here, hold

APP_ID = "sonardesk-session"
SCHEMA_VERSION = 7
SQLITE_MAGIC = b"SQLite format 3\x00"


class SessionError(UserError):
    """A session file that cannot be used; str() is one line naming the file and the problem, `details`
    the full account (SQLite's integrity report), and `damaged` says a salvage may recover part of it."""

    def __init__(self, path: str | os.PathLike, problem: str, details: str = "", damaged: bool = False):
        self.path = str(path)
        self.problem = problem
        self.details = details
        self.damaged = damaged
        super().__init__(f"{self.path}: {problem}")


_V1 = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE geometries (id INTEGER PRIMARY KEY, bearings BLOB NOT NULL, ranges BLOB NOT NULL);
CREATE TABLE sources (id INTEGER PRIMARY KEY, kind TEXT NOT NULL, uri TEXT NOT NULL, meta TEXT NOT NULL DEFAULT '{}');
CREATE TABLE frames (
    idx INTEGER PRIMARY KEY, t_ns INTEGER NOT NULL, geom_id INTEGER NOT NULL REFERENCES geometries(id),
    dtype TEXT NOT NULL, n_bins INTEGER NOT NULL, n_beams INTEGER NOT NULL,
    codec TEXT NOT NULL, data BLOB, source_id INTEGER REFERENCES sources(id), ref TEXT);
CREATE INDEX frames_t ON frames(t_ns);
CREATE TABLE nav (t_ns INTEGER PRIMARY KEY, x REAL, y REAL, z REAL, roll REAL, pitch REAL, yaw REAL, cov BLOB);
CREATE TABLE classes (id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, color TEXT NOT NULL, ord INTEGER NOT NULL);
CREATE TABLE frame_labels (frame_idx INTEGER PRIMARY KEY, informative INTEGER NOT NULL, source TEXT NOT NULL, t_made INTEGER NOT NULL);
CREATE TABLE segments (
    id INTEGER PRIMARY KEY, frame_idx INTEGER NOT NULL, run_id INTEGER NOT NULL, bbox TEXT NOT NULL,
    n_px INTEGER NOT NULL, mask BLOB NOT NULL, features TEXT NOT NULL);
CREATE INDEX segments_frame ON segments(frame_idx);
CREATE TABLE segment_labels (segment_id INTEGER PRIMARY KEY REFERENCES segments(id), class_id INTEGER NOT NULL,
    source TEXT NOT NULL, confidence REAL, t_made INTEGER NOT NULL);
CREATE TABLE scores (frame_idx INTEGER NOT NULL, model TEXT NOT NULL, n_info REAL NOT NULL, PRIMARY KEY (frame_idx, model));
CREATE TABLE proposals (id INTEGER PRIMARY KEY, frame_idx INTEGER NOT NULL, t_proposed INTEGER NOT NULL,
    score REAL, policy TEXT NOT NULL, status TEXT NOT NULL);
CREATE TABLE features (id INTEGER PRIMARY KEY, frame_idx INTEGER NOT NULL, feature_id INTEGER, r REAL NOT NULL,
    theta REAL NOT NULL, t_made INTEGER NOT NULL);
CREATE INDEX features_frame ON features(frame_idx);
CREATE TABLE models (id INTEGER PRIMARY KEY, kind TEXT NOT NULL, name TEXT NOT NULL, created INTEGER NOT NULL,
    params TEXT NOT NULL, data_hash TEXT, blob BLOB);
CREATE TABLE reconstructions (id INTEGER PRIMARY KEY, created INTEGER NOT NULL, params TEXT NOT NULL, result TEXT NOT NULL);
CREATE TABLE cad_models (id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, mesh BLOB NOT NULL, meta TEXT NOT NULL DEFAULT '{}');
CREATE TABLE cad_fits (id INTEGER PRIMARY KEY, cad_id INTEGER NOT NULL, pose TEXT NOT NULL, score REAL, meta TEXT NOT NULL DEFAULT '{}');
CREATE TABLE gt_frames (frame_idx INTEGER PRIMARY KEY, pose TEXT NOT NULL, informative INTEGER, features TEXT NOT NULL,
    objects TEXT NOT NULL, mask BLOB);
CREATE TABLE gt_scene (key TEXT PRIMARY KEY, value BLOB NOT NULL);
"""

# v2: an event log of operator actions, and the time an operator took per annotated frame.
_V2 = """
CREATE TABLE events (id INTEGER PRIMARY KEY, t_ns INTEGER NOT NULL, kind TEXT NOT NULL, payload TEXT NOT NULL);
ALTER TABLE features ADD COLUMN annotate_ms REAL;
"""

# v3: the insonification pattern (per sonar geometry) and per-frame navigation truth separated from nav.
_V3 = """
CREATE TABLE insonification (geom_id INTEGER PRIMARY KEY, n_frames INTEGER NOT NULL, dtype TEXT NOT NULL,
    shape TEXT NOT NULL, data BLOB NOT NULL);
CREATE TABLE nav_truth (t_ns INTEGER PRIMARY KEY, x REAL, y REAL, z REAL, roll REAL, pitch REAL, yaw REAL);
"""

# v4: provenance as closed types. Label sources are an Enum the file enforces (triggers); the spellings
# of v3 ('operator-confirmed', 'suggested-accepted') are mapped, anything else becomes 'propagated'
# (kept, shown, never training data). Scores are keyed by the weights that made them (score_models).
# Classes carry static/dynamic with them instead of in name lists in the code.
def _v4() -> str:
    from .provenance import LabelSource, sql_list
    known = sql_list(LabelSource)
    checks = "".join(f"""
CREATE TRIGGER {t}_source_{op.lower()} BEFORE {op} ON {t} WHEN NEW.source NOT IN ({known})
BEGIN SELECT RAISE(ABORT, 'unknown label source'); END;""" for t in ("segment_labels", "frame_labels")
                     for op in ("INSERT", "UPDATE"))
    return f"""
UPDATE segment_labels SET source='propagation-confirmed' WHERE source='operator-confirmed';
UPDATE segment_labels SET source='suggestion-accepted' WHERE source='suggested-accepted';
UPDATE segment_labels SET source='propagated' WHERE source NOT IN ({known});
UPDATE frame_labels SET source='operator' WHERE source NOT IN ({known});
{checks}
CREATE TABLE score_models (key TEXT PRIMARY KEY, name TEXT NOT NULL, sha256 TEXT NOT NULL, origin TEXT NOT NULL,
    created INTEGER NOT NULL);
INSERT INTO score_models SELECT DISTINCT model, model, '', '', 0 FROM scores;
ALTER TABLE classes ADD COLUMN dynamic INTEGER NOT NULL DEFAULT 0;
UPDATE classes SET dynamic=1 WHERE name IN ('fish', 'swimmer', 'boat hull', 'diver');
"""


# v5: field maps (the semantic-landmarks paper). One row per run: its parameters, its result (swaths, shifts,
# detections, fits, the world model's graph and sizes) and the arrays the 3D pane redraws from (npz). The
# catalogue models a run used are kept (by name, with their mesh and hash) and each fit names its run.
_V5 = """
CREATE TABLE map_runs (id INTEGER PRIMARY KEY, created INTEGER NOT NULL, params TEXT NOT NULL, result TEXT NOT NULL,
    arrays BLOB NOT NULL);
ALTER TABLE cad_fits ADD COLUMN run_id INTEGER REFERENCES map_runs(id);
ALTER TABLE cad_models ADD COLUMN sha256 TEXT NOT NULL DEFAULT '';
"""

# v6: the pilot's target marks (a name, a note, where on which ping, and the world position from nav and
# mounting at the time it was dropped).
_V6 = """
CREATE TABLE marks (id INTEGER PRIMARY KEY, frame_idx INTEGER NOT NULL, r REAL NOT NULL, theta REAL NOT NULL,
    x REAL, y REAL, z REAL, name TEXT NOT NULL, note TEXT NOT NULL DEFAULT '', t_made INTEGER NOT NULL);
"""


# v7: a segment's origin (provenance.SegmentOrigin): the segmenter's, or an outline the operator drew on the
# view (an object the segmenter missed), which re-segmenting the frame keeps. The file refuses other values.
def _v7() -> str:
    from .provenance import SegmentOrigin
    known = ",".join(f"'{o.value}'" for o in SegmentOrigin)
    checks = "".join(f"""
CREATE TRIGGER segments_origin_{op.lower()} BEFORE {op} ON segments WHEN NEW.origin NOT IN ({known})
BEGIN SELECT RAISE(ABORT, 'unknown segment origin'); END;""" for op in ("INSERT", "UPDATE"))
    return f"""
ALTER TABLE segments ADD COLUMN origin TEXT NOT NULL DEFAULT '{SegmentOrigin.SEGMENTER.value}';
{checks}
"""


MIGRATIONS: dict[int, object] = {1: _V1, 2: _V2, 3: _V3, 4: _v4, 5: _V5, 6: _V6, 7: _v7}


def _apply(conn: sqlite3.Connection, script) -> None:
    script = script() if callable(script) else script
    buf = ""
    for line in script.splitlines(keepends=True):      # statements end with ';' (triggers hold inner ones)
        buf += line
        if buf.strip() and sqlite3.complete_statement(buf):
            conn.execute(buf)
            buf = ""


def backup_path(path: Path, version: int) -> Path:
    """Where the copy taken before migrating a schema-`version` file goes."""
    return path.with_name(f"{path.name}.schema{version}.bak")


def now_ns() -> int:
    return time.time_ns()


def _check_header(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            head = f.read(100)
    except OSError as e:
        raise SessionError(path, f"cannot read file ({e.strerror})") from None
    if len(head) == 0:
        raise SessionError(path, "file is empty, not a SonarDesk session")
    if not head.startswith(SQLITE_MAGIC):
        raise SessionError(path, "not a SonarDesk session (not an SQLite database)")
    if len(head) < 100:
        raise SessionError(path, "file is truncated (shorter than an SQLite header)")
    page = int.from_bytes(head[16:18], "big")
    page = 65536 if page == 1 else page
    n_pages = int.from_bytes(head[28:32], "big")
    size = path.stat().st_size
    wal = Path(str(path) + "-wal")
    if n_pages and size < page * n_pages and not (wal.exists() and wal.stat().st_size > 0):
        raise SessionError(path, f"file is truncated ({size} bytes of {page * n_pages})")


class SessionStore:
    """Owns the SQLite connection of one session file."""

    def __init__(self, path: str | os.PathLike, conn: sqlite3.Connection):
        self.path = Path(path)
        self.conn = conn
        self.lock = threading.RLock()
        self._local = threading.local()
        self._readers: list[sqlite3.Connection] = []
        self._writers: list[sqlite3.Connection] = []
        self._checkpointer: Checkpointer | None = None
        self._key = file_key(self.path)
        hold(self._key, +1)

    # --- opening --------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | os.PathLike, name: str | None = None, version: int = SCHEMA_VERSION) -> "SessionStore":
        """A new, empty session at path (which must not exist). version < current is for tests of migration."""
        path = Path(path)
        if path.exists():
            raise SessionError(path, "already exists")
        path.parent.mkdir(parents=True, exist_ok=True)
        conn = cls._connect(path)
        store = cls(path, conn)
        with store.transaction():
            for v in range(1, version + 1):
                _apply(conn, MIGRATIONS[v])
            conn.executemany("INSERT INTO meta(key, value) VALUES (?, ?)", [
                ("app", APP_ID), ("schema_version", str(version)), ("created_ns", str(now_ns())),
                ("name", name or path.stem),
            ])
        return store

    @classmethod
    def open(cls, path: str | os.PathLike, migrate: bool = True, check: bool = True) -> "SessionStore":
        """check=False skips the integrity scan (a helper process reading a file the window just opened)."""
        path = Path(path)
        if not path.exists():
            raise SessionError(path, "no such file")
        if path.is_dir():
            raise SessionError(path, "is a folder, not a session file")
        if not held_open_here(path):
            _check_header(path)
        try:
            conn = cls._connect(path)
            report = [r[0] for r in conn.execute("PRAGMA quick_check(1000)")] if check else ["ok"]
            if report != ["ok"]:
                conn.close()
                lines = [ln for r in report for ln in str(r).splitlines()]
                raise SessionError(path, f"session file is damaged ({len(lines)} problem(s) found by SQLite's check; "
                                         f"File > Salvage can recover what is readable)", "\n".join(lines), damaged=True)
            tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            if "meta" not in tables:
                conn.close()
                raise SessionError(path, "not a SonarDesk session (an SQLite file without a session table)")
            meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.DatabaseError as e:
            damaged = "malformed" in str(e) or "corrupt" in str(e)
            raise SessionError(path, f"not a readable session ({str(e).splitlines()[0]})"
                               + ("; File > Salvage can recover what is readable" if damaged else ""),
                               str(e), damaged=damaged) from None
        if meta.get("app") != APP_ID:
            conn.close()
            raise SessionError(path, "not a SonarDesk session (an SQLite file of another program)")
        try:
            version = int(meta.get("schema_version", "0"))
        except ValueError:
            conn.close()
            raise SessionError(path, "session has an unreadable schema version") from None
        if version > SCHEMA_VERSION:
            conn.close()
            raise SessionError(path, f"written by a newer SonarDesk (schema {version}; this version reads up to {SCHEMA_VERSION})")
        store = cls(path, conn)
        if version < SCHEMA_VERSION and migrate:
            store.backup_to(backup_path(path, version))       # a migration must never cost the only copy
            store._migrate(version)
        return store

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        conn = sqlite3.connect(str(path), isolation_level=None, check_same_thread=False, timeout=10.0)
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=NORMAL")
        conn.execute("PRAGMA foreign_keys=ON")
        return conn

    def _migrate(self, from_version: int) -> None:
        with self.transaction() as c:
            for v in range(from_version + 1, SCHEMA_VERSION + 1):
                _apply(c, MIGRATIONS[v])
            self.conn.execute("UPDATE meta SET value=? WHERE key='schema_version'", (str(SCHEMA_VERSION),))
            self.conn.execute("INSERT OR REPLACE INTO meta(key, value) VALUES ('migrated_from', ?)", (str(from_version),))

    def own_writer(self, checkpoint_every_s: float | None = 1.0) -> None:
        """Give the calling thread a connection of its own for its transactions (the live recorder's).

        One connection runs one statement at a time: while the recorder inserted a 1.5 MB ping through
        the shared connection, every read of the GUI thread (a meta value, a class list) waited for it.
        With its own connection only writes still take turns (`lock`); reads never wait (WAL).

        checkpoint_every_s: copy the WAL into the file from a thread of its own, not on a commit. SQLite
        checkpoints on the commit that takes the WAL past 1,000 pages, every third Gemini ping, and a
        checkpoint syncs the file: that stalled the recorder's commit, or the GUI thread's when its
        commit came first (sqlite.org/wal.html, "Application-initiated checkpoints")."""
        if getattr(self._local, "writer", None) is not None:
            return
        c = self._connect(self.path)
        self._local.writer = c
        with self.lock:
            self._writers.append(c)
            if checkpoint_every_s and self._checkpointer is None:
                self._checkpointer = Checkpointer(self._connect(self.path), checkpoint_every_s, self.lock)
                for conn in (self.conn, c):
                    conn.execute("PRAGMA wal_autocheckpoint=0")

    def release_writer(self) -> None:
        """Close the calling thread's own connection (its commits are already in the WAL)."""
        c = getattr(self._local, "writer", None)
        if c is None:
            return
        self._local.writer = None
        with self.lock:
            if c in self._writers:
                self._writers.remove(c)
            if not self._writers and self._checkpointer is not None:
                self._checkpointer.stop()
                self._checkpointer = None
                self.conn.execute("PRAGMA wal_autocheckpoint=1000")
        c.close()

    def close(self) -> None:
        """Close with a full checkpoint: the `.sonardesk` file alone then holds everything (a copy of it
        made after close is complete, with no `-wal` beside it to forget)."""
        if self._checkpointer is not None:
            self._checkpointer.stop()
            self._checkpointer = None
        for c in self._readers + self._writers:
            try:
                c.close()
            except sqlite3.Error:
                pass
        self._readers.clear()
        self._writers.clear()
        try:
            busy = self.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchone()[0]
            if busy:        # another process still reads: the WAL stays, SQLite replays it on next open
                import logging
                logging.getLogger(__name__).warning("%s: checkpoint incomplete (another reader is open)", self.path)
        except sqlite3.Error:
            pass
        self.conn.close()
        hold(self._key, -1)
        self._key = None

    def backup_to(self, dest: str | os.PathLike) -> Path:
        """A complete, consistent copy of the session with SQLite's online backup API: safe while this
        or another process writes (the copy is one snapshot). Written beside dest, then renamed."""
        dest = Path(dest)
        tmp = dest.with_name(dest.name + ".partial")
        for p in (tmp, Path(str(tmp) + "-wal"), Path(str(tmp) + "-shm")):
            p.unlink(missing_ok=True)
        out = sqlite3.connect(str(tmp))
        try:
            with self.lock:
                self.conn.backup(out)
            out.execute("PRAGMA journal_mode=DELETE")     # the copy is one self-contained file
        finally:
            out.close()
        os.replace(tmp, dest)
        return dest

    # --- helpers --------------------------------------------------------------------
    @contextmanager
    def transaction(self, durable: bool = False) -> Iterator[sqlite3.Connection]:
        """One committed unit of work (an operator action, a batch of frames); nests as one.

        durable=True (operator commands) commits with synchronous=FULL: the action survives a power
        cut, not only a crash. Frames and results keep NORMAL, which a crash cannot corrupt either."""
        conn = getattr(self._local, "writer", None) or self.conn
        with self.lock:
            depth = getattr(self._local, "depth", 0)
            if depth:
                self._local.depth = depth + 1
                try:
                    yield conn
                finally:
                    self._local.depth = depth
                return
            if durable:
                conn.execute("PRAGMA synchronous=FULL")
            conn.execute("BEGIN IMMEDIATE")
            self._local.depth = 1
            try:
                yield conn
            except BaseException:
                try:
                    conn.execute("ROLLBACK")
                except sqlite3.Error:     # SQLite may have rolled back already: the first error is the real one
                    pass
                raise
            else:
                conn.execute("COMMIT")
            finally:
                self._local.depth = 0
                if durable:
                    conn.execute("PRAGMA synchronous=NORMAL")

    def reader(self) -> sqlite3.Connection:
        """A read-only connection for the calling thread (WAL lets it read while others write)."""
        if threading.current_thread() is threading.main_thread():
            return self.conn
        c = getattr(self._local, "reader", None)
        if c is None:
            c = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, isolation_level=None, check_same_thread=False)
            self._local.reader = c
            self._readers.append(c)
        return c

    @property
    def schema_version(self) -> int:
        return int(self.get_meta("schema_version", "0"))

    def get_meta(self, key: str, default: str | None = None) -> str | None:
        row = self.conn.execute("SELECT value FROM meta WHERE key=?", (key,)).fetchone()
        return row[0] if row else default

    def set_meta(self, key: str, value: str) -> None:
        with self.transaction() as c:
            c.execute("INSERT OR REPLACE INTO meta(key, value) VALUES (?, ?)", (key, value))

    def get_json(self, key: str, default=None):
        v = self.get_meta(key)
        return default if v is None else json.loads(v)

    def set_json(self, key: str, value) -> None:
        self.set_meta(key, json.dumps(value))

    def log_event(self, kind: str, payload: dict) -> None:
        """Append to the event log (joins the caller's transaction if one is open)."""
        with self.transaction() as c:
            c.execute("INSERT INTO events(t_ns, kind, payload) VALUES (?, ?, ?)", (now_ns(), kind, json.dumps(payload)))

    def count(self, table: str, where: str = "", args: tuple = ()) -> int:
        return int(self.conn.execute(f"SELECT COUNT(*) FROM {table} {where}", args).fetchone()[0])
