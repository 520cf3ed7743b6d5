"""Export a session (or a frame range) to a ROS 2 bag: marine_acoustic_msgs/ProjectedSonarImage plus
geometry_msgs/PoseStamped, readable by rosbags and by ROS tools (definitions embedded)."""

from __future__ import annotations

from ..errors import InputError

import os
import shutil
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from scipy.spatial.transform import Rotation

from ..session.session import Session
from .importer import Progress, tick
from .ros_types import DTYPE_CODES, PSI, typestore
from .ros_decode import _ENU_NED, _FLU_FRD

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


def _time(ts, t_ns: int):
    return ts.types["builtin_interfaces/msg/Time"](sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def export_bag(session: Session, out: str | os.PathLike, storage: str = "sqlite3", frames: str | None = None,
               progress: Progress | None = None) -> dict:
    out = Path(out)
    if out.exists():
        raise FileExistsError(17, "already exists", str(out))
    ts = typestore(True)
    T = ts.types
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
                hdr = T["std_msgs/msg/Header"](stamp=_time(ts, f.t_ns), frame_id="sonar")
                dname = f.intensity.dtype.name
                dirs = [T["geometry_msgs/msg/Vector3"](x=0.0, y=float(np.sin(b)), z=float(np.cos(b))) for b in f.bearings]
                data = np.ascontiguousarray(f.intensity.astype(f.intensity.dtype.newbyteorder("<"))).view(np.uint8).ravel()
                img = T["marine_acoustic_msgs/msg/SonarImageData"](is_bigendian=False, dtype=DTYPE_CODES[dname],
                                                                   beam_count=f.n_beams, data=data)
                ping = T["marine_acoustic_msgs/msg/PingInfo"](
                    frequency=float(spec.frequency_hz), sound_speed=float(spec.sound_speed),
                    tx_beamwidths=np.full(f.n_beams, spec.aperture_v, np.float32),
                    rx_beamwidths=np.full(f.n_beams, spec.fov_h / max(f.n_beams, 1), np.float32))
                msg = T[PSI](header=hdr, ping_info=ping, beam_directions=dirs, ranges=f.ranges.astype(np.float32), image=img)
                w.write(c_img, f.t_ns, ts.serialize_cdr(msg, PSI))
                if c_pose is not None:
                    pose = session.pose_of_frame(i)
                    p = _ENU_NED @ np.array(pose.xyz)
                    R = _ENU_NED @ Rotation.from_euler("ZYX", pose.rpy[::-1]).as_matrix() @ _FLU_FRD
                    q = Rotation.from_matrix(R).as_quat()
                    ps = T["geometry_msgs/msg/PoseStamped"](
                        header=T["std_msgs/msg/Header"](stamp=_time(ts, f.t_ns), frame_id="map"),
                        pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
                                                         orientation=T["geometry_msgs/msg/Quaternion"](
                                                             x=q[0], y=q[1], z=q[2], w=q[3])))
                    w.write(c_pose, f.t_ns, ts.serialize_cdr(ps, "geometry_msgs/msg/PoseStamped"))
                if (k + 1) % 50 == 0 or k + 1 == len(idx):
                    tick(progress, k + 1, len(idx))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    os.replace(tmp, out)
    return {"bag": str(out), "storage": storage, "frames": len(idx), "poses": len(idx) if has_nav else 0,
            "topics": [SONAR_TOPIC] + ([POSE_TOPIC] if has_nav else [])}
