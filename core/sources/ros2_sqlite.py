"""Frames referenced in place in a ROS 2 bag's sqlite3 storage (`*.db3`): iterate a topic's messages
with their row ids (the reference), and read one message back by id.

This reads the bag's own database (rosbag2's schema: topics, messages), never the session's; the
architecture test allows SQL here for that reason alone.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np

from ..sonar.frame import FrameError, SonarSpec
from . import register_source_kind

KIND = "ros2-sqlite3"


def sqlite_messages(db: Path, topic: str):
    """(row id, receive time ns, CDR bytes) of one topic, in time order."""
    c = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        tid = c.execute("SELECT id FROM topics WHERE name=?", (topic,)).fetchone()[0]
        for rowid, t, data in c.execute("SELECT id, timestamp, data FROM messages WHERE topic_id=? ORDER BY timestamp, id",
                                        (tid,)):
            yield rowid, t, data
    finally:
        c.close()


class GrowingBag:
    """A bag's db3 that a recorder is still writing: rosbag2's sqlite3 storage commits as it records, and
    a read-only SQLite reader sees each commit. `new_messages` returns what was committed since last asked."""

    def __init__(self, db: Path):
        self.db = Path(db)
        self.c = sqlite3.connect(f"file:{self.db}?mode=ro", uri=True, check_same_thread=False)
        self.last_id = 0
        self._topics: dict[int, tuple[str, str]] = {}

    def topics(self) -> dict[int, tuple[str, str]]:
        """topic id -> (name, type), re-read when an unknown id appears (a topic added mid-recording)."""
        try:
            self._topics = {i: (n, t) for i, n, t in self.c.execute("SELECT id, name, type FROM topics")}
        except sqlite3.OperationalError:      # the writer has not created its tables yet
            pass
        return self._topics

    def new_messages(self, limit: int = 200) -> list[tuple[int, str, str, int, bytes]]:
        """(row id, topic, type, receive ns, CDR bytes) committed since the last call, in row order."""
        try:
            rows = self.c.execute("SELECT id, topic_id, timestamp, data FROM messages WHERE id > ? ORDER BY id LIMIT ?",
                                  (self.last_id, limit)).fetchall()
        except sqlite3.OperationalError:
            return []
        if rows and any(r[1] not in self._topics for r in rows):
            self.topics()
        out = []
        for rid, tid, t, data in rows:
            name, typ = self._topics.get(tid, (f"topic {tid}", ""))
            out.append((rid, name, typ, int(t), bytes(data)))
        if rows:
            self.last_id = rows[-1][0]
        return out

    def close(self) -> None:
        self.c.close()


def resolve(uri: str, ref: str, meta: dict) -> np.ndarray:
    """Read one ProjectedSonarImage message from the bag's db3 and decode its image."""
    from ..io.ros_decode import projected_to_frame
    from ..io.ros_types import PSI, typestore
    c = sqlite3.connect(f"file:{uri}?mode=ro", uri=True)
    try:
        row = c.execute("SELECT data FROM messages WHERE id=?", (int(ref),)).fetchone()
    finally:
        c.close()
    if row is None:
        raise FrameError(f"{uri}: referenced message {ref} is missing (was the bag changed?)")
    msg = typestore(True).deserialize_cdr(row[0], PSI)
    return projected_to_frame(msg, f"{uri} message {ref}", SonarSpec()).intensity


register_source_kind(KIND, resolve)
