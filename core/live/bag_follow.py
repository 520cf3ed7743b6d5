"""Following a ROS 2 bag while the vehicle records it (sqlite3 storage): each committed message is read
within a poll period (20 ms, under one 20 Hz ping) and goes through the same decoder, statistics and
callbacks as the Zenoh link, so the recorder and the window cannot tell the two apart.
MCAP is not followed: its writer buffers whole chunks, so messages appear seconds late, not per ping."""

from __future__ import annotations

import threading
import time
from collections import deque
from pathlib import Path
from typing import Callable

from ..sonar.frame import PolarFrame, SonarSpec
from ..sources.ros2_sqlite import GrowingBag
from .stream_decoder import NAV_TYPES, SONAR_TYPES, NavSample, StreamDecoder
from .zenoh_link import TopicStats


def find_db3(path: Path) -> Path | None:
    if path.suffix == ".db3":
        return path if path.exists() else None
    return next(iter(sorted(path.glob("*.db3"))), None) if path.is_dir() else None


class BagFollower:
    kind = "bag"

    def __init__(self, path: str, sonar_topic: str | None = None, nav_topic: str | None = None,
                 on_ping: Callable[[PolarFrame, int], None] | None = None,
                 on_pose: Callable[[NavSample], None] | None = None, base_spec: SonarSpec | None = None,
                 poll_s: float = 0.02, silent_s: float = 2.0):
        self.path = Path(path)
        self.address = self.endpoint = str(self.path)
        self.sonar_topic, self.nav_topic = sonar_topic, nav_topic
        self.on_ping, self.on_pose = on_ping, on_pose
        self.decoder = StreamDecoder(base_spec)
        self.topics: dict[str, TopicStats] = {}
        self.events: deque[tuple[float, str]] = deque(maxlen=50)
        self.problems: dict[str, str] = {}
        self.connected = False
        self.reconnects = 0
        self.poll_s, self.silent_s = poll_s, silent_s
        self.bag: GrowingBag | None = None
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, name="bag-follow", daemon=True)
        self._t.start()

    def _log(self, what: str) -> None:
        self.events.append((time.time(), what))

    def _run(self) -> None:
        while not self._stop.is_set():
            if self.bag is None:
                db = find_db3(self.path)
                if db is None:
                    self.problems["link"] = f"no ROS 2 sqlite3 bag at {self.path} yet; waiting"
                    self._stop.wait(0.2)
                    continue
                self.bag = GrowingBag(db)
                self.connected = True
                self.problems.pop("link", None)
                self._log(f"following {db}")
            msgs = self.bag.new_messages()
            now = time.time_ns()
            for rid, topic, typ, t, raw in msgs:
                self._handle(topic, typ, raw, now)
            for role, topic in (("sonar", self.sonar_topic), ("nav", self.nav_topic)):
                st = self.topics.get(topic) if topic else None
                if st is not None and now - st.last_ns > self.silent_s * 1e9:
                    self.problems[f"{role} silent"] = f"{topic}: nothing new for {(now - st.last_ns) / 1e9:.0f} s"
                else:
                    self.problems.pop(f"{role} silent", None)
            if not msgs:
                self._stop.wait(self.poll_s)

    def _handle(self, topic: str, typ: str, raw: bytes, now: int) -> None:
        st = self.topics.get(topic)
        if st is None:
            st = self.topics[topic] = TopicStats(topic, typ)
            self._log(f"topic {topic} ({typ})")
        st.seen(now, None)
        st.bytes += len(raw)
        k = st.count - 1
        if self.sonar_topic is None and typ in SONAR_TYPES:
            self.sonar_topic = topic
        if self.nav_topic is None and typ in NAV_TYPES:
            self.nav_topic = topic
        if topic == self.sonar_topic:
            if typ not in SONAR_TYPES:
                self.problems["sonar"] = f"topic {topic} has type {typ}, not a sonar image"
                return
            f = self.decoder.ping(topic, typ, raw, k)
            if f is not None and self.on_ping is not None:
                self.on_ping(f, now)
        elif topic == self.nav_topic:
            if typ not in NAV_TYPES:
                self.problems["nav"] = f"topic {topic} has type {typ}, not navigation"
                return
            p = self.decoder.pose(topic, typ, raw, k)
            if p is not None and self.on_pose is not None:
                self.on_pose(p)

    def discover(self, timeout_s: float = 1.0) -> list[dict]:
        if self.bag is None:
            return []
        return [self.topics[n].to_dict() if n in self.topics else TopicStats(n, t).to_dict()
                for n, t in sorted(self.bag.topics().values())]

    def state(self) -> dict:
        rep = self.decoder.report
        return {"transport": self.kind, "address": self.address, "connected": self.connected,
                "reconnects": 0, "sonar_topic": self.sonar_topic, "nav_topic": self.nav_topic,
                "topics": [t.to_dict() for t in list(self.topics.values())], "skipped": rep.total,
                "skip_reasons": dict(rep.skipped), "recent_skips": list(rep.recent), "warnings": list(rep.warnings[-5:]),
                "problems": dict(self.problems), "events": [w for _, w in list(self.events)[-10:]]}

    def close(self) -> None:
        self._stop.set()
        self._t.join(timeout=2)
        if self.bag is not None:
            self.bag.close()
