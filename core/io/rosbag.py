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
from dataclasses import replace
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader

from ..sonar.frame import PolarFrame, SonarSpec
from ..sonar.nav import NavTrack
from ..sources.ros2_sqlite import KIND as ROS2_SQLITE, sqlite_messages
from .errors import FrameSkip, ImportProblem, SkipReport
from .fan_images import ASSUMED_RANGE_WARNING, FanResampler, FanSpec, detect_fan, fan_image_spec, with_user_geometry
from .importer import Progress, new_session, tick
from .ros_decode import _stamp_ns, decode_image, pose_from_msg, projected_to_frame, spec_from_projected
from .ros_types import PSI, normalize_msgtype, typestore

SONAR_TYPES = {PSI, "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"}
NAV_TYPES = {"nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped"}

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
               reference: bool = False, progress: Progress | None = None, batch: int = 50,
               profiler: bool = False) -> dict:
    """Import one sonar topic (and navigation) into a new session. Returns a report (frames, skipped...).
    profiler=True: the sonar is a downward profiling multibeam (its pings map a field), mounted looking down."""
    source = Path(source)
    topics = list_topics(source)
    sonar = _pick(topics, topic, SONAR_TYPES, "sonar", source)
    nav = _pick(topics, nav_topic, NAV_TYPES, "navigation", source)
    reader = open_reader(source)
    report = SkipReport()
    spec = spec or SonarSpec(model="imported", kind="profiler" if profiler else "fls")
    total = sonar["count"]
    n = 0
    refs_ok = reference and sonar["type"] == PSI and source.is_dir() and any(source.glob("*.db3"))
    try:
        with new_session(out, spec, _default_mounting(profiler), name=source.stem) as s:
            conns = [c for c in reader.connections if c.topic == sonar["topic"]]
            fan: FanSpec | None = None
            resampler: FanResampler | None = None
            buf, refs = [], []
            src_id = None
            if refs_ok:
                db = next(source.glob("*.db3"))
                src_id = s.frames.add_source(ROS2_SQLITE, str(db.resolve()), {"topic": sonar["topic"], "msgtype": PSI})
                it = sqlite_messages(db, sonar["topic"])
            else:
                it = ((None, t, raw) for _, t, raw in reader.messages(connections=conns))
            first_spec_set = False
            for k, (rowid, t_bag, raw) in enumerate(it):
                where = f"{source.name} {sonar['topic']} message {k}"
                try:
                    msg = reader.deserialize(raw, conns[0].msgtype)
                    if sonar["type"] == PSI:
                        f = projected_to_frame(msg, where, spec)
                        if f.t_ns == 0:
                            report.add(where, ZERO_STAMP, warning=True)
                            f = replace(f, t_ns=int(t_bag))
                        if not first_spec_set:
                            spec = spec_from_projected(msg, f, spec)
                            s.frames.set_sonar(spec, s.mounting)
                            first_spec_set = True
                    else:
                        img = decode_image(msg, sonar["type"], where)
                        if resampler is None or img.shape != resampler.shape:
                            fan = with_user_geometry(detect_fan(img, where), fan_fov_deg, fan_range_m)
                            resampler = FanResampler(fan, n_beams)
                            resampler.shape = img.shape
                        f = PolarFrame(resampler(img), resampler.bearings, resampler.ranges,
                                       _stamp_ns(msg.header) or int(t_bag), spec)
                        if not first_spec_set:
                            spec = fan_image_spec("imported fan images", fan, n_beams, f.ranges)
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
            range_assumed = fan is not None and not fan.range_known
            if range_assumed:
                report.warn(ASSUMED_RANGE_WARNING)
            s.store.set_json("import", {"source": str(source), "topic": sonar["topic"], "nav_topic": nav and nav["topic"],
                                        "skipped": report.to_dict(), "reference": refs_ok,
                                        "warnings": report.warnings, "range_assumed": range_assumed})
    finally:
        reader.close()
    return {"frames": n, "topic": sonar["topic"], "type": sonar["type"], "nav_topic": nav and nav["topic"],
            "nav_samples": nav_n, "reference_in_place": refs_ok, **report.to_dict()}


def _default_mounting(profiler: bool = False):
    from ..sonar.frame import Mounting
    if profiler:
        from ..sonar.presets import MOUNTINGS
        return MOUNTINGS["profiler-down"]
    return Mounting()


ZERO_STAMP = "header stamp 0: the bag's receive time used"
DUPLICATE_STAMP = "duplicate stamp: a second pose at the same time dropped"


def _import_nav(reader, nav: dict, s, report: SkipReport, source) -> int:
    """Poses in time order. Real logs hold duplicate and zero stamps: a zero stamp falls back to the
    bag's receive time, and of several poses at one stamp the first is kept; both are counted."""
    conns = [c for c in reader.connections if c.topic == nav["topic"]]
    seen: dict[int, tuple] = {}
    for k, (c, t, raw) in enumerate(reader.messages(connections=conns)):
        where = f"{source.name} {nav['topic']} message {k}"
        try:
            t_ns, p, r, cov = pose_from_msg(reader.deserialize(raw, c.msgtype), nav["type"])
        except Exception as e:
            report.add(where, f"cannot decode pose ({type(e).__name__})")
            continue
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
            report.add(where, "pose contains NaN")
            continue
        if t_ns == 0:
            report.add(where, ZERO_STAMP, warning=True)
            t_ns = int(t)
        if t_ns in seen:
            report.add(where, DUPLICATE_STAMP)
            continue
        seen[t_ns] = (p, r, cov)
    if seen:
        ts = np.array(sorted(seen), np.int64)
        rows = [seen[int(t)] for t in ts]
        covs = [r[2] for r in rows]
        cov = np.stack(covs) if all(c is not None for c in covs) else None
        s.set_nav(NavTrack(ts, np.array([r[0] for r in rows]), np.array([r[1] for r in rows]), cov))
    return len(seen)


__all__ = ["decode_image", "import_bag", "list_topics", "pose_from_msg", "projected_to_frame"]
