"""What every live source does with a message once it has one, whatever brought it (Zenoh, a growing
bag): per-topic statistics, picking the sonar and navigation topics (the first of each kind unless the
operator named them), refusing a named topic of the wrong type, decoding, handing pings and poses on,
and the state the link panel and status bar show."""

from __future__ import annotations

import threading
import time
from collections import deque
from typing import Callable

from ..sonar.frame import PolarFrame, SonarSpec
from .stream_decoder import NAV_TYPES, SONAR_TYPES, NavSample, StreamDecoder
from .topic_stats import TopicStats


class TopicRouter:
    kind = "live"

    def _init_router(self, address: str, sonar_topic: str | None, nav_topic: str | None,
                     on_ping: Callable[[PolarFrame, int], None] | None, on_pose: Callable[[NavSample], None] | None,
                     base_spec: SonarSpec | None, silent_s: float) -> None:
        self.address = address
        self.sonar_topic, self.nav_topic = sonar_topic, nav_topic
        self.on_ping, self.on_pose = on_ping, on_pose
        self.decoder = StreamDecoder(base_spec)
        self.topics: dict[str, TopicStats] = {}
        self.events: deque[tuple[float, str]] = deque(maxlen=50)   # (wall time, what happened), newest last
        self.problems: dict[str, str] = {}                          # what is wrong now, by kind
        self.connected = False
        self.reconnects = 0
        self.silent_s = silent_s
        self._lock = threading.Lock()

    def _log(self, what: str) -> None:
        self.events.append((time.time(), what))

    def route(self, topic: str, msgtype: str, raw: bytes, now_ns: int, attachment=None) -> None:
        with self._lock:
            st = self.topics.get(topic)
            if st is None:
                st = self.topics[topic] = TopicStats(topic, msgtype)
                self._log(f"topic {topic} ({msgtype})")
            st.seen(now_ns, attachment)
            st.bytes += len(raw)
            k = st.count - 1
        if self.sonar_topic is None and msgtype in SONAR_TYPES:
            self.sonar_topic = topic
            self._log(f"following sonar {topic}")
        if self.nav_topic is None and msgtype in NAV_TYPES:
            self.nav_topic = topic
            self._log(f"following navigation {topic}")
        for role, want, kinds, what, decode, deliver in (
                ("sonar", self.sonar_topic, SONAR_TYPES, "a sonar image", self.decoder.ping, self.on_ping),
                ("nav", self.nav_topic, NAV_TYPES, "navigation", self.decoder.pose, self.on_pose)):
            if topic != want:
                continue
            if msgtype not in kinds:
                self.problems[role] = f"topic {topic} has type {msgtype}, not {what}"
                return
            out = decode(topic, msgtype, raw, k)
            if out is not None and deliver is not None:
                deliver(out, now_ns) if role == "sonar" else deliver(out)
            return

    def check_silence(self, now_ns: int) -> None:
        """A sonar or navigation topic that stopped while the link is up is said, by name."""
        for role, topic in (("sonar", self.sonar_topic), ("nav", self.nav_topic)):
            st = self.topics.get(topic) if topic else None
            if self.connected and st is not None and now_ns - st.last_ns > self.silent_s * 1e9:
                self.problems[f"{role} silent"] = (f"{'navigation' if role == 'nav' else 'sonar'} {topic}: nothing "
                                                   f"for {(now_ns - st.last_ns) / 1e9:.0f} s")
            else:
                self.problems.pop(f"{role} silent", None)

    def state(self) -> dict:
        with self._lock:
            topics = [t.to_dict() for t in self.topics.values()]
        rep = self.decoder.report
        return {"transport": self.kind, "address": self.address, "connected": self.connected,
                "reconnects": self.reconnects, "sonar_topic": self.sonar_topic, "nav_topic": self.nav_topic,
                "topics": topics, "skipped": rep.total, "skip_reasons": dict(rep.skipped),
                "recent_skips": list(rep.recent), "warnings": list(rep.warnings[-5:]),
                "problems": dict(self.problems), "events": [w for _, w in list(self.events)[-10:]]}
