"""A live dive headless: connect to a vehicle, record what arrives into a session, feed the pipeline.
`LiveDive` is what `sonardesk record` runs and what the window's File > Connect drives."""

from __future__ import annotations

import os
import time
from collections import deque
from pathlib import Path
from typing import Callable

import numpy as np

from ..session.session import Session
from ..sonar.frame import Mounting, PolarFrame, SonarSpec
from .pipeline import LivePipeline
from .recorder import LiveRecorder
from .rmw_zenoh import DEFAULT_ENDPOINT
from .bag_follow import BagFollower
from .foxglove_link import FoxgloveLink
from .zenoh_link import ZenohLink


def is_bag_path(address: str) -> bool:
    """A path (a ROS 2 bag folder or .db3 being written) rather than a Zenoh endpoint."""
    a = str(address)
    if a.startswith(("tcp/", "udp/", "quic/", "tls/", "ws://")):
        return False
    return a.endswith((".db3", ".mcap")) or os.path.sep in a or Path(a).exists()


def link_for(address: str):
    """The source class for an address: a growing bag, a Foxglove WebSocket server, or a Zenoh peer."""
    return BagFollower if is_bag_path(address) else FoxgloveLink if str(address).startswith("ws://") else ZenohLink


def check_address(address: str) -> str:
    """A Zenoh endpoint (tcp/HOST:PORT), a Foxglove WebSocket (ws://HOST:PORT) or a bag path; ValueError else."""
    from .foxglove_link import check_ws
    from .rmw_zenoh import check_endpoint
    a = str(address).strip()
    if is_bag_path(a):
        return a
    return check_ws(a) if a.startswith("ws://") else check_endpoint(a)


class LiveDive:
    """Link + recorder + pipeline. The session is new (`out`) or an open one to append to."""

    def __init__(self, session: Session, endpoint: str = DEFAULT_ENDPOINT, sonar_topic: str | None = None,
                 nav_topic: str | None = None, mounting: Mounting | None = None,
                 on_recorded: Callable[[int, PolarFrame, int], None] | None = None,
                 min_free_bytes: int | None = None, sonar: SonarSpec | None = None):
        """sonar: what the pilot says the sonar is (a preset): the stream gives geometry, frequency and
        beam widths but not the model, which picks the segmentation preset and the display defaults."""
        self.session = session
        self.pipeline = LivePipeline()
        self._user_on_recorded = on_recorded
        self.arrivals: dict[int, int] = {}      # frame index -> arrival ns (the display latency's start)
        self.commit_ms: deque[float] = deque(maxlen=5000)   # arrival -> committed to the session
        kw = {} if min_free_bytes is None else {"min_free_bytes": min_free_bytes}
        self.link = None
        self.recorder = LiveRecorder(session, lambda: self.link.decoder.spec if self.link else None, mounting,
                                     self._recorded, **kw)
        self.link = link_for(endpoint)(endpoint, sonar_topic, nav_topic, on_ping=self.recorder.ping, on_pose=self.recorder.pose,
                         base_spec=sonar or (session.spec if len(session) else None))
        self.started = time.time()

    def _recorded(self, idx: int, frame: PolarFrame, arrival_ns: int) -> None:
        self.arrivals[idx] = arrival_ns
        self.commit_ms.append((time.time_ns() - arrival_ns) / 1e6)
        if len(self.arrivals) > 4096:                  # bounded: keep the recent ones
            for k in sorted(self.arrivals)[:2048]:
                del self.arrivals[k]
        self.pipeline.publish(idx, frame)
        if self._user_on_recorded is not None:
            self._user_on_recorded(idx, frame, arrival_ns)

    def state(self) -> dict:
        st = self.link.state()
        st["recording"] = self.recorder.stats()
        st["consumers"] = self.pipeline.stats()
        st["seconds"] = round(time.time() - self.started, 1)
        c = np.array(self.commit_ms)
        st["commit_ms_p50"] = float(np.percentile(c, 50)) if c.size else None
        st["commit_ms_p99"] = float(np.percentile(c, 99)) if c.size else None
        return st

    def close(self) -> dict:
        """Disconnect, then write what is queued: the recording ends cleanly."""
        self.link.close()
        rec = self.recorder.close()
        self.pipeline.close()
        return rec


def new_live_session(out: str | os.PathLike, name: str | None = None, mounting: Mounting | None = None,
                     sonar: SonarSpec | None = None) -> Session:
    out = Path(out)
    if out.exists():
        raise FileExistsError(17, "already exists (record into a new file)", str(out))
    return Session.create(out, sonar or SonarSpec(model="live"), mounting or Mounting(), name=name or out.stem)


def record(out, endpoint: str = DEFAULT_ENDPOINT, seconds: float | None = None, sonar_topic: str | None = None,
           nav_topic: str | None = None, mounting: Mounting | None = None, on_tick=None, first_ping_s: float = 20.0,
           sonar: SonarSpec | None = None) -> dict:
    """Record a live dive into a new session until `seconds` pass (or Ctrl-C); returns the summary."""
    s = new_live_session(out, mounting=mounting, sonar=sonar)
    dive = LiveDive(s, endpoint, sonar_topic, nav_topic, mounting, sonar=sonar)
    t0 = time.time()
    try:
        while seconds is None or time.time() - t0 < seconds:
            time.sleep(0.2)
            if on_tick is not None:
                on_tick(dive.state())
            if dive.recorder.stopped:
                break
            if dive.recorder.pings == 0 and time.time() - t0 > first_ping_s and seconds is None:
                break
    except KeyboardInterrupt:
        pass
    finally:
        rec = dive.close()
        state = dive.link.state()
        s.store.set_json("live", {"address": state["address"], "sonar_topic": state["sonar_topic"],
                                  "nav_topic": state["nav_topic"], "skipped": state["skip_reasons"],
                                  "gaps": {t["topic"]: t["gaps"] for t in state["topics"]}})
        n = len(s)
        s.close()
    out_ = {"session": str(out), "frames": n, **{k: rec[k] for k in ("recorded", "nav_samples", "dropped", "stopped")},
            "address": state["address"], "sonar_topic": state["sonar_topic"], "nav_topic": state["nav_topic"],
            "skipped": state["skipped"], "skip_reasons": state["skip_reasons"], "reconnects": state["reconnects"],
            "gaps": {t["topic"]: t["gaps"] for t in state["topics"]}, "problems": state["problems"]}
    if n == 0:
        out_["problem"] = (f"nothing recorded from {state['address']}: "
                           + ("; ".join(state["problems"].values()) or "no sonar messages arrived"))
    return out_
