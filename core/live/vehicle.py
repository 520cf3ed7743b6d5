"""A simulated vehicle on the wire: a session's pings and navigation published in real time on Zenoh as
a ROS 2 vehicle running rmw_zenoh would, or served over the Foxglove WebSocket protocol as foxglove_bridge
serves one (ProjectedSonarImage on /sonar/image, Odometry on /nav/odom, CDR either way).

The acoustic simulator renders a Gemini ping in ~0.2 s on one core, slower than 20 Hz, so a scenario is
rendered once into a cached session and then replayed: stamps are the wall clock at sending, the
navigation is the recorded track re-stamped with it. Past the end it loops (the track jumps back)."""

from __future__ import annotations

import os
import struct
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from ..io.ros_encode import ODOMETRY, cdr, odometry, projected_sonar_image
from ..io.ros_types import PSI, typestore
from ..session.session import Session
from ..sonar.nav import Pose
from .rmw_zenoh import DEFAULT_ENDPOINT, check_endpoint, encode_attachment, liveliness_key, topic_key, zenoh_config

SONAR_TOPIC = "/sonar/image"
NAV_TOPIC = "/nav/odom"


def cache_dir() -> Path:
    d = Path(os.environ.get("SONARDESK_CACHE", Path.home() / ".cache" / "sonardesk")) / "vehicle"
    d.mkdir(parents=True, exist_ok=True)
    return d


def scenario_session(name: str, frames: int = 100, beams: int | None = None, bins: int | None = None,
                     seed: int = 0, progress=None) -> Path:
    """The rendered dive a simulated vehicle replays (made once, then reused). The name carries the
    recording, so a dive cached before pings were stored as the sonar writes them is not replayed."""
    from ..sim.runner import simulate
    p = cache_dir() / f"{name}-s{seed}-f{frames}-b{beams or 0}x{bins or 0}-native.sonardesk"
    if not p.exists():
        simulate(name, p, seed=seed, frames=frames, beams=beams, bins=bins, progress=progress).close()
    return p


@dataclass
class VehicleStats:
    pings: int = 0
    poses: int = 0
    bytes: int = 0
    late: int = 0          # pings sent more than one period after their slot (the publisher fell behind)


class Vehicle:
    """Publishes a session's dive at `rate` Hz on a Zenoh peer listening at `endpoint`."""

    def __init__(self, session_path: str | os.PathLike, endpoint: str = DEFAULT_ENDPOINT, rate: float | None = None,
                 node: str = "sonardesk_vehicle", loop: bool = True):
        self.session = Session.open(session_path)
        if not len(self.session):
            raise ValueError(f"{session_path}: no frames to publish")
        self.rate = float(rate or self.session.spec.frame_rate or 10.0)
        self.loop = loop
        self._encoded: dict[int, bytearray] = {}
        self.stats = VehicleStats()
        self.stop_event = threading.Event()
        self.z = self._server = None
        if endpoint.startswith("ws://"):
            self._open_foxglove(endpoint)
        else:
            self._open_zenoh(endpoint, node)

    def _open_zenoh(self, endpoint: str, node: str) -> None:
        import zenoh
        self.endpoint = check_endpoint(endpoint)
        self.z = zenoh.open(zenoh_config(listen=[self.endpoint]))
        ts = typestore(True)
        zid = str(self.z.info.zid())
        self._gid = bytes.fromhex(zid.rjust(32, "0"))[:16]
        self._pubs, self._tokens = {}, []
        for k, (topic, msgtype) in enumerate(((SONAR_TOPIC, PSI), (NAV_TOPIC, ODOMETRY))):
            h = ts.hash_rihs01(msgtype)
            self._pubs[topic] = self.z.declare_publisher(topic_key(topic, msgtype, h))
            self._tokens.append(self.z.liveliness().declare_token(liveliness_key(zid, node, topic, msgtype, h, k + 1)))
        self._seq = {t: 0 for t in self._pubs}

    def _open_foxglove(self, endpoint: str) -> None:
        """As foxglove_bridge serves a ROS 2 vehicle: one channel per topic, schema = the ROS type and its
        message definition (ros2msg), messages in CDR."""
        import foxglove
        from foxglove import Channel, Schema

        from .foxglove_link import check_ws
        self.endpoint = check_ws(endpoint)
        host, port = self.endpoint[len("ws://"):].rstrip("/").rsplit(":", 1)
        self._server = foxglove.start_server(name="sonardesk vehicle", host=host, port=int(port),
                                             supported_encodings=["cdr"])
        ts = typestore(True)
        self._pubs = {topic: Channel(topic, message_encoding="cdr",
                                     schema=Schema(name=msgtype, encoding="ros2msg", data=ts.generate_msgdef(msgtype)[0].encode()))
                      for topic, msgtype in ((SONAR_TOPIC, PSI), (NAV_TOPIC, ODOMETRY))}
        self._tokens, self._seq = [], {t: 0 for t in self._pubs}

    def put(self, topic: str, payload: bytes, t_ns: int) -> None:
        self._seq[topic] += 1
        if self._server is not None:
            self._pubs[topic].log(payload, log_time=t_ns)
        else:
            self._pubs[topic].put(payload, attachment=encode_attachment(self._seq[topic], t_ns, self._gid))
        self.stats.bytes += len(payload)

    def publish_ping(self, i: int, t_ns: int) -> None:
        s = self.session
        pose = s.pose_of_frame(i)
        if pose is not None:
            p = Pose(t_ns, pose.xyz, pose.rpy)
            cov = s.nav.cov_at(min(int(s.nav.t_ns.searchsorted(s.frames.timestamps[i])), len(s.nav) - 1))
            self.put(NAV_TOPIC, cdr(odometry(p, cov), ODOMETRY), t_ns)
            self.stats.poses += 1
        self.put(SONAR_TOPIC, self._ping_bytes(i, t_ns), t_ns)
        self.stats.pings += 1

    def _ping_bytes(self, i: int, t_ns: int) -> bytes:
        """The ping's CDR, serialized once per recorded ping (rosbags takes ~0.1 s for a 1.5 MB Gemini
        ping), then re-stamped in place: header.stamp is the first field, at bytes 4-12 after the
        encapsulation header (little-endian CDR: int32 sec, uint32 nanosec)."""
        raw = self._encoded.get(i)
        if raw is None:
            raw = self._encoded[i] = bytearray(cdr(projected_sonar_image(self.session.frames[i], self.session.spec), PSI))
            if raw[:2] != b"\x00\x01":
                raise ValueError("expected little-endian CDR")
        raw[4:12] = struct.pack("<iI", t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        return bytes(raw)

    def run(self, seconds: float | None = None, on_ping=None) -> VehicleStats:
        """Publish until `seconds` pass, stop() is called, or (loop=False) the dive ends."""
        period = 1.0 / self.rate
        n = len(self.session)
        t0 = time.perf_counter()
        k = 0
        while not self.stop_event.is_set():
            slot = t0 + k * period
            if seconds is not None and slot - t0 >= seconds:
                break
            if not self.loop and k >= n:
                break
            wait = slot - time.perf_counter()
            if wait > 0:
                self.stop_event.wait(wait)
            elif -wait > period:
                self.stats.late += 1
            self.publish_ping(k % n, time.time_ns())
            if on_ping is not None:
                on_ping(k)
            k += 1
        return self.stats

    def stop(self) -> None:
        self.stop_event.set()

    def close(self) -> None:
        self.stop_event.set()
        if self._server is not None:
            for ch in self._pubs.values():
                ch.close()
            self._server.stop()
        else:
            for t in self._tokens:
                t.undeclare()
            for p in self._pubs.values():
                p.undeclare()
            self.z.close()
        self.session.close()
