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
