"""ROS 1 (.bag) and ROS 2 (.db3 / .mcap folder) logs through the pure-Python rosbags library.

Sonar: marine_acoustic_msgs/ProjectedSonarImage (native polar), sensor_msgs/Image and
CompressedImage carrying fan images. Navigation: nav_msgs/Odometry, geometry_msgs/PoseStamped and
PoseWithCovarianceStamped. Message definitions embedded in the bag are used (custom types work the
same way); our marine_acoustic_msgs definitions fill in when a bag carries none.

Frames: ROS's beam_directions have Z forward, X up, Y = Z x X (starboard); sonar_image_proc's
azimuth atan2(-y, sqrt(x^2+z^2)) is positive to port, SonarDesk's bearing is positive to starboard,
so theta = atan2(y, sqrt(x^2+z^2)). Beams are sorted by bearing (never assumed evenly spaced).
World: ROS poses are ENU / FLU (REP-103); SonarDesk is NED / FRD.
"""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

import cv2
import numpy as np
from rosbags.highlevel import AnyReader

from ..session.frames import register_source_kind
from ..sonar.frame import FrameError, PolarFrame, SonarSpec
from ..sonar.nav import NavTrack
from .errors import FrameSkip, ImportProblem, SkipReport
from .fan_images import FanResampler, FanSpec, detect_fan, with_user_geometry
from .importer import Progress, new_session, tick
from .ros_types import IMAGE_DTYPES, PSI, normalize_msgtype, typestore

SONAR_TYPES = {PSI, "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"}
NAV_TYPES = {"nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped"}

# ENU <-> NED for positions and FLU <-> FRD for bodies
_ENU_NED = np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]])
_FLU_FRD = np.diag([1.0, -1, -1])


def open_reader(source: str | os.PathLike) -> AnyReader:
    p = Path(source)
    if not p.exists():
        raise ImportProblem(p, "no such file or folder")
    try:
        r = AnyReader([p], default_typestore=typestore(ros2=p.suffix != ".bag"))
        r.open()
    except ImportProblem:
        raise
    except Exception as e:  # rosbags raises several types for damaged logs
        raise ImportProblem(p, f"cannot read as a ROS bag ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})") from None
    # our sonar types if the bag did not embed them
    missing = {name: text for name, text in typestore(True).fielddefs.items()
               if name.startswith("marine_acoustic_msgs/") and name not in r.typestore.fielddefs}
    if missing:
        r.typestore.register(missing)
    return r


def list_topics(source) -> list[dict]:
    """Topics, types and counts (`sonardesk import --list`)."""
    r = open_reader(source)
    try:
        out = []
        for topic, info in sorted(r.topics.items()):
            t = normalize_msgtype(info.msgtype or "")
            out.append({"topic": topic, "type": t, "count": info.msgcount,
                        "role": "sonar" if t in SONAR_TYPES else "navigation" if t in NAV_TYPES else ""})
        return out
    finally:
        r.close()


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


def _pick(topics: list[dict], want: str | None, kinds: set[str], role: str, source) -> dict | None:
    if want:
        t = next((x for x in topics if x["topic"] == want), None)
        if t is None:
            raise ImportProblem(source, f"no topic {want!r} (topics: {', '.join(x['topic'] for x in topics) or 'none'})")
        if t["type"] not in kinds:
            raise ImportProblem(source, f"topic {want} has type {t['type']}, not a {role} message "
                                        f"({', '.join(sorted(kinds))})")
        return t
    cands = [x for x in topics if x["type"] in kinds]
    if role == "sonar" and not cands:
        raise ImportProblem(source, "no sonar topic (ProjectedSonarImage, Image or CompressedImage) in this log")
    return max(cands, key=lambda x: (x["type"] == PSI, x["count"])) if cands else None


def import_bag(source, out, topic: str | None = None, nav_topic: str | None = None, spec: SonarSpec | None = None,
               fan_fov_deg: float | None = None, fan_range_m: float | None = None, n_beams: int = 128,
               reference: bool = False, progress: Progress | None = None, batch: int = 50) -> dict:
    """Import one sonar topic (and navigation) into a new session. Returns a report (frames, skipped...)."""
    source = Path(source)
    topics = list_topics(source)
    sonar = _pick(topics, topic, SONAR_TYPES, "sonar", source)
    nav = _pick(topics, nav_topic, NAV_TYPES, "navigation", source)
    reader = open_reader(source)
    report = SkipReport()
    spec = spec or SonarSpec(model="imported", kind="fls")
    total = sonar["count"]
    n = 0
    refs_ok = reference and sonar["type"] == PSI and source.is_dir() and any(source.glob("*.db3"))
    try:
        with new_session(out, spec, _default_mounting(), name=source.stem) as s:
            conns = [c for c in reader.connections if c.topic == sonar["topic"]]
            fan: FanSpec | None = None
            resampler: FanResampler | None = None
            buf, refs = [], []
            src_id = None
            if refs_ok:
                db = next(source.glob("*.db3"))
                src_id = s.frames.add_source("ros2-sqlite3", str(db.resolve()), {"topic": sonar["topic"], "msgtype": PSI})
                it = _sqlite_messages(db, sonar["topic"])
            else:
                it = ((None, t, raw) for _, t, raw in reader.messages(connections=conns))
            first_spec_set = False
            for k, (rowid, t_bag, raw) in enumerate(it):
                where = f"{source.name} {sonar['topic']} message {k}"
                try:
                    msg = reader.deserialize(raw, conns[0].msgtype)
                    if sonar["type"] == PSI:
                        f = projected_to_frame(msg, where, spec)
                        if not first_spec_set:
                            spec = _spec_from_projected(msg, f, spec)
                            s.frames.set_sonar(spec, s.mounting)
                            first_spec_set = True
                    else:
                        img = decode_image(msg, sonar["type"], where)
                        if resampler is None or img.shape != resampler.shape:
                            fan = with_user_geometry(detect_fan(img, where), fan_fov_deg, fan_range_m)
                            resampler = FanResampler(fan, n_beams)
                            resampler.shape = img.shape
                        f = PolarFrame(resampler(img), resampler.bearings, resampler.ranges, _stamp_ns(msg.header), spec)
                        if not first_spec_set:
                            spec = SonarSpec(model="imported fan images", fov_h=fan.span, n_beams=n_beams,
                                             n_bins=f.n_bins, max_range=float(f.ranges[-1]), min_range=float(f.ranges[0]))
                            s.frames.set_sonar(spec, s.mounting)
                            s.store.set_json("fan_geometry", fan.to_dict())
                            first_spec_set = True
                except FrameSkip as e:
                    report.add(where, str(e).split(": ", 1)[-1] if str(e).startswith(where) else str(e))
                    continue
                except Exception as e:  # a corrupt message must not stop the import
                    report.add(where, f"cannot decode message ({type(e).__name__})")
                    continue
                buf.append(f)
                if rowid is not None:
                    refs.append(str(rowid))
                if len(buf) >= batch:
                    s.append_frames(buf, **({"source_id": src_id, "refs": refs} if refs_ok else {}))
                    n += len(buf)
                    buf, refs = [], []
                    tick(progress, n, total)
            if buf:
                s.append_frames(buf, **({"source_id": src_id, "refs": refs} if refs_ok else {}))
                n += len(buf)
                tick(progress, n, total)
            if n == 0:
                raise ImportProblem(source, f"no valid frames on {sonar['topic']} ({report.total} skipped: "
                                            f"{'; '.join(report.examples[:3])})")
            nav_n = _import_nav(reader, nav, s, report, source) if nav else 0
            s.store.set_json("import", {"source": str(source), "topic": sonar["topic"], "nav_topic": nav and nav["topic"],
                                        "skipped": report.to_dict(), "reference": refs_ok})
    finally:
        reader.close()
    return {"frames": n, "topic": sonar["topic"], "type": sonar["type"], "nav_topic": nav and nav["topic"],
            "nav_samples": nav_n, "reference_in_place": refs_ok, **report.to_dict()}


def _default_mounting():
    from ..sonar.frame import Mounting
    return Mounting()


def _spec_from_projected(msg, f: PolarFrame, base: SonarSpec) -> SonarSpec:
    tx = np.asarray(msg.ping_info.tx_beamwidths, float)
    ap = float(np.mean(tx)) if tx.size and np.all(np.isfinite(tx)) and tx.mean() > 0 else base.aperture_v
    return SonarSpec(model=base.model, fov_h=float(f.bearings[-1] - f.bearings[0]), aperture_v=ap,
                     frequency_hz=float(msg.ping_info.frequency) or base.frequency_hz,
                     sound_speed=float(msg.ping_info.sound_speed) or base.sound_speed,
                     max_range=float(f.ranges[-1]), frame_rate=base.frame_rate, n_beams=f.n_beams, n_bins=f.n_bins,
                     min_range=float(f.ranges[0]))


def _import_nav(reader, nav: dict, s, report: SkipReport, source) -> int:
    conns = [c for c in reader.connections if c.topic == nav["topic"]]
    ts, xyz, rpy, covs = [], [], [], []
    for k, (c, t, raw) in enumerate(reader.messages(connections=conns)):
        try:
            t_ns, p, r, cov = pose_from_msg(reader.deserialize(raw, c.msgtype), nav["type"])
        except Exception as e:
            report.add(f"{source.name} {nav['topic']} message {k}", f"cannot decode pose ({type(e).__name__})")
            continue
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
            report.add(f"{source.name} {nav['topic']} message {k}", "pose contains NaN")
            continue
        ts.append(t_ns)
        xyz.append(p)
        rpy.append(r)
        covs.append(cov)
    if ts:
        cov = np.stack(covs) if all(c is not None for c in covs) else None
        s.set_nav(NavTrack(np.array(ts), np.array(xyz), np.array(rpy), cov))
    return len(ts)


def _sqlite_messages(db: Path, topic: str):
    c = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        tid = c.execute("SELECT id FROM topics WHERE name=?", (topic,)).fetchone()[0]
        for rowid, t, data in c.execute("SELECT id, timestamp, data FROM messages WHERE topic_id=? ORDER BY timestamp, id",
                                        (tid,)):
            yield rowid, t, data
    finally:
        c.close()


def _resolve_ros2_sqlite(uri: str, ref: str, meta: dict) -> np.ndarray:
    """Reference-in-place frames: read one message from the bag's db3 and decode its image."""
    c = sqlite3.connect(f"file:{uri}?mode=ro", uri=True)
    try:
        row = c.execute("SELECT data FROM messages WHERE id=?", (int(ref),)).fetchone()
    finally:
        c.close()
    if row is None:
        raise FrameError(f"{uri}: referenced message {ref} is missing (was the bag changed?)")
    msg = typestore(True).deserialize_cdr(row[0], PSI)
    return projected_to_frame(msg, f"{uri} message {ref}", SonarSpec()).intensity


register_source_kind("ros2-sqlite3", _resolve_ros2_sqlite)
__all__ = ["decode_image", "import_bag", "list_topics", "pose_from_msg", "projected_to_frame"]
