"""The laptop's end of a ROS 2 vehicle on Zenoh (rmw_zenoh's layout, see rmw_zenoh.py): subscribes to the
whole domain, keeps per-topic rate, gaps (sequence numbers per publisher) and bytes, hands each valid
ping and pose to the caller, and watches the link: lost, back (Zenoh reconnects by itself), silent.

Callbacks run on Zenoh's threads and must return quickly: the caller puts the ping on its bounded
queues (core/live/pipeline.py) and returns."""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

from ..sonar.frame import PolarFrame, SonarSpec
from .rmw_zenoh import DEFAULT_ENDPOINT, DOMAIN, check_endpoint, decode_attachment, parse_liveliness, \
    parse_topic_key, zenoh_config
from .stream_decoder import NAV_TYPES, SONAR_TYPES, NavSample, StreamDecoder


@dataclass
class TopicStats:
    topic: str
    msgtype: str
    count: int = 0
    bytes: int = 0
    gaps: int = 0                      # messages missed (sequence numbers skipped)
    last_ns: int = 0
    _arrivals: deque = field(default_factory=lambda: deque(maxlen=40))
    _seq: dict = field(default_factory=dict)

    def seen(self, now_ns: int, att) -> None:
        self.count += 1
        self.last_ns = now_ns
        self._arrivals.append(now_ns)
        if att is not None:
            seq, _, gid = att
            last = self._seq.get(gid)
            if last is not None and seq > last + 1:
                self.gaps += seq - last - 1
            self._seq[gid] = seq

    @property
    def rate_hz(self) -> float:
        a = self._arrivals
        return (len(a) - 1) / ((a[-1] - a[0]) / 1e9) if len(a) > 2 and a[-1] > a[0] else 0.0

    def to_dict(self) -> dict:
        return {"topic": self.topic, "type": self.msgtype, "count": self.count, "bytes": self.bytes,
                "gaps": self.gaps, "rate_hz": round(self.rate_hz, 2),
                "role": "sonar" if self.msgtype in SONAR_TYPES else "navigation" if self.msgtype in NAV_TYPES else ""}


class ZenohLink:
    """Connect to `endpoint`, follow `sonar_topic` (None: the first sonar topic that appears) and `nav_topic`."""

    kind = "zenoh"

    def __init__(self, endpoint: str = DEFAULT_ENDPOINT, sonar_topic: str | None = None, nav_topic: str | None = None,
                 on_ping: Callable[[PolarFrame, int], None] | None = None,
                 on_pose: Callable[[NavSample], None] | None = None, base_spec: SonarSpec | None = None,
                 domain: int = DOMAIN, silent_s: float = 2.0):
        import zenoh
        self.endpoint = check_endpoint(endpoint)
        self.address = self.endpoint
        self.sonar_topic, self.nav_topic = sonar_topic, nav_topic
        self.on_ping, self.on_pose = on_ping, on_pose
        self.decoder = StreamDecoder(base_spec)
        self.topics: dict[str, TopicStats] = {}
        self.events: deque[tuple[float, str]] = deque(maxlen=50)   # (wall time, what happened), newest last
        self.problems: dict[str, str] = {}                          # what is wrong now (link panel), by kind
        self.connected = False
        self.reconnects = 0
        self.silent_s = silent_s
        self._lock = threading.Lock()
        self.z = zenoh.open(zenoh_config(connect=[self.endpoint]))
        self._sub = self.z.declare_subscriber(f"{domain}/**", self._on_sample)
        self._stop = threading.Event()
        self._watch = threading.Thread(target=self._watch_link, name="zenoh-link-watch", daemon=True)
        self._watch.start()
        self._log(f"connecting to {self.endpoint}")

    # --- data ----------------------------------------------------------------------
    def _on_sample(self, sample) -> None:
        now = time.time_ns()
        key = str(sample.key_expr)
        try:
            tk = parse_topic_key(key)
        except ValueError:
            return                                     # not ROS data (another application on the domain)
        raw = sample.payload.to_bytes()
        att = decode_attachment(sample.attachment.to_bytes() if sample.attachment is not None else None)
        with self._lock:
            st = self.topics.get(tk.topic)
            if st is None:
                st = self.topics[tk.topic] = TopicStats(tk.topic, tk.msgtype)
                self._log(f"topic {tk.topic} ({tk.msgtype})")
            st.seen(now, att)
            st.bytes += len(raw)
            k = st.count - 1
        if self.sonar_topic is None and tk.msgtype in SONAR_TYPES:
            self.sonar_topic = tk.topic
            self._log(f"following sonar {tk.topic}")
        if self.nav_topic is None and tk.msgtype in NAV_TYPES:
            self.nav_topic = tk.topic
            self._log(f"following navigation {tk.topic}")
        if tk.topic == self.sonar_topic:
            if tk.msgtype not in SONAR_TYPES:
                self.problems["sonar"] = f"topic {tk.topic} has type {tk.msgtype}, not a sonar image"
                return
            f = self.decoder.ping(tk.topic, tk.msgtype, raw, k)
            if f is not None and self.on_ping is not None:
                self.on_ping(f, now)
        elif tk.topic == self.nav_topic:
            if tk.msgtype not in NAV_TYPES:
                self.problems["nav"] = f"topic {tk.topic} has type {tk.msgtype}, not navigation"
                return
            p = self.decoder.pose(tk.topic, tk.msgtype, raw, k)
            if p is not None and self.on_pose is not None:
                self.on_pose(p)

    # --- discovery and link ----------------------------------------------------------
    def discover(self, timeout_s: float = 1.0) -> list[dict]:
        """Topics the vehicle's publishers announce (liveliness tokens), with what has arrived on each."""
        found = {}
        for r in self.z.liveliness().get("@ros2_lv/**", timeout=timeout_s):
            if r.ok is None:
                continue
            parsed = parse_liveliness(str(r.ok.key_expr))
            if parsed and parsed[0] == "MP":
                found[parsed[1].topic] = parsed[1].msgtype
        with self._lock:
            for t, st in self.topics.items():
                found.setdefault(t, st.msgtype)
            return [self.topics[t].to_dict() if t in self.topics else TopicStats(t, m).to_dict()
                    for t, m in sorted(found.items())]

    def _log(self, what: str) -> None:
        self.events.append((time.time(), what))

    def _watch_link(self) -> None:
        was = False
        ever = False
        while not self._stop.wait(0.2):
            try:
                up = any(True for _ in self.z.info.peers_zid())
            except Exception:
                break                                       # the session closed under us
            if up and not was:
                if ever:
                    self.reconnects += 1
                    self._log(f"link back to {self.endpoint} (reconnected)")
                else:
                    self._log(f"connected to {self.endpoint}")
                ever = True
                self.problems.pop("link", None)
            elif was and not up:
                self._log(f"link to {self.endpoint} lost; reconnecting")
            if not up:
                self.problems["link"] = (f"no vehicle at {self.endpoint}; retrying" if not ever
                                         else f"link to {self.endpoint} lost; reconnecting")
            was = up
            self.connected = up
            now = time.time_ns()
            for role, topic in (("sonar", self.sonar_topic), ("nav", self.nav_topic)):
                st = self.topics.get(topic) if topic else None
                if up and st is not None and now - st.last_ns > self.silent_s * 1e9:
                    self.problems[f"{role} silent"] = (f"{'navigation' if role == 'nav' else 'sonar'} {topic}: nothing "
                                                       f"for {(now - st.last_ns) / 1e9:.0f} s")
                else:
                    self.problems.pop(f"{role} silent", None)

    def state(self) -> dict:
        with self._lock:
            topics = [t.to_dict() for t in self.topics.values()]
        rep = self.decoder.report
        return {"transport": self.kind, "address": self.endpoint, "connected": self.connected,
                "reconnects": self.reconnects, "sonar_topic": self.sonar_topic, "nav_topic": self.nav_topic,
                "topics": topics, "skipped": rep.total, "skip_reasons": dict(rep.skipped),
                "recent_skips": list(rep.recent), "warnings": list(rep.warnings[-5:]),
                "problems": dict(self.problems), "events": [w for _, w in list(self.events)[-10:]]}

    def close(self) -> None:
        self._stop.set()
        self._watch.join(timeout=1)
        try:
            self._sub.undeclare()
        except Exception:
            pass
        self.z.close()
