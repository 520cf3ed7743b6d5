"""Writing small real ROS 1 / ROS 2 bags with rosbags' own writers, for the importer tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2

from sonardesk.core.io.ros_types import DTYPE_CODES, PSI, typestore

T0 = 1_700_000_000_123_456_789


def header(ts, t_ns, frame="sonar"):
    H = ts.types["std_msgs/msg/Header"]
    stamp = ts.types["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
    fields = [f[0] for f in ts.fielddefs["std_msgs/msg/Header"][1]]
    return H(seq=0, stamp=stamp, frame_id=frame) if "seq" in fields else H(stamp=stamp, frame_id=frame)


def psi_msg(ts, t_ns, intensity, bearings, ranges, *, beam_count=None, dtype=None, big=False, tx=0.35):
    T = ts.types
    dtype = dtype or intensity.dtype.name
    dirs = [T["geometry_msgs/msg/Vector3"](x=0.0, y=float(np.sin(b)), z=float(np.cos(b))) for b in bearings]
    a = intensity.astype(intensity.dtype.newbyteorder(">" if big else "<"))
    data = np.ascontiguousarray(a).view(np.uint8).ravel()
    img = T["marine_acoustic_msgs/msg/SonarImageData"](is_bigendian=big, dtype=DTYPE_CODES[dtype],
                                                       beam_count=len(bearings) if beam_count is None else beam_count,
                                                       data=data)
    ping = T["marine_acoustic_msgs/msg/PingInfo"](frequency=900e3, sound_speed=1490.0,
                                                  tx_beamwidths=np.full(len(bearings), tx, np.float32),
                                                  rx_beamwidths=np.zeros(len(bearings), np.float32))
    return T[PSI](header=header(ts, t_ns), ping_info=ping, beam_directions=dirs,
                  ranges=np.asarray(ranges, np.float32), image=img)


def odom_msg(ts, t_ns, enu_xyz, yaw_enu=0.0):
    T = ts.types
    q = [0.0, 0.0, np.sin(yaw_enu / 2), np.cos(yaw_enu / 2)]
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=enu_xyz[0], y=enu_xyz[1], z=enu_xyz[2]),
                                       orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
    cov = np.eye(6).ravel() * 0.01
    pwc = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov)
    tw = T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0), angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
        covariance=np.zeros(36))
    return T["nav_msgs/msg/Odometry"](header=header(ts, t_ns, "odom"), child_frame_id="base_link", pose=pwc, twist=tw)


class BagWriter:
    """One writer interface over ROS 1 and ROS 2 (sqlite3 / mcap)."""

    def __init__(self, path: Path, ros2: bool = True, storage: str = "sqlite3"):
        self.ros2 = ros2
        self.ts = typestore(ros2)
        if ros2:
            self.w = Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
        else:
            self.w = Writer1(path)
        self.conns = {}

    def __enter__(self):
        self.w.open()
        return self

    def __exit__(self, *exc):
        self.w.close()

    def write(self, topic: str, msgtype: str, t_ns: int, msg) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.w.add_connection(topic, msgtype, typestore=self.ts)
        raw = self.ts.serialize_cdr(msg, msgtype) if self.ros2 else self.ts.serialize_ros1(msg, msgtype)
        self.w.write(self.conns[topic], t_ns, raw)


def nonuniform_bearings(n: int, half: float = np.radians(65)) -> np.ndarray:
    u = np.linspace(-1, 1, n)
    return half * np.sign(u) * np.abs(u) ** 1.2


def sonar_frames(n: int, n_bins: int = 60, n_beams: int = 24, dtype=np.uint16, seed: int = 0):
    rng = np.random.default_rng(seed)
    hi = 60000 if dtype == np.uint16 else 250
    return [rng.integers(0, hi, (n_bins, n_beams)).astype(dtype) for _ in range(n)]


def write_psi_bag(path: Path, n: int = 5, ros2: bool = True, storage: str = "sqlite3", nav: bool = True,
                  n_bins: int = 60, n_beams: int = 24, dtype=np.uint16, reverse_beams: bool = True):
    frames = sonar_frames(n, n_bins, n_beams, dtype)
    bearings = nonuniform_bearings(n_beams)
    ranges = 0.5 + 0.05 * np.arange(n_bins)
    with BagWriter(path, ros2, storage) as bw:
        for i, a in enumerate(frames):
            t = T0 + i * 100_000_000
            b, img = (bearings[::-1], a[:, ::-1]) if reverse_beams else (bearings, a)   # port-first order in the message
            bw.write("/sonar/image", PSI, t, psi_msg(bw.ts, t, img, b, ranges))
        if nav:
            for k in range(2 * n + 2):
                t = T0 - 50_000_000 + k * 50_000_000
                bw.write("/nav/odom", "nav_msgs/msg/Odometry", t, odom_msg(bw.ts, t, (1.0 + 0.1 * k, 2.0, -3.0), 0.0))
    return frames, bearings, ranges.astype(np.float32)
