"""Export a session (or a frame range) to a ROS 2 bag: marine_acoustic_msgs/ProjectedSonarImage plus
geometry_msgs/PoseStamped, readable by rosbags and by ROS tools (definitions embedded)."""

from __future__ import annotations

from ..errors import InputError

import os
import shutil
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer

from ..session.session import Session
from .importer import Progress, tick
from .ros_encode import POSE_STAMPED, cdr, pose_stamped, projected_sonar_image
from .ros_types import PSI, typestore

SONAR_TOPIC = "/sonar/image"
POSE_TOPIC = "/nav/pose"


def parse_range(spec: str | None, n: int) -> range:
    """'A:B' (Python slice semantics, either end optional) -> frame indices."""
    if not spec:
        return range(n)
    try:
        a, b = (spec.split(":") + [""])[:2]
        sl = slice(int(a) if a else None, int(b) if b else None)
    except ValueError:
        raise InputError(f"--frames {spec!r}: expected A:B") from None
    r = range(n)[sl]
    if len(r) == 0:
        raise InputError(f"--frames {spec!r}: no frames in 0..{n - 1}")
    return r


def export_bag(session: Session, out: str | os.PathLike, storage: str = "sqlite3", frames: str | None = None,
               progress: Progress | None = None) -> dict:
    out = Path(out)
    if out.exists():
        raise FileExistsError(17, "already exists", str(out))
    ts = typestore(True)
    idx = parse_range(frames, len(session))
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    tmp = out.with_name(out.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    spec = session.spec
    has_nav = len(session.nav) > 0
    try:
        with Writer(tmp, version=9, storage_plugin=plugin) as w:
            c_img = w.add_connection(SONAR_TOPIC, PSI, typestore=ts)
            c_pose = w.add_connection(POSE_TOPIC, "geometry_msgs/msg/PoseStamped", typestore=ts) if has_nav else None
            for k, i in enumerate(idx):
                f = session.frames[i]
                w.write(c_img, f.t_ns, cdr(projected_sonar_image(f, spec), PSI))
                if c_pose is not None:
                    w.write(c_pose, f.t_ns, cdr(pose_stamped(session.pose_of_frame(i), f.t_ns), POSE_STAMPED))
                if (k + 1) % 50 == 0 or k + 1 == len(idx):
                    tick(progress, k + 1, len(idx))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    os.replace(tmp, out)
    return {"bag": str(out), "storage": storage, "frames": len(idx), "poses": len(idx) if has_nav else 0,
            "topics": [SONAR_TOPIC] + ([POSE_TOPIC] if has_nav else [])}
