"""Decoding ROS messages into SonarDesk's types: sonar images, fan images, poses. Pure functions of a
message (no session, no bag), so live transports and the in-place resolvers use them as the importer does.

Frames: ROS's beam_directions have Z forward, X up, Y = Z x X (starboard); sonar_image_proc's
azimuth atan2(-y, sqrt(x^2+z^2)) is positive to port, SonarDesk's bearing is positive to starboard,
so theta = atan2(y, sqrt(x^2+z^2)). Beams are sorted by bearing (never assumed evenly spaced).
World: ROS poses are ENU / FLU (REP-103); SonarDesk is NED / FRD.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..sonar.frame import FrameError, PolarFrame, SonarSpec
from .errors import FrameSkip
from .ros_types import IMAGE_DTYPES

# ENU <-> NED for positions and FLU <-> FRD for bodies
_ENU_NED = np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]])
_FLU_FRD = np.diag([1.0, -1, -1])


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def projected_to_frame(msg, where: str, spec: SonarSpec) -> PolarFrame:
    """marine_acoustic_msgs/ProjectedSonarImage -> PolarFrame (validated)."""
    img = msg.image
    code = int(img.dtype)
    if code not in IMAGE_DTYPES:
        raise FrameSkip(f"{where}: unknown image dtype code {code}")
    dt = np.dtype(IMAGE_DTYPES[code]).newbyteorder(">" if img.is_bigendian else "<")
    n_beams = int(img.beam_count)
    dirs = msg.beam_directions
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    if n_beams <= 0 or len(dirs) != n_beams:
        raise FrameSkip(f"{where}: beam_count {n_beams} but {len(dirs)} beam_directions")
    data = np.asarray(img.data, dtype=np.uint8)
    if data.size != ranges.size * n_beams * dt.itemsize:
        raise FrameSkip(f"{where}: image has {data.size} bytes, expected {ranges.size} ranges x {n_beams} beams x "
                        f"{dt.itemsize} bytes")
    if ranges.size == 0 or not np.all(np.isfinite(ranges)):
        raise FrameSkip(f"{where}: ranges contain NaN or infinity" if ranges.size else f"{where}: no ranges")
    if ranges.size > 1 and not np.all(np.diff(ranges) > 0):
        raise FrameSkip(f"{where}: ranges are not monotonic increasing")
    xyz = np.array([[d.x, d.y, d.z] for d in dirs], dtype=np.float64)
    if not np.all(np.isfinite(xyz)):
        raise FrameSkip(f"{where}: beam_directions contain NaN")
    bearings = np.arctan2(xyz[:, 1], np.hypot(xyz[:, 0], xyz[:, 2]))
    a = data.view(dt).reshape(ranges.size, n_beams)
    order = np.argsort(bearings, kind="stable")
    if np.any(np.diff(bearings[order]) <= 0):
        raise FrameSkip(f"{where}: two beams share a bearing")
    a = a[:, order] if not np.all(order == np.arange(n_beams)) else a
    if a.dtype.kind == "f":
        a = a.astype(np.float32)
    elif a.dtype.itemsize > 2 or a.dtype.kind == "i":
        a = np.clip(a, 0, 65535).astype(np.uint16)
    else:
        a = a.astype(a.dtype.newbyteorder("="))
    f = PolarFrame(np.ascontiguousarray(a), bearings[order], ranges, _stamp_ns(msg.header), spec)
    try:
        return f.validate(where)
    except FrameError as e:
        raise FrameSkip(str(e)) from None


def decode_image(msg, msgtype: str, where: str) -> np.ndarray:
    """sensor_msgs/Image or CompressedImage -> 2-D uint8/uint16 array."""
    if msgtype.endswith("CompressedImage"):
        buf = np.asarray(msg.data, dtype=np.uint8)
        a = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
        if a is None:
            raise FrameSkip(f"{where}: cannot decode {msg.format or 'compressed'} image")
    else:
        enc = msg.encoding.lower()
        table = {"mono8": ("u1", 1), "8uc1": ("u1", 1), "mono16": ("u2", 1), "16uc1": ("u2", 1),
                 "bgr8": ("u1", 3), "rgb8": ("u1", 3), "32fc1": ("f4", 1)}
        if enc not in table:
            raise FrameSkip(f"{where}: unsupported image encoding {msg.encoding!r}")
        dt, ch = table[enc]
        dt = np.dtype(dt).newbyteorder(">" if msg.is_bigendian else "<")
        data = np.asarray(msg.data, np.uint8)
        need = msg.height * msg.width * ch * dt.itemsize
        if data.size < need or msg.step * msg.height > data.size:
            raise FrameSkip(f"{where}: image data has {data.size} bytes, expected {need}")
        rows = data[: msg.step * msg.height].reshape(msg.height, msg.step)[:, : msg.width * ch * dt.itemsize]
        a = np.ascontiguousarray(rows).view(dt).reshape(msg.height, msg.width, ch).astype(dt.newbyteorder("="))
        a = a[..., 0] if ch == 1 else cv2.cvtColor(a, cv2.COLOR_RGB2GRAY if enc == "rgb8" else cv2.COLOR_BGR2GRAY)
    if a.ndim == 3:
        a = cv2.cvtColor(a, cv2.COLOR_BGR2GRAY)
    return a


def pose_from_msg(msg, msgtype: str) -> tuple[int, np.ndarray, np.ndarray, np.ndarray | None]:
    """(t_ns, xyz NED, rpy FRD, cov 6x6 or None) from a ROS pose-like message (ENU/FLU)."""
    from scipy.spatial.transform import Rotation
    if msgtype.endswith("Odometry") or msgtype.endswith("PoseWithCovarianceStamped"):
        p, cov = msg.pose.pose, np.asarray(msg.pose.covariance, float).reshape(6, 6)
    else:
        p, cov = msg.pose, None
    pos = _ENU_NED @ np.array([p.position.x, p.position.y, p.position.z])
    q = p.orientation
    R_enu = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    R = _ENU_NED @ R_enu @ _FLU_FRD
    rpy = Rotation.from_matrix(R).as_euler("ZYX")[::-1]
    if cov is not None:
        J = np.zeros((6, 6))
        J[:3, :3] = _ENU_NED
        J[3:, 3:] = _FLU_FRD
        cov = J @ cov @ J.T
    return _stamp_ns(msg.header), pos, rpy, cov


def spec_from_projected(msg, f: PolarFrame, base: SonarSpec) -> SonarSpec:
    """The sonar described by a ProjectedSonarImage (what it leaves out stays base's and is named unknown)."""
    tx = np.asarray(msg.ping_info.tx_beamwidths, float)
    ap = float(np.mean(tx)) if tx.size and np.all(np.isfinite(tx)) and tx.mean() > 0 else base.aperture_v
    unknown = tuple(k for k, ok in (("frequency_hz", float(msg.ping_info.frequency) > 0),
                                    ("sound_speed", float(msg.ping_info.sound_speed) > 0),
                                    ("aperture_v", ap != base.aperture_v)) if not ok)
    return SonarSpec(model=base.model, fov_h=float(f.bearings[-1] - f.bearings[0]), aperture_v=ap, unknown=unknown,
                     frequency_hz=float(msg.ping_info.frequency) or base.frequency_hz,
                     sound_speed=float(msg.ping_info.sound_speed) or base.sound_speed,
                     max_range=float(f.ranges[-1]), frame_rate=base.frame_rate, n_beams=f.n_beams, n_bins=f.n_bins,
                     min_range=float(f.ranges[0]), kind=base.kind)
