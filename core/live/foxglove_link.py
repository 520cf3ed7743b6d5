"""The laptop's end of a vehicle served by foxglove_bridge (or any Foxglove WebSocket server): the
Foxglove WebSocket protocol, subprotocols `foxglove.sdk.v1` (current servers) and `foxglove.websocket.v1`
(foxglove_bridge). The server advertises channels (topic, schema name = the ROS type, encoding "cdr");
we subscribe to the sonar and navigation channels and get binary frames: opcode 0x01, subscription id
u32, receive time u64 ns, then the message's CDR, decoded as every other source's (routing.py).
A lost server is retried every half second; the link says lost and reconnected."""

from __future__ import annotations

import json
import struct
import threading
import time
from typing import Callable

from ..sonar.frame import PolarFrame, SonarSpec
from .routing import TopicRouter
from .stream_decoder import NAV_TYPES, SONAR_TYPES, NavSample
from .topic_stats import TopicStats

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def check_ws(address: str) -> str:
    a = address.strip()
    host, _, port = a[len("ws://"):].rstrip("/").rpartition(":")
    if not a.startswith("ws://") or not host or not port.isdigit():
        raise ValueError(f"{address!r} is not a Foxglove WebSocket address (expected ws://HOST:PORT)")
    return a


class FoxgloveLink(TopicRouter):
    kind = "foxglove"

    def __init__(self, address: str, sonar_topic: str | None = None, nav_topic: str | None = None,
                 on_ping: Callable[[PolarFrame, int], None] | None = None,
                 on_pose: Callable[[NavSample], None] | None = None, base_spec: SonarSpec | None = None,
                 silent_s: float = 2.0):
        self.endpoint = check_ws(address)
        self._init_router(self.endpoint, sonar_topic, nav_topic, on_ping, on_pose, base_spec, silent_s)
        self.channels: dict[int, dict] = {}          # advertised: channel id -> {topic, schemaName, encoding}
        self._subs: dict[int, int] = {}              # our subscription id -> channel id
        self._next_sid = 0
        self._last_data = self._last_sub = time.monotonic()
        self._resub_at: float | None = None
        self.resubscribes = 0
        self._ws = None
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, name="foxglove-link", daemon=True)
        self._t.start()
        self._w = threading.Thread(target=self._watch, name="foxglove-link-watch", daemon=True)
        self._w.start()
        self._log(f"connecting to {self.endpoint}")

    RESUBSCRIBE_S = 3.0       # subscribed, and nothing for this long: subscribe again

    def _wanted(self, ch: dict) -> bool:
        t, typ = ch.get("topic"), ch.get("schemaName", "")
        return ch.get("encoding") == "cdr" and (t in (self.sonar_topic, self.nav_topic)
                                                or typ in SONAR_TYPES or typ in NAV_TYPES)

    def _run(self) -> None:
        from websockets.sync.client import connect
        ever = False
        while not self._stop.is_set():
            try:
                ws = connect(self.endpoint, subprotocols=SUBPROTOCOLS, open_timeout=2, max_size=64 * 2**20)
            except Exception:
                self.problems["link"] = (f"no server at {self.endpoint}; retrying" if not ever
                                         else f"link to {self.endpoint} lost; reconnecting")
                self._stop.wait(0.5)
                continue
            with ws:                                    # closes the connection however the loop ends
                self._serve(ws, ever)
            ever = True
            self.connected = False
            if not self._stop.is_set():
                self._log(f"link to {self.endpoint} lost; reconnecting")

    def _serve(self, ws, ever: bool) -> None:
        self._ws = ws
        self.channels.clear()
        self._subs.clear()
        self._last_data = self._last_sub = time.monotonic()
        self._resub_at = None
        if ever:
            self.reconnects += 1
            self._log(f"link back to {self.endpoint} (reconnected)")
        else:
            self._log(f"connected to {self.endpoint}")
        self.connected = True
        self.problems.pop("link", None)
        try:
            while not self._stop.is_set():
                self._check_subscriptions(ws)
                try:
                    m = ws.recv(timeout=0.5)
                except TimeoutError:
                    continue
                if isinstance(m, str):
                    self._control(ws, m)
                else:
                    self._data(m)
        except Exception:                               # the server went away: reconnect
            pass

    def _control(self, ws, text: str) -> None:
        try:
            d = json.loads(text)
        except ValueError:
            self.decoder.report.skip(self.endpoint, "a control message that is not JSON")
            return
        op = d.get("op")
        if op == "advertise":
            fresh = []
            for ch in d.get("channels", []):
                self.channels[int(ch["id"])] = ch
                if self._wanted(ch):
                    fresh.append(int(ch["id"]))
            self._subscribe(ws, fresh)
        elif op == "unadvertise":
            for cid in d.get("channelIds", []):
                self.channels.pop(int(cid), None)
        elif op == "status" and int(d.get("level", 0)) >= 2 and "channel" in str(d.get("message", "")).lower():
            # a server just restarted can refuse a subscription to a channel it has only just advertised
            # (foxglove-sdk: "attempted to subscribe to unknown channel"): try again shortly
            if self._resub_at is None and time.monotonic() - self._last_sub > 1.0:
                self._resub_at = time.monotonic() + 0.5

    def _subscribe(self, ws, channel_ids: list[int]) -> None:
        new = []
        for cid in channel_ids:
            self._next_sid += 1
            self._subs[self._next_sid] = cid
            new.append({"id": self._next_sid, "channelId": cid})
        if new:
            self._last_sub = time.monotonic()
            ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))

    def _check_subscriptions(self, ws) -> None:
        """Subscribe again where a subscription was refused, or brought nothing for RESUBSCRIBE_S."""
        now = time.monotonic()
        due = self._resub_at is not None and now >= self._resub_at
        quiet = self._subs and now - max(self._last_data, self._last_sub) > self.RESUBSCRIBE_S
        if not (due or quiet):
            return
        self._resub_at = None
        old = list(self._subs)
        self._subs.clear()
        if old:
            ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": old}))
        self.resubscribes += 1
        self._subscribe(ws, [cid for cid, ch in self.channels.items() if self._wanted(ch)])

    def _data(self, b: bytes) -> None:
        now = time.time_ns()
        if len(b) < 13 or b[0] != 0x01:
            if b and b[0] != 0x01:
                return                                  # time, service responses: not messages
            self.decoder.report.skip(self.endpoint, f"a message frame of {len(b)} bytes (truncated)")
            return
        sid, _t = struct.unpack_from("<IQ", b, 1)
        ch = self.channels.get(self._subs.get(sid, -1))
        if ch is None:
            return
        self._last_data = time.monotonic()
        self.route(ch["topic"], ch.get("schemaName", ""), bytes(b[13:]), now)

    def _watch(self) -> None:
        while not self._stop.wait(0.2):
            self.check_silence(time.time_ns())

    def discover(self, timeout_s: float = 1.0) -> list[dict]:
        deadline = time.time() + timeout_s
        while not self.channels and time.time() < deadline:
            time.sleep(0.05)
        return [self.topics[c["topic"]].to_dict() if c["topic"] in self.topics
                else TopicStats(c["topic"], c.get("schemaName", "")).to_dict()
                for c in sorted(self.channels.values(), key=lambda c: c["topic"])]

    def close(self) -> None:
        self._stop.set()
        if self._ws is not None:
            try:
                self._ws.close()
            except Exception:
                pass
        self._t.join(timeout=2)
        self._w.join(timeout=1)
