"""SonarDesk's types as ROS 2 messages: the inverse of ros_decode. The bag exporter and the live
vehicle publish the same bytes, so whatever reads an exported bag reads the live stream too.

Conventions (see ros_decode): ROS beam directions have Z forward, X up, Y starboard; ROS poses are
ENU / FLU, SonarDesk's NED / FRD."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ..sonar.frame import PolarFrame, SonarSpec
from ..sonar.nav import Pose
from .ros_decode import _ENU_NED, _FLU_FRD
from .ros_types import DTYPE_CODES, PSI, typestore

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
ODOMETRY = "nav_msgs/msg/Odometry"


def ros_time(t_ns: int):
    T = typestore(True).types
    return T["builtin_interfaces/msg/Time"](sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def header(t_ns: int, frame_id: str):
    return typestore(True).types["std_msgs/msg/Header"](stamp=ros_time(t_ns), frame_id=frame_id)


def projected_sonar_image(f: PolarFrame, spec: SonarSpec, t_ns: int | None = None, frame_id: str = "sonar"):
    """A marine_acoustic_msgs/ProjectedSonarImage of one ping (intensities in the dtype recorded)."""
    T = typestore(True).types
    dirs = [T["geometry_msgs/msg/Vector3"](x=0.0, y=float(np.sin(b)), z=float(np.cos(b))) for b in f.bearings]
    data = np.ascontiguousarray(f.intensity.astype(f.intensity.dtype.newbyteorder("<"))).view(np.uint8).ravel()
    img = T["marine_acoustic_msgs/msg/SonarImageData"](is_bigendian=False, dtype=DTYPE_CODES[f.intensity.dtype.name],
                                                       beam_count=f.n_beams, data=data)
    ping = T["marine_acoustic_msgs/msg/PingInfo"](
        frequency=float(spec.frequency_hz), sound_speed=float(spec.sound_speed),
        tx_beamwidths=np.full(f.n_beams, spec.aperture_v, np.float32),
        rx_beamwidths=np.full(f.n_beams, spec.fov_h / max(f.n_beams, 1), np.float32))
    return T[PSI](header=header(f.t_ns if t_ns is None else t_ns, frame_id), ping_info=ping, beam_directions=dirs,
                  ranges=f.ranges.astype(np.float32), image=img)


def _ros_pose(pose: Pose):
    T = typestore(True).types
    p = _ENU_NED @ np.array(pose.xyz)
    R = _ENU_NED @ Rotation.from_euler("ZYX", pose.rpy[::-1]).as_matrix() @ _FLU_FRD
    q = Rotation.from_matrix(R).as_quat()
    return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
                                       orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))


def pose_stamped(pose: Pose, t_ns: int | None = None, frame_id: str = "map"):
    T = typestore(True).types
    return T[POSE_STAMPED](header=header(pose.t_ns if t_ns is None else t_ns, frame_id), pose=_ros_pose(pose))


def odometry(pose: Pose, cov: np.ndarray | None = None, t_ns: int | None = None, frame_id: str = "map"):
    """nav_msgs/Odometry with the pose covariance (NED/FRD in, ENU/FLU out)."""
    T = typestore(True).types
    J = np.zeros((6, 6))
    J[:3, :3] = _ENU_NED
    J[3:, 3:] = _FLU_FRD
    c = np.zeros(36) if cov is None else (J @ np.asarray(cov, float) @ J.T).ravel()
    return T[ODOMETRY](header=header(pose.t_ns if t_ns is None else t_ns, frame_id), child_frame_id="base_link",
                       pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=_ros_pose(pose), covariance=c),
                       twist=T["geometry_msgs/msg/TwistWithCovariance"](
                           twist=T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                                                              angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                           covariance=np.zeros(36)))


def cdr(msg, msgtype: str) -> bytes:
    return bytes(typestore(True).serialize_cdr(msg, msgtype))
