"""The laptop's end of a ROS 2 vehicle on Zenoh (rmw_zenoh's layout, see rmw_zenoh.py): subscribes to the
whole domain, keeps per-topic rate, gaps (sequence numbers per publisher) and bytes, hands each valid
ping and pose to the caller, and watches the link: lost, back (Zenoh reconnects by itself), silent.

Callbacks run on Zenoh's threads and must return quickly: the caller puts the ping on its bounded
queues (core/live/pipeline.py) and returns."""

from __future__ import annotations

import threading
import time
from typing import Callable

from ..sonar.frame import PolarFrame, SonarSpec
from .rmw_zenoh import DEFAULT_ENDPOINT, DOMAIN, check_endpoint, decode_attachment, parse_liveliness, \
    parse_topic_key, zenoh_config
from .routing import TopicRouter
from .stream_decoder import NavSample
from .topic_stats import TopicStats


class ZenohLink(TopicRouter):
    """Connect to `endpoint`, follow `sonar_topic` (None: the first sonar topic that appears) and `nav_topic`."""

    kind = "zenoh"

    def __init__(self, endpoint: str = DEFAULT_ENDPOINT, sonar_topic: str | None = None, nav_topic: str | None = None,
                 on_ping: Callable[[PolarFrame, int], None] | None = None,
                 on_pose: Callable[[NavSample], None] | None = None, base_spec: SonarSpec | None = None,
                 domain: int = DOMAIN, silent_s: float = 2.0):
        import zenoh
        self.endpoint = check_endpoint(endpoint)
        self._init_router(self.endpoint, sonar_topic, nav_topic, on_ping, on_pose, base_spec, silent_s)
        self.z = zenoh.open(zenoh_config(connect=[self.endpoint]))
        self._sub = self.z.declare_subscriber(f"{domain}/**", self._on_sample)
        self._stop = threading.Event()
        self._watch = threading.Thread(target=self._watch_link, name="zenoh-link-watch", daemon=True)
        self._watch.start()
        self._log(f"connecting to {self.endpoint}")

    def _on_sample(self, sample) -> None:
        now = time.time_ns()
        try:
            tk = parse_topic_key(str(sample.key_expr))
        except ValueError:
            return                                     # not ROS data (another application on the domain)
        att = decode_attachment(sample.attachment.to_bytes() if sample.attachment is not None else None)
        self.route(tk.topic, tk.msgtype, sample.payload.to_bytes(), now, att)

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

    def _watch_link(self) -> None:
        was = ever = False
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
            was = self.connected = up
            self.check_silence(time.time_ns())

    def close(self) -> None:
        self._stop.set()
        self._watch.join(timeout=1)
        try:
            self._sub.undeclare()
        except Exception:
            pass
        self.z.close()
